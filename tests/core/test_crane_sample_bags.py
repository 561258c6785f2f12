"""Crane sample bags in bags/: small, readable without ROS, and they give Table I."""

import functools
import json
from pathlib import Path

import pytest

from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_identification.core.minimal_model import identify_minimal_model
from hydraulic_models.crane import PAPER_TABLE_I

BAGS = Path(__file__).resolve().parents[2] / 'bags'
INDEX = json.loads((BAGS / 'crane_index.json').read_text())
FREQUENCY_HZ = {'crane_excitation_0p2hz': 0.2, 'crane_excitation_0p1hz': 0.1}


@functools.lru_cache(maxsize=None)
def loaded(name: str):
    return load_crane_experiment(BAGS / name)


@functools.lru_cache(maxsize=None)
def fitted(name: str):
    return identify_minimal_model(loaded(name))


@pytest.mark.parametrize('name', sorted(FREQUENCY_HZ))
def test_sample_bag_is_small_and_holds_the_identification_topics(name):
    bag = BAGS / name
    assert sum(path.stat().st_size for path in bag.iterdir()) < 3_000_000
    data = loaded(name)                  # both topics present, with the expected types
    duration_s = INDEX[name]['run']['duration_s']
    assert len(data.command) == round(duration_s * 1000) + 1     # complete: every answer
    assert data.segment_count == 1                                # no gap anywhere
    assert duration_s / 0.012 <= len(data.sample_time_s) <= duration_s / 0.006


@pytest.mark.parametrize('name', sorted(FREQUENCY_HZ))
def test_sample_bag_reproduces_its_recorded_fit(name):
    fit = fitted(name).as_dict()
    expected = INDEX[name]['fit']
    # least_squares stops once a step is below xtol = 1e-8 of the parameters: another CPU's
    # rounding may stop it one iterate earlier or later, within that. 1e-7 allows ten times
    # that and still pins every digit the docs print.
    for key in ('gain', 'dead_time_s', 'dead_zone_width', 'gain_stderr', 'residual_rms_m'):
        assert fit[key] == pytest.approx(expected[key], rel=1e-7), key
    assert fit['sample_count'] == expected['sample_count']


@pytest.mark.parametrize('name', sorted(FREQUENCY_HZ))
def test_regression_sample_bag_fit_stays_near_table_one_its_plant_was_calibrated_to(name):
    """A regression check, not a reproduction: the default crane plant was calibrated so that
    its fit lands near Table I, so this catches drift of that calibration and nothing more
    (the uncalibrated plants are in ``crane_study``)."""
    fit = fitted(name)
    paper = PAPER_TABLE_I[FREQUENCY_HZ[name]]
    assert fit.gain == pytest.approx(paper['gain'], rel=0.10)
    assert fit.dead_zone_width == pytest.approx(paper['dead_zone_width'], rel=0.10)
    assert fit.dead_time_s == pytest.approx(paper['dead_time_s'], abs=0.020)


@pytest.mark.parametrize('name', sorted(FREQUENCY_HZ))
def test_sample_bag_minimal_model_is_adequate(name):
    quality = fitted(name).quality
    assert quality.verdict == 'adequate', quality.reason
    assert quality.residual_to_noise_ratio < 1.6
    assert quality.ljung_box_p_value > 0.1
