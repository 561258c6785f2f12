"""reproduction.crane: RUNS write under one out dir; render() makes the doc blocks from metrics."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hydraulic_scenarios.reproduction import crane

REPO = Path(__file__).resolve().parents[2]


def _fit(gain, dead_time_s, width, ratio, verdict):
    return {'gain': gain, 'dead_time_s': dead_time_s, 'dead_zone_width': width,
            'verdict': verdict, 'quality': {'residual_rms_m': ratio * 2e-4,
                                            'noise_floor_m': 2e-4,
                                            'residual_to_noise_ratio': ratio}}


def _table1(ratio, verdict, td_low):
    check = {'prediction_rms_m': 3e-4, 'prediction_to_noise_ratio': 1.5,
             'own_residual_rms_m': 2.9e-4, 'prediction_to_own_residual_ratio': 1.03}
    return {'fits': {'0.2': _fit(0.0334, 0.1001, 0.5, ratio, verdict),
                     '0.1': _fit(0.0335, td_low, 0.503, ratio, verdict)},
            'paper': {'0.2': {'gain': 0.033, 'dead_time_s': 0.093, 'dead_zone_width': 0.52},
                      '0.1': {'gain': 0.032, 'dead_time_s': 0.112, 'dead_zone_width': 0.50}},
            'cross_validation': {'0.2->0.1': check, '0.1->0.2': check}}


def _track(fb, ff):
    return {'runs': [{'feedforward_enabled': False, 'peak_error_true_m': fb},
                     {'feedforward_enabled': True, 'peak_error_true_m': ff}],
            'peak_error_reduction_true_pct': 100 * (1 - ff / fb),
            'peak_error_reduction_measured_pct': 80.0, 'paper_peak_error_reduction_pct': 50.0}


def _ramp_run(breakaway, onset):
    return {'amplitude': 0.5, 'duration_s': 20.0, 'ramp_rate_per_s': 0.025,
            'onset_threshold_m': 1e-4, 'breakaway_force_n': breakaway,
            'true_half_dead_zone': 0.25, 'minimal_model_onset_input': 0.265,
            'onset_input_true': onset, 'onset_beyond_minimal_model': onset - 0.265,
            'onset_input_encoder': onset + 0.01,
            'plant': {'crane_preset': 'loader_crane'} if breakaway else {}}


STUDY = {'seed': 1, 'periods': 3, 'frequency_hz': 0.2, 'amplitude': 0.8, 'wall_time_s': 600.0,
         'ranges': [{'field': 'area_ratio', 'low': 0.75, 'high': 1.0, 'why': 'single rod'},
                    {'field': 'load_dependent_gain', 'low': 0.75, 'high': None, 'why': 'valve'}],
         'summary': {'plants': 2, 'identified': 1, 'verdict_counts': {'minimal: inadequate': 1},
                     'residual_to_noise_ratio': {'count': 1, 'min': 17.25, 'max': 17.25},
                     'errors': {'gain_rel': {'count': 1, 'mean': 0.0234, 'rms': 0.0234,
                                             'min': 0.0234, 'max': 0.0234}}},
         'plants': [{'index': 0, 'truth': {'gain': 0.0377, 'dead_time_s': 0.0807,
                                           'dead_zone_width': 0.6351},
                     'estimate': {'gain': 0.0386, 'dead_time_s': 0.011, 'dead_zone_width': 0.66},
                     'comparison': {'model': 'minimal', 'verdict': 'inadequate',
                                    'residual_to_noise_ratio': 17.25}},
                    {'index': 1, 'error': 'the bag is empty'}]}


@pytest.fixture
def out_dir(tmp_path):
    metrics = {'table1_default': _table1(1.41, 'adequate', 0.0998),
               'table1_loader_crane': _table1(13.6, 'inadequate', 0.0712),
               'track_default': _track(8.83e-3, 0.43e-3),
               'track_loader_crane': _track(9.5e-3, 4.1e-3),
               'ramp': {'runs': {'plant': _ramp_run(3000.0, 0.281),
                                 'default': _ramp_run(0.0, 0.266)}},
               'study': STUDY}
    for name, content in metrics.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / 'metrics.json').write_text(json.dumps(content))
    return tmp_path


def test_every_run_writes_into_its_own_subdirectory_of_the_out_dir(tmp_path):
    lines = crane.command_lines(tmp_path)
    assert len(lines) == len(crane.RUNS)
    targets = [Path(line[line.index('--out') + 1]) for line in lines]
    assert all(target.parent == tmp_path for target in targets)
    assert len(set(targets)) == len(targets)
    assert {line[0] for line in lines} <= {'crane_scenario', 'crane_study'}
    # render() reads exactly these subdirectories.
    assert {t.name for t in targets} == {'table1_default', 'table1_loader_crane',
                                         'track_default', 'track_loader_crane', 'ramp', 'study'}
    # Every figure the page shows comes from one of the runs, and the page shows each.
    page = (REPO / 'docs' / 'reproduction' / 'crane.md').read_text()
    for image, source in crane.FIGURES.items():
        assert source.split('/')[0] in {t.name for t in targets}
        assert f'](../images/{image})' in page


def test_render_makes_each_block_from_the_metrics(out_dir):
    blocks = crane.render(out_dir)
    assert set(blocks) == {'crane_table1_default', 'crane_table1_loader_crane',
                           'crane_cross_validation', 'crane_tracking', 'crane_ramp',
                           'crane_study'}
    assert '| K [m/s] | 0.0334 | 0.0330 | 0.0335 | 0.0320 |' in blocks['crane_table1_default']
    assert '| Td(0.1 Hz) - Td(0.2 Hz) | -0.029 s | +0.019 s |' in \
        blocks['crane_table1_loader_crane']
    assert 'inadequate: residual 2.72 mm = 13.6 x floor 0.20 mm' in \
        blocks['crane_table1_loader_crane']
    assert '| loader_crane | 0.2 Hz -> 0.1 Hz | 0.30 mm | 1.5 | 0.29 mm | 1.03 |' in \
        blocks['crane_cross_validation']
    assert '| default | 8.83 mm | 0.43 mm | 95 % | 80 % | about 50 % |' in \
        blocks['crane_tracking']
    assert '| crane_preset:=loader_crane | 3000 N | 0.250 | 0.281 | 0.265 | +0.016 | 0.291 |' \
        in blocks['crane_ramp']
    assert '| default | 0 N | 0.250 | 0.266 |' in blocks['crane_ramp']
    study = blocks['crane_study']
    assert '**1 minimal: inadequate**' in study and 'residual / noise floor 17.2 .. 17.2' in study
    assert '| K error | +2.3 % | 2.3 % | +2.3 % | +2.3 % |' in study
    assert '| 0 | 0.0377 | 0.0386 | 0.081 | 0.011 | 0.635 | 0.660 | minimal: inadequate | 17.2 |' \
        in study
    assert '| 1 | failed: the bag is empty |' in study
    assert '| `area_ratio` | 0.75 .. 1 | single rod |' in study
    assert '| `load_dependent_gain` | P(true) = 0.75 | valve |' in study


def test_render_without_a_run_names_the_missing_file(out_dir):
    (out_dir / 'ramp' / 'metrics.json').unlink()
    with pytest.raises(FileNotFoundError, match='ramp'):
        crane.render(out_dir)


def test_the_crane_page_has_a_marker_pair_for_every_block(out_dir):
    page = (REPO / 'docs' / 'reproduction' / 'crane.md').read_text()
    for name in crane.render(out_dir):
        begin, end = f'<!-- reproduce:{name} begin -->', f'<!-- reproduce:{name} end -->'
        assert page.count(begin) == 1 and page.count(end) == 1, name
        assert page.index(begin) < page.index(end)
