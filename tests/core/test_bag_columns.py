"""read_bag_columns: the fields read_bag's messages hold, and read_bag's errors word for word."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from bag_corpus import MAY_READ, broken_bags, content_variants, write_run_bag
from crane_experiments import write_crane_bag

from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT, VALVE_COMMAND, recorded
from hydraulic_recording.bag import BagError, read_bag, read_bag_columns
from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_identification.core.minimal_model import identify_minimal_model
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig

TOPICS = {recorded(VALVE_COMMAND): 'hydraulic_interfaces/msg/ValveCommand',
          recorded(CRANE_JOINT_MEASUREMENT): 'hydraulic_interfaces/msg/CraneJointMeasurement'}
FIELDS = {recorded(VALVE_COMMAND): ['header.stamp.sec', 'header.stamp.nanosec',
                                   'sensor_sequence', 'current', 'unit'],
          recorded(CRANE_JOINT_MEASUREMENT): ['stroke_update_count', 'stroke_stamp.nanosec',
                                             'stroke', 'limits_active', 'command_timed_out']}


@pytest.fixture(scope='module')
def crane_bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('columns')
    good = write_run_bag(root / 'good', 'crane')
    return {'good': good, **broken_bags(good, root / 'broken'),
            **content_variants('crane', root / 'content')}


def _attribute(message, path):
    for part in path.split('.'):
        message = getattr(message, part)
    return message


@pytest.mark.parametrize('bag', ['bags/crane_excitation_0p2hz', 'corpus'])
def test_columns_are_the_fields_of_read_bags_messages(bag, crane_bags):
    path = crane_bags['good'] if bag == 'corpus' else bag
    contents = read_bag(path, TOPICS)
    columns = read_bag_columns(path, TOPICS, FIELDS)
    assert columns.start_ns == contents.start_ns
    for topic, fields in FIELDS.items():
        np.testing.assert_array_equal(columns.timestamps[topic], contents.timestamps[topic])
        for field in fields:
            expected = np.array([_attribute(m, field) for m in contents.messages[topic]])
            np.testing.assert_array_equal(columns.columns[topic][field], expected, field)


def test_every_damage_gives_read_bags_own_error(crane_bags):
    checked = 0
    for damage, path in crane_bags.items():
        try:
            read_bag(path, TOPICS)
        except BagError as error:
            with pytest.raises(BagError) as caught:
                read_bag_columns(path, TOPICS, FIELDS)
                pytest.fail(f'{damage}: no error, read_bag says {error}')
            assert str(caught.value) == str(error), damage
            checked += 1
        else:
            assert damage == 'good' or damage in MAY_READ or damage == 'non_finite', damage
            read_bag_columns(path, TOPICS, FIELDS)
    assert checked >= 20


def test_publish_times_add_less_than_a_millisecond_of_dead_time(tmp_path):
    config = dataclasses.replace(CraneJointConfig(), seed=3)
    write_crane_bag(tmp_path / 'bag', config, 0.2, 0.8, 15.0)
    encoder = load_crane_experiment(tmp_path / 'bag')
    publish = load_crane_experiment(tmp_path / 'bag', sample_times='publish')
    # The first 1 kHz message after an update carries it: 0-1 ms late, 0.5 ms on average.
    late = publish.sample_time_s - encoder.sample_time_s
    assert len(late) == len(encoder.sample_time_s) and 0.0 <= late.min() and late.max() <= 1e-3
    a, b = identify_minimal_model(encoder), identify_minimal_model(publish)
    assert b.dead_time_s - a.dead_time_s == pytest.approx(5e-4, abs=2e-4)
    assert b.gain == pytest.approx(a.gain, rel=1e-3)
    # In this bag (written without ROS) a message is received when it is published.
    receive = load_crane_experiment(tmp_path / 'bag', sample_times='receive')
    np.testing.assert_allclose(receive.sample_time_s, publish.sample_time_s, atol=1e-9)
