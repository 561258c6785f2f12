"""plant_sim (a plant off the paper's constants) + force_excitation + bag_recorder as
processes in lockstep; the bag identified by identify_force_bag gives the plant's constants."""

from __future__ import annotations

import json

import pytest

from hydraulic_identification.core.force_excitation import ForceExcitationConfig
from hydraulic_identification.identify_force_bag import main as identify_force_bag
from hydraulic_scenarios.force_identification import (VARIED_PARAMETERS, _plant_constants,
                                                      draw_plant, record_excitation)


def test_excite_record_identify_one_plant(tmp_path, capsys):
    factors = draw_plant(1, 1, 0.3)
    truth = _plant_constants(factors)
    parameters = {name: float(getattr(truth, name)) for name in VARIED_PARAMETERS}
    bag = record_excitation(parameters, tmp_path / 'excitation',
                            ForceExcitationConfig(duration_s=1.5), progress=False)
    out = tmp_path / 'identified'
    assert identify_force_bag([str(bag), '--out', str(out), '--area', str(truth.piston_area_m2),
                               '--no-figures']) == 0
    assert 'fit quality: ADEQUATE' in capsys.readouterr().out
    fit = json.loads((out / 'force_identification.json').read_text())
    for name in ('valve_time_constant_1_s', 'pressure_time_constant_s',
                 'total_leakage_m3_per_s_pa', 'flow_gain_coefficient'):
        assert fit[name] == pytest.approx(getattr(truth, name), rel=0.1), name
    # The excitation node's own end: the last commands are its final zeros, left out.
    # Samples 0.2 s (window) + 0.1 s (burn-in) .. 1.8 s (settle 0.3 + 1.5 s of excitation).
    assert fit['sample_count'] == pytest.approx((1.8 - 0.2 - 0.1) * 1000, abs=2)
