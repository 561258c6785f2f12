"""Every command a user types answers bad input with one line on stderr and a non-zero exit.

Run as installed (``lib/<pkg>/<exe>``; the bench as ``python -m bench``). Each case is refused
while the arguments are read, before any node starts, so the tier stays quick.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT, recorded
from hydraulic_scenarios.launch_free import child_environment, executable_command

REPO = Path(__file__).resolve().parents[2]
FORCE_BAG = REPO / 'bags' / 'force_feedback_lockstep'      # a bag without the crane topics
PACKAGES = {'crane_identify_bag': 'hydraulic_identification', 'salvage_bag': 'hydraulic_recording',
            'identify_force_bag': 'hydraulic_identification',
            'force_identification': 'hydraulic_scenarios',
            'force_scenario': 'hydraulic_scenarios', 'pwm_scenario': 'hydraulic_scenarios',
            'stewart_scenario': 'hydraulic_scenarios', 'crane_scenario': 'hydraulic_scenarios',
            'crane_study': 'hydraulic_scenarios'}


@pytest.fixture(scope='module')
def places(tmp_path_factory):
    root = tmp_path_factory.mktemp('bad_input')
    (root / 'empty').mkdir()
    (root / 'notes.txt').write_text('not a bag\n')
    return {'EMPTY': str(root / 'empty'), 'TEXT': str(root / 'notes.txt'),
            'MISSING': str(root / 'no_such_bag'), 'FORCE_BAG': str(FORCE_BAG)}


def _fill(places: dict[str, str], text: str) -> str:
    """``TEXT`` -> its path, ``TEXT/sub`` -> below it; anything else as it is."""
    head, _, rest = text.partition('/')
    return places[head] + text[len(head):] if head in places else text


def _command(program: str) -> list[str]:
    if program in ('bench', 'bench.soak', 'bench.writer_history', 'bench.kill_storm'):
        return [sys.executable, '-m', program]
    return executable_command(PACKAGES[program], program)


# (program, arguments, what the line must name; TEXT, EMPTY, MISSING, FORCE_BAG: see places)
CASES = [
    ('crane_identify_bag', ['MISSING'], 'MISSING'),
    ('crane_identify_bag', ['EMPTY'], 'EMPTY'),
    ('crane_identify_bag', ['TEXT'], 'TEXT'),
    ('crane_identify_bag', ['FORCE_BAG'], recorded(CRANE_JOINT_MEASUREMENT)),
    ('crane_identify_bag', ['FORCE_BAG', '--valve-index', 'abc'], "--valve-index: 'abc'"),
    ('crane_identify_bag', ['FORCE_BAG', '--frequency', '-1'], "--frequency: '-1'"),
    ('crane_identify_bag', ['FORCE_BAG', '--start', 'nan'], "--start: 'nan'"),
    ('crane_identify_bag', ['FORCE_BAG', '--out', 'TEXT'], 'TEXT'),
    ('crane_identify_bag', [], 'bag'),
    ('salvage_bag', ['TEXT'], 'TEXT'),
    ('salvage_bag', ['EMPTY'], 'EMPTY'),
    ('salvage_bag', ['MISSING'], 'MISSING'),
    ('salvage_bag', ['FORCE_BAG', '--bogus'], '--bogus'),
    ('identify_force_bag', ['MISSING'], 'MISSING'),
    ('identify_force_bag', ['EMPTY'], 'EMPTY'),
    ('identify_force_bag', ['TEXT'], 'TEXT'),
    ('identify_force_bag', ['FORCE_BAG', '--area', '-1'], "--area: '-1'"),
    ('identify_force_bag', ['FORCE_BAG', '--state-topic', '/nothing'], '/nothing'),
    ('force_identification', ['--plants', '0'], "--plants: '0'"),
    ('force_identification', ['--spread', '0.9'], '--spread'),
    ('force_identification', ['--docs-from', 'MISSING'], 'MISSING'),
    ('force_scenario', ['--reference', 'abc'], "--reference: 'abc'"),
    ('force_scenario', ['--periods', '0'], "--periods: '0'"),
    ('force_scenario', ['--delay', '-1'], "--delay: '-1'"),
    ('force_scenario', ['--strategy', 'nope'], "'nope'"),
    ('force_scenario', ['--out', 'TEXT'], 'TEXT'),
    ('pwm_scenario', ['--duration', 'abc'], "--duration: 'abc'"),
    ('pwm_scenario', ['--pulse-frequencies', '10,x'], "'x'"),
    ('pwm_scenario', ['--disturbance-frequencies', '-1'], "'-1'"),
    ('pwm_scenario', ['--variants', 'nope'], 'nope'),
    ('pwm_scenario', ['--out', 'TEXT/sub'], 'TEXT'),
    ('stewart_scenario', ['--duration', '-1'], "--duration: '-1'"),
    ('stewart_scenario', ['--leg-noise', 'abc'], "--leg-noise: 'abc'"),
    ('stewart_scenario', ['--experiment', 'nope'], "'nope'"),
    ('stewart_scenario', ['--out', 'TEXT/sub'], 'TEXT'),
    ('crane_scenario', [], 'command'),
    ('crane_scenario', ['identify', '--frequency', '-1'], "--frequency: '-1'"),
    ('crane_scenario', ['track', '--periods', 'abc'], "--periods: 'abc'"),
    ('crane_scenario', ['identify', '--plant', 'no_assignment'], 'no_assignment'),
    ('crane_scenario', ['table1', '--out', 'TEXT'], 'TEXT'),
    ('crane_scenario', ['ramp', '--amplitude', '1.5'], '--amplitude must be <= 1'),
    ('crane_study', ['--plants', '0'], "--plants: '0'"),
    ('crane_study', ['--amplitude', '2'], '--amplitude must be <= 1'),
    ('bench', ['--duration', 'abc'], "--duration: 'abc'"),
    ('bench', ['--repeats', '0'], "--repeats: '0'"),
    ('bench', ['--out', 'TEXT'], 'TEXT'),
    ('bench.soak', ['--duration', 'abc'], "--duration: 'abc'"),
    ('bench.soak', ['--duration', '30', '--settle', '60'], 'settle_s'),
    ('bench.writer_history', ['--variants', 'volatile:abc'], "'volatile:abc'"),
    ('bench.writer_history', ['--kills', '0'], "--kills: '0'"),
    ('bench.kill_storm', ['--kills', '0'], "--kills: '0'"),
    ('bench.kill_storm', ['--kills', 'abc'], "--kills: 'abc'"),
    ('bench.kill_storm', ['--kill-period', '-1'], "--kill-period: '-1'"),
    ('bench.kill_storm', ['--configs', 'loopback_udp,nope'], "'loopback_udp,nope'"),
    ('bench.kill_storm', ['--out', 'TEXT'], 'TEXT'),
    ('bench', ['--storm-kills', '0'], "--storm-kills: '0'"),
    ('bench', ['--storm-kill-period', 'abc'], "--storm-kill-period: 'abc'"),
    ('bench', ['--skip', 'nope'], "'nope'"),
]


@pytest.mark.parametrize('program, arguments, culprit', CASES,
                         ids=[f'{p} {" ".join(a)}' for p, a, _c in CASES])
def test_bad_input_is_one_line_and_a_non_zero_exit(places, tmp_path, program, arguments,
                                                    culprit):
    arguments = [_fill(places, argument) for argument in arguments]
    culprit = _fill(places, culprit)
    env = child_environment({'PYTHONPATH': os.pathsep.join(
        [str(REPO), *filter(None, [os.environ.get('PYTHONPATH')])])})
    result = subprocess.run(_command(program) + arguments, cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=120)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode != 0, result.stdout + result.stderr
    assert 'Traceback' not in result.stderr, result.stderr
    assert len(lines) == 1, result.stderr
    # ``prog: message``; a sub-command's parser names itself too (``crane_scenario track: ...``)
    assert re.match(rf'{program.split(".")[-1]}( \w+)?: ', lines[0]), lines[0]
    assert culprit in lines[0], lines[0]
    assert not list(tmp_path.iterdir()), 'bad input must be refused before anything is written'


@pytest.mark.parametrize('variable, value, reason', [
    ('BENCH_DURATION_S', 'abc', 'not a number'),
    ('BENCH_STORM_KILLS', '0', 'not a positive integer'),
])
def test_a_bad_environment_default_names_the_variable(tmp_path, variable, value, reason):
    env = child_environment({variable: value, 'PYTHONPATH': os.pathsep.join(
        [str(REPO), *filter(None, [os.environ.get('PYTHONPATH')])])})
    result = subprocess.run([sys.executable, '-m', 'bench'], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0 and 'Traceback' not in result.stderr
    assert result.stderr.strip() == f"bench: environment variable {variable}: '{value}' is " \
                                    f"{reason}"
