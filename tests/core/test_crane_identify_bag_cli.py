"""crane_identify_bag: a bag in, Table-I row and three figures out; every bad bag one clear line."""

from __future__ import annotations

import json
import shutil

import pytest
from crane_experiments import write_crane_bag

from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT, VALVE_COMMAND, recorded
from hydraulic_recording.bag import BagError
from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_identification.crane_identify_bag import main
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig


@pytest.fixture(scope='module')
def good_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('bags') / 'excitation'
    write_crane_bag(path, CraneJointConfig(), 0.2, 0.9, 6.0)
    return path


def test_identifies_from_a_bag_prints_the_row_and_writes_the_three_figures(good_bag, tmp_path,
                                                                            capsys):
    assert main([str(good_bag), '--out', str(tmp_path), '--frequency', '0.2']) == 0
    out = capsys.readouterr().out
    assert 'paper 0.2 Hz' in out and 'K = 0.03' in out and 'converged' in out
    assert 'fit quality: ADEQUATE' in out and 'noise floor' in out and 'Ljung-Box' in out
    for name in ('fig3_stroke_fit.png', 'fig4_convergence.png', 'fig5_residuals.png'):
        assert (tmp_path / name).stat().st_size > 10_000
    result = json.loads((tmp_path / 'identification.json').read_text())
    assert result['gain'] == pytest.approx(0.0333, rel=0.05)
    assert result['dead_zone_width'] == pytest.approx(0.5, rel=0.05)
    assert result['verdict'] == 'adequate'
    assert result['quality']['residual_to_noise_ratio'] < 2.0


def test_loader_uses_the_encoder_stamps_once_per_update(good_bag):
    data = load_crane_experiment(good_bag)
    assert len(data.command) == 6_000
    assert 495 < len(data.sample_time_s) < 1005        # 6 s / 6..12 ms
    assert data.sample_time_s[1] - data.sample_time_s[0] >= 0.006 - 1e-9


def test_window_selects_the_encoder_samples(good_bag):
    data = load_crane_experiment(good_bag, start_s=2.0, end_s=4.0)
    assert data.sample_time_s[0] >= 2.0 and data.sample_time_s[-1] <= 4.0
    assert data.command_time_s[0] == 0.0          # earlier inputs still count


def _one_clear_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, captured.err
    assert 'Traceback' not in captured.err and captured.out == ''
    return lines[0]


def test_missing_bag(tmp_path, capsys):
    assert main([str(tmp_path / 'nothing')]) == 2
    assert 'no such bag' in _one_clear_line(capsys)


def test_directory_that_is_no_bag(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert 'not a rosbag2 bag' in _one_clear_line(capsys)


def test_truncated_bag(good_bag, tmp_path, capsys):
    bag = tmp_path / 'truncated'
    shutil.copytree(good_bag, bag)
    storage = next(bag.glob('*.mcap'))
    storage.write_bytes(storage.read_bytes()[: storage.stat().st_size // 2])
    assert main([str(bag)]) == 2
    assert 'cannot be read' in _one_clear_line(capsys)


def test_corrupt_bag(good_bag, tmp_path, capsys):
    bag = tmp_path / 'corrupt'
    shutil.copytree(good_bag, bag)
    storage = next(bag.glob('*.mcap'))
    raw = bytearray(storage.read_bytes())
    raw[: 4096] = bytes(4096)
    storage.write_bytes(bytes(raw))
    assert main([str(bag)]) == 2
    assert 'cannot be read' in _one_clear_line(capsys)


def test_missing_topic_lists_the_topics_present(good_bag, capsys):
    assert main([str(good_bag), '--measurement-topic', '/boom/crane_joint_measurement']) == 2
    line = _one_clear_line(capsys)
    assert '/boom/crane_joint_measurement' in line
    assert recorded(CRANE_JOINT_MEASUREMENT) in line.split('it has')[1]
    assert recorded(VALVE_COMMAND) in line


def test_wrong_topic_type_is_named(good_bag):
    with pytest.raises(BagError, match='expected hydraulic_interfaces/msg/CraneJointMeasurement'):
        load_crane_experiment(good_bag, measurement_topic=recorded(VALVE_COMMAND))


def test_too_little_excitation(tmp_path, capsys):
    bag = tmp_path / 'weak'
    write_crane_bag(bag, CraneJointConfig(), 0.2, 0.2, 6.0)    # |u| <= 0.2 < W/2
    assert main([str(bag)]) == 2
    assert 'dead zone' in _one_clear_line(capsys)


def test_empty_window(good_bag, capsys):
    assert main([str(good_bag), '--start', '50']) == 2
    assert 'encoder samples in the window' in _one_clear_line(capsys)


def test_an_inadequate_fit_is_printed_and_recorded_as_such(tmp_path, capsys):
    bag = tmp_path / 'asymmetric'
    write_crane_bag(bag, CraneJointConfig(no_load_gain_m_per_s=0.95 * 0.040,
                                          area_ratio=0.95 / 1.05), 0.2, 0.8, 25.0)
    assert main([str(bag), '--out', str(tmp_path / 'out'), '--no-figures']) == 0
    out = capsys.readouterr().out
    assert 'converged' in out and 'fit quality: INADEQUATE' in out
    result = json.loads((tmp_path / 'out' / 'identification.json').read_text())
    assert result['success'] and result['verdict'] == 'inadequate'
    assert result['quality']['residual_to_noise_ratio'] > 10.0
    # ... and the extended model, which explains it, is chosen (printout and json).
    assert 'extended fit quality: ADEQUATE' in out and 'chosen: EXTENDED model (adequate)' in out
    selection = result['selection']
    assert selection['chosen'] == 'extended' and selection['criterion'] == 'BIC'
    assert selection['minimal_verdict'] == 'inadequate'
    assert selection['extended_verdict'] == 'adequate'
    assert selection['extended_bic'] < selection['minimal_bic']
    assert result['sample_times'] == 'encoder'
