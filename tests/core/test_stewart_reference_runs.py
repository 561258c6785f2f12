"""The Stewart cores in closed loop give what they gave: 23 000 samples of plant + observer +
controller (and Newton-Raphson forward kinematics) against ``tests/stewart_reference_runs.json``
(see ``tests/stewart_reference_runs.py``).

Guards the cost work of issue 7: rewriting the cores for speed must not change their results
beyond 1e-9 of each quantity's scale, anywhere in the runs.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from stewart_reference_runs import CHECKPOINT_STEPS, COLUMNS, PATH, RUNS, run, summary

REFERENCE = json.loads(PATH.read_text())
RELATIVE_TOLERANCE = 1e-9
#: Columns of one vector (``posture[0]`` .. ``posture[5]``) share a scale: a component that
#: stays near zero (yaw in a symmetric run) is judged against the vector's magnitude.
GROUPS = [name.split('[')[0] for name in COLUMNS]


def _group_scales(values) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    largest = {}
    for group, value in zip(GROUPS, values):
        largest[group] = max(largest.get(group, 0.0), value)
    return np.maximum([largest[group] for group in GROUPS], 1e-300)


def _worst(got, expected, scales):
    deviation = np.abs(np.asarray(got, dtype=float) - expected) / scales
    return float(deviation.max()), np.unravel_index(np.argmax(deviation), deviation.shape)


def test_the_reference_file_matches_the_runs_it_describes():
    assert REFERENCE['columns'] == COLUMNS
    assert REFERENCE['checkpoint_steps'] == CHECKPOINT_STEPS
    assert set(REFERENCE['runs']) == set(RUNS)


@pytest.mark.parametrize('name', sorted(RUNS))
def test_closed_loop_run_gives_its_reference_results(name):
    expected = REFERENCE['runs'][name]
    got = summary(run(name))
    assert got['samples'] == expected['samples']
    scales = _group_scales(expected['scales'])
    worst, (row, column) = _worst(got['checkpoints'], expected['checkpoints'], scales)
    assert worst <= RELATIVE_TOLERANCE, (
        f'{COLUMNS[column]} at sample {(row + 1) * CHECKPOINT_STEPS}: {worst:.3g} of its scale')
    worst, (column,) = _worst(got['scales'], expected['scales'], scales)
    assert worst <= RELATIVE_TOLERANCE, f'largest |{COLUMNS[column]}|: {worst:.3g} of its scale'
    sums = _group_scales(expected['magnitude_sums'])
    worst, (column,) = _worst(got['magnitude_sums'], expected['magnitude_sums'], sums)
    assert worst <= RELATIVE_TOLERANCE, f'sum of |{COLUMNS[column]}|: {worst:.3g} of its scale'
