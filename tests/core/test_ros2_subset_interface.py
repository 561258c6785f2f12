"""``ros2 interface list|package|packages`` of the pip-only subset on made-up ament prefixes:
what the ``rosidl_interfaces`` resource lists, deduplicated and filtered as ros2interface does."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

SUBSET = Path(__file__).resolve().parents[2] / 'tools' / 'ros2_subset'
sys.path.insert(0, str(SUBSET))

from ros2_subset import cli  # noqa: E402


def _package(prefix: Path, name: str, interfaces: list[str] | None) -> None:
    index = prefix / 'share' / 'ament_index' / 'resource_index'
    (index / 'packages').mkdir(parents=True, exist_ok=True)
    (index / 'packages' / name).touch()
    if interfaces is not None:
        (index / 'rosidl_interfaces').mkdir(parents=True, exist_ok=True)
        (index / 'rosidl_interfaces' / name).write_text('\n'.join(interfaces) + '\n')


@pytest.fixture
def prefix(tmp_path, monkeypatch):
    """``pumps``: a message (as .idl and .msg), a service, an action and the action's generated
    parts; ``valves``: messages only; ``empty``: a package without interfaces."""
    _package(tmp_path, 'pumps', ['msg/Flow.idl', 'msg/Flow.msg', 'srv/Prime.idl', 'srv/Prime.srv',
                                 'action/Fill.idl', 'action/Fill.action',
                                 'action/Fill_Goal.idl'])
    _package(tmp_path, 'valves', ['msg/Spool.msg', 'msg/Coil.msg'])
    _package(tmp_path, 'empty', None)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    return tmp_path


def _run(capsys, *words: str):
    code = cli._run(list(words))
    out = capsys.readouterr()
    return code, out.out.splitlines()


def test_list_groups_the_types_by_kind(prefix, capsys):
    code, lines = _run(capsys, 'interface', 'list')
    assert code is None
    assert lines == ['Messages:', '    pumps/msg/Flow', '    valves/msg/Coil',
                     '    valves/msg/Spool', 'Services:', '    pumps/srv/Prime', 'Actions:',
                     '    pumps/action/Fill']
    assert _run(capsys, 'interface', 'list', '-s', '-a')[1] == [
        'Services:', '    pumps/srv/Prime', 'Actions:', '    pumps/action/Fill']


def test_package_lists_one_package_s_types_and_refuses_an_unknown_one(prefix, capsys):
    assert _run(capsys, 'interface', 'package', 'pumps')[1] == [
        'pumps/action/Fill', 'pumps/msg/Flow', 'pumps/srv/Prime']
    assert _run(capsys, 'interface', 'package', 'pumps', '--only-msgs')[1] == ['pumps/msg/Flow']
    assert _run(capsys, 'interface', 'package', 'empty') == (None, [])
    assert _run(capsys, 'interface', 'package', 'nothing') == ("Unknown package 'nothing'", [])


def test_packages_lists_those_with_interfaces(prefix, capsys):
    assert _run(capsys, 'interface', 'packages')[1] == ['pumps', 'valves']
    assert _run(capsys, 'interface', 'packages', '-s')[1] == ['pumps']
    assert _run(capsys, 'interface', 'packages', '-m')[1] == ['pumps', 'valves']
