"""The old executable names, kept one release (``hydraulic_identification.moved_executables``):
one line on stderr naming the new command, then the new executable with the same arguments."""

from __future__ import annotations

import subprocess

import pytest

from hydraulic_identification.moved_executables import deprecation_line
from hydraulic_scenarios.launch_free import (GraphProbe, ProcessGroup, child_environment,
                                             executable_command, ros_args)

STARTUP_TIMEOUT_S = 60.0     # discovery on a loaded 2-core machine


@pytest.mark.parametrize('old, new', [
    ('identify_bag', 'crane_identify_bag'),
    ('salvage_bag', 'salvage_bag'),
])
def test_an_old_cli_name_warns_once_then_runs_the_new_one(tmp_path, old, new):
    missing = str(tmp_path / 'no_such_bag')
    result = subprocess.run(executable_command('hydraulic_identification', old) + [missing],
                            env=child_environment(), capture_output=True, text=True,
                            timeout=120)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2, result.stderr
    assert len(lines) == 2 and 'Traceback' not in result.stderr, result.stderr
    assert lines[0] == deprecation_line(old)
    assert lines[1].startswith(f'{new}: ') and missing in lines[1], lines[1]


def test_the_old_excitation_name_warns_and_keeps_its_node_name(tmp_path):
    # The node keeps the name ``excitation`` for the release, so that a params file keyed
    # ``excitation:`` and ``/excitation/status`` still apply.
    probe = GraphProbe()
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            node = group.start('excitation', 'hydraulic_identification', 'excitation',
                               ros_args({'exit_when_done': False}))
            probe.wait_until(lambda: 'excitation' in probe.node.get_node_names(),
                             STARTUP_TIMEOUT_S, 'the node /excitation', group)
            assert 'crane_excitation' not in probe.node.get_node_names()
            assert group.stop(node) == 0, node.log_tail()
        assert deprecation_line('excitation') in node.log_path.read_text().splitlines()
    finally:
        probe.close()


def test_compose_takes_the_old_excitation_name_with_one_line():
    # amplitude + offset > 1: refused at start-up, so that the process ends at once.
    result = subprocess.run(executable_command('hydraulic_scenarios', 'compose')
                            + ['excitation', '--ros-args', '-p', 'amplitude:=0.8',
                               '-p', 'offset:=0.5'],
                            env=child_environment(), capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 2, result.stderr
    assert result.stderr.splitlines()[0] == (
        'compose: node "excitation" is deprecated and goes in the next release; use '
        '"crane_excitation"')
    assert 'exceeds' in result.stderr
