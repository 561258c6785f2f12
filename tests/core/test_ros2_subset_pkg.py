"""The pip-only ``ros2`` (tools/ros2_subset) without ROS: ``ros2 pkg list|executables|prefix``
on made-up ament prefixes, and how the dispatcher refuses what the subset lacks.

The subset is imported from its source tree (tools/ros2_subset), not from the venv's copy.
``pkg`` and the refusals import only the standard library (checked below), like ``ros2 run``,
whose package lookup ``pkg`` shares. The real packages are listed in
tests/process/test_ros2_subset_cli.py.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SUBSET = Path(__file__).resolve().parents[2] / 'tools' / 'ros2_subset'
sys.path.insert(0, str(SUBSET))

from ros2_subset import cli, pkg  # noqa: E402
from ros2_subset.run import package_prefixes  # noqa: E402


def _package(prefix: Path, name: str, executables=(), others=()) -> None:
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True, exist_ok=True)
    (index / name).touch()
    for relative in executables:
        path = prefix / 'lib' / name / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text('#!/bin/sh\n')
        path.chmod(0o755)
    for relative in others:
        path = prefix / 'lib' / name / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text('data\n')


@pytest.fixture
def prefixes(tmp_path, monkeypatch):
    """Two prefixes, ``first`` ahead on AMENT_PREFIX_PATH: ``beta`` is in both (``first``'s
    wins), ``alpha`` and ``gamma`` in one each; a hidden entry and a folder in the index."""
    first, second = tmp_path / 'first', tmp_path / 'second'
    _package(first, 'beta', executables=['zeta', 'alpha_tool', 'tools/nested'],
             others=['data.yaml', '.hidden_dir/secret'])
    (first / 'lib' / 'beta' / '.hidden_dir' / 'secret').chmod(0o755)
    _package(second, 'beta', executables=['from_second'])
    _package(second, 'alpha', executables=['run_me'])
    _package(second, 'gamma')
    index = second / 'share' / 'ament_index' / 'resource_index' / 'packages'
    (index / '.hidden').touch()
    (index / 'a_folder').mkdir()
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(
        [str(first), str(tmp_path / 'missing'), '', str(second)]))
    return first, second


def test_packages_come_from_the_first_prefix_that_has_them(prefixes) -> None:
    first, second = prefixes
    assert package_prefixes() == {'beta': str(first), 'alpha': str(second),
                                  'gamma': str(second)}


def test_pkg_list_prints_every_package_sorted(prefixes, capsys) -> None:
    assert cli._run(['pkg', 'list']) is None
    assert capsys.readouterr().out == 'alpha\nbeta\ngamma\n'


def test_pkg_executables_prints_package_and_name_sorted_as_ros2pkg(prefixes, capsys) -> None:
    first, _ = prefixes
    assert pkg.executables_lines('beta') == ['beta alpha_tool', 'beta nested', 'beta zeta']
    assert pkg.executables_lines('beta', full_path=True) == [
        str(first / 'lib' / 'beta' / name) for name in ('alpha_tool', 'tools/nested', 'zeta')]
    assert pkg.executables_lines('gamma') == []           # a package without executables
    assert cli._run(['pkg', 'executables']) is None
    assert capsys.readouterr().out.splitlines() == [
        'alpha run_me', 'beta alpha_tool', 'beta nested', 'beta zeta']


def test_pkg_reports_a_missing_package_in_ros2pkg_s_words(prefixes, capsys) -> None:
    with pytest.raises(RuntimeError, match="^Package 'no_such_package' not found$"):
        cli._run(['pkg', 'executables', 'no_such_package'])
    assert cli._run(['pkg', 'prefix', 'no_such_package']) == 'Package not found'
    assert cli._run(['pkg', 'prefix', 'alpha']) is None
    assert cli._run(['pkg', 'prefix', '--share', 'beta']) is None
    first, second = prefixes
    assert capsys.readouterr().out.splitlines() == [str(second), str(first / 'share' / 'beta')]


def test_pkg_without_ament_prefix_path_is_one_line(monkeypatch) -> None:
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    with pytest.raises(RuntimeError, match="^Environment variable 'AMENT_PREFIX_PATH' is not "
                                           'set or empty$'):
        cli._run(['pkg', 'list'])


@pytest.mark.parametrize(('argv', 'words'), [
    (['launch', 'pkg', 'file.launch.py'], 'launch'),
    (['daemon', 'stop'], 'daemon'),
    (['pkg', 'create', 'new_package'], 'pkg create'),
    (['topic', 'bw', '/x'], 'topic bw'),
    (['service', 'echo', '/x'], 'service echo'),
])
def test_a_real_command_the_subset_lacks_is_refused_with_the_reason(argv, words) -> None:
    text = cli._run(argv)
    assert text.startswith(f'ros2 {words}: {cli.NOT_PROVIDED} (')
    assert '\n' not in text
    reason = cli.WHY.get(words, cli.DEFAULT_WHY)
    assert f'({reason}' in text
    if ' ' in words:
        command = words.split()[0]
        provided = ', '.join(sorted(__import__(f'ros2_subset.{command}',
                                               fromlist=['VERBS']).VERBS))
        assert text.endswith(f'; provided: {provided})')


def test_only_real_words_are_refused_a_typo_is_argparse_s_error(capsys) -> None:
    assert cli._run(['no_such_command']).startswith("ros2: unknown command 'no_such_command'")
    with pytest.raises(SystemExit) as raised:
        cli._run(['pkg', 'lsit'])
    assert raised.value.code == 2
    assert "invalid choice: 'lsit'" in capsys.readouterr().err


def test_every_verb_the_subset_has_is_a_real_one() -> None:
    for command in cli.REAL_VERBS:
        module = __import__(f'ros2_subset.{cli.COMMANDS[command][0]}', fromlist=['VERBS'])
        assert set(module.VERBS) <= cli.REAL_VERBS[command], command


def test_pkg_and_the_refusals_import_no_ros() -> None:
    probe = ('import sys, ros2_subset.cli as cli; cli.command_parser("pkg"); '
             'cli._run(["topic", "bw"]); cli._run(["launch"]); '
             'print(sorted(m for m in sys.modules if m.split(".")[0] in '
             '("rclpy", "yaml", "rosbags", "numpy", "rosidl_parser")))')
    result = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                            timeout=60, env={**os.environ, 'PYTHONPATH': os.pathsep.join(
                                [str(SUBSET), os.environ.get('PYTHONPATH', '')])})
    assert result.stdout.strip() == '[]', result
