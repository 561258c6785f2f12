"""crane_study through the ROS graph: two drawn plants, excited, recorded, identified, judged."""

from __future__ import annotations

import json

import pytest

from hydraulic_scenarios.core.crane_study import draw_plants, truth
from hydraulic_scenarios.crane_study import run_study


def test_two_drawn_plants_are_identified_and_judged_one_by_one(tmp_path, capsys):
    # Short records (2 periods at 0.5 Hz, 4 s each): the plumbing, not the accuracy.
    report = run_study(2, 5, tmp_path, frequency_hz=0.5, amplitude=0.8, periods=2)
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith('plant')]
    assert len(lines) == 2 and lines[0].startswith('plant  1/2: K ')
    stored = json.loads((tmp_path / 'metrics.json').read_text())
    assert stored['summary'] == report['summary']
    assert stored['summary']['identified'] == 2
    assert sum(stored['summary']['verdict_counts'].values()) == 2
    for plant, fields in zip(stored['plants'], draw_plants(2, 5)):
        assert plant['drawn'] == fields
        assert plant['truth'] == pytest.approx(truth(fields, 0.5))
        estimate, comparison = plant['estimate'], plant['comparison']
        assert estimate['success'] and estimate['sample_count'] > 300
        # The verdict and the figures are the identification result's own.
        assert comparison['verdict'] == estimate['verdict']
        assert comparison['residual_to_noise_ratio'] == \
            estimate['quality']['residual_to_noise_ratio']
        assert comparison['errors']['gain_rel'] == pytest.approx(
            estimate['gain'] / plant['truth']['gain'] - 1.0)
        assert abs(comparison['errors']['gain_rel']) < 0.5     # the right joint, roughly
        assert not (tmp_path / f'plant_{plant["index"]:02d}' / 'bag').exists()
    assert (tmp_path / 'study.png').stat().st_size > 10_000
