"""plant_sim in-process, lockstep: the models' physical-limit flags reach the state messages.

One bitmask scheme for all four state messages (their LIMIT_* constants are the core's), set
while a limit is active and clear otherwise, per leg for the Stewart platform.
"""

from __future__ import annotations

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.core.topics import (ACTUATOR_STATE, CRANE_JOINT_MEASUREMENT,
                                          FORCE_SENSOR_STATE, STEWART_SENSORS, VALVE_COMMAND)
from hydraulic_interfaces.msg import (ActuatorState, CraneJointMeasurement, ForceSensorState,
                                      StewartSensors, ValveCommand)
from hydraulic_plant_sim.core import limits
from hydraulic_plant_sim.plant_sim_node import PlantSimNode

TEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

STATE_TOPICS = {'force_actuator': (ACTUATOR_STATE, ActuatorState),
                'crane_joint': (CRANE_JOINT_MEASUREMENT, CraneJointMeasurement),
                'pwm_force_sensor': (FORCE_SENSOR_STATE, ForceSensorState),
                'stewart_platform': (STEWART_SENSORS, StewartSensors)}


@pytest.mark.parametrize('message_type', [t for _topic, t in STATE_TOPICS.values()])
def test_every_state_message_carries_the_cores_limit_constants(message_type):
    for bit, name in limits.LIMIT_BITS.items():
        assert getattr(message_type, f'LIMIT_{name.upper()}') == bit
    assert 'limits_active' in message_type.get_fields_and_field_types()


@pytest.fixture
def plant(ros_context, ros_executor):
    made = []

    def make(model: str, **overrides):
        parameters = {'model': model, 'mode': 'lockstep', 'lockstep_timeout_s': 30.0,
                      'lockstep_command_delay_s': 0.0, **overrides}
        node = PlantSimNode(context=ros_context, parameter_overrides=[
            Parameter(name, value=value) for name, value in parameters.items()])
        client = rclpy.create_node('fake_controller', context=ros_context)
        samples: list = []
        topic, message_type = STATE_TOPICS[model]
        publisher = client.create_publisher(ValveCommand, VALVE_COMMAND, TEST_QOS)
        client.create_subscription(message_type, topic, samples.append, TEST_QOS)
        ros_executor.add_node(node)
        ros_executor.add_node(client)
        made.append((node, client))
        return node, publisher, samples

    yield make
    for node, client in made:
        node.on_shutdown()
        ros_executor.remove_node(node)
        ros_executor.remove_node(client)
        node.destroy_node()
        client.destroy_node()


def drive(publisher, samples, spin_until, steps: int, current, unit=ValveCommand.UNIT_AMPERE):
    """Answer the next ``steps`` samples with ``current``; the samples by sequence."""
    start = samples[-1].sequence if samples else 0
    for sequence in range(start, start + steps):
        assert spin_until(lambda: samples and samples[-1].sequence == sequence)
        # A controller stamps its answer with the sample's stamp (the plant refuses stale ones).
        publisher.publish(ValveCommand(header=samples[-1].header, sensor_sequence=sequence,
                                       unit=unit, current=list(current)))
    assert spin_until(lambda: samples[-1].sequence == start + steps)
    return {sample.sequence: sample for sample in samples}


def test_crane_end_stop_and_valve_saturation_reach_the_measurement(plant, spin_until):
    # Minimal model without delay, stop 1 mm ahead: at u = 1 (25 mm/s) reached after 40 ms.
    node, publisher, samples = plant('crane_joint', crane_residual_dynamics=False,
                                     crane_transport_delay_s=0.0, crane_stroke_max_m=0.301)
    by_sequence = drive(publisher, samples, spin_until, 20, [0.5],
                        ValveCommand.UNIT_NORMALIZED)
    assert all(by_sequence[k].limits_active == 0 for k in range(21))
    drive(publisher, samples, spin_until, 80, [1.0], ValveCommand.UNIT_NORMALIZED)
    last = samples[-1]
    assert last.limits_active == (CraneJointMeasurement.LIMIT_END_STOP_EXTENDED
                                  | CraneJointMeasurement.LIMIT_VALVE_SATURATED)
    counts = node._model.limit_counter.counts
    assert counts['end_stop_extended'] > 0 and counts['valve_saturated'] > 0


def test_force_actuator_flags_a_current_at_its_rating_and_clears_it_below(plant, spin_until):
    _node, publisher, samples = plant('force_actuator', transport_delay_s=0.0)
    by_sequence = drive(publisher, samples, spin_until, 5, [0.001])
    assert all(by_sequence[k].limits_active == 0 for k in range(6))
    drive(publisher, samples, spin_until, 5, [0.5])        # clamped to the rated 20 mA
    assert samples[-1].limits_active & ActuatorState.LIMIT_VALVE_SATURATED
    assert samples[-1].valve_current == pytest.approx(0.02)


def test_pwm_sensor_flags_a_saturated_command(plant, spin_until):
    _node, publisher, samples = plant('pwm_force_sensor', pwm_enabled=False)
    drive(publisher, samples, spin_until, 5, [0.001])
    assert samples[-1].limits_active == 0
    drive(publisher, samples, spin_until, 5, [0.02])
    assert samples[-1].limits_active & ForceSensorState.LIMIT_VALVE_SATURATED


def test_stewart_flags_reach_the_message_per_leg(plant, spin_until):
    _node, publisher, samples = plant('stewart_platform')
    drive(publisher, samples, spin_until, 10, [0.02, 0.0, 0.0, 0.0, 0.0, -0.02])
    masks = list(samples[-1].limits_active)
    assert len(masks) == 6
    saturated = [bool(mask & StewartSensors.LIMIT_VALVE_SATURATED) for mask in masks]
    assert saturated == [True, False, False, False, False, True]
