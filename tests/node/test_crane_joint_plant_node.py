"""plant_sim running the crane_joint model in-process, lockstep: topics, encoder stamps, units."""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.conversions import stamp_to_seconds
from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT, VALVE_COMMAND
from hydraulic_interfaces.msg import ActuatorState, CraneJointMeasurement, ValveCommand
from hydraulic_plant_sim.plant_sim_node import PlantSimNode

TEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
# A realtime plant's streams are best effort (hydraulic_common.qos): a reliable reader would
# not match them.
REALTIME_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)


@pytest.fixture
def crane(ros_context, ros_executor, spin_until):
    made = []

    def make(**overrides):
        parameters = {'model': 'crane_joint', 'mode': 'lockstep', 'lockstep_timeout_s': 30.0,
                      'lockstep_command_delay_s': 0.0, **overrides}
        plant = PlantSimNode(context=ros_context, parameter_overrides=[
            Parameter(name, value=value) for name, value in parameters.items()])
        client = rclpy.create_node('fake_crane_controller', context=ros_context)
        samples: list[CraneJointMeasurement] = []
        truths: list[ActuatorState] = []
        publisher = client.create_publisher(ValveCommand, VALVE_COMMAND, TEST_QOS)
        observed = REALTIME_QOS if parameters['mode'] == 'realtime' else TEST_QOS
        client.create_subscription(CraneJointMeasurement, CRANE_JOINT_MEASUREMENT,
                                   samples.append, observed)
        truth_sub = client.create_subscription(ActuatorState, 'crane_joint_truth',
                                               truths.append, observed)
        ros_executor.add_node(plant)
        ros_executor.add_node(client)
        made.append((plant, client))
        # Lockstep waits for the sensor topic's subscriber only: without this, the first truth
        # samples can go out before the truth subscription is matched (seen under load).
        assert spin_until(lambda: truth_sub.get_publisher_count() >= 1)
        return publisher, samples, truths

    yield make
    for plant, client in made:
        plant.on_shutdown()
        ros_executor.remove_node(plant)
        ros_executor.remove_node(client)
        plant.destroy_node()
        client.destroy_node()


def drive(publisher, samples, spin_until, steps: int, u: float, unit: int) -> None:
    for sequence in range(steps):
        assert spin_until(lambda: samples and samples[-1].sequence == sequence)
        # Answered as a controller does: with the stamp of the sample it answers.
        publisher.publish(ValveCommand(header=samples[-1].header, sensor_sequence=sequence,
                                       unit=unit, current=[u]))
    assert spin_until(lambda: samples[-1].sequence == steps)


def test_crane_plant_publishes_encoder_stamps_older_than_the_sample(crane, spin_until):
    publisher, samples, truths = crane()
    drive(publisher, samples, spin_until, 60, 0.9, ValveCommand.UNIT_NORMALIZED)
    by_sequence = {s.sequence: s for s in samples}
    counts = [by_sequence[k].stroke_update_count for k in range(61)]
    assert counts[0] == 0 and counts[-1] >= 5           # 60 ms: 5 to 10 updates
    for sample in by_sequence.values():
        age_s = stamp_to_seconds(sample.header.stamp) - stamp_to_seconds(sample.stroke_stamp)
        assert -1e-9 <= age_s <= 0.012 + 1e-9
    assert by_sequence[10].valve_command == pytest.approx(0.9)
    # Ground truth for every driven sample (the truth of sample 0 can go out before the
    # plant's writer has matched the reader: lockstep waits on the sensor topic only).
    wanted = {stamp_to_seconds(by_sequence[k].header.stamp) for k in range(1, 61)}
    assert spin_until(lambda: wanted <= {stamp_to_seconds(t.header.stamp) for t in truths}), \
        sorted(wanted - {stamp_to_seconds(t.header.stamp) for t in truths})[:5]
    assert all(math.isfinite(t.position) and math.isfinite(t.force) for t in truths)


def test_normalised_and_ampere_commands_are_the_same_input(crane, spin_until):
    publisher, samples, _truths = crane()
    drive(publisher, samples, spin_until, 3, 1.7, ValveCommand.UNIT_AMPERE)
    # Rated "current" 1.0: 1.7 A is clamped to u = 1.
    assert samples[-1].valve_command == 1.0


def test_realtime_crane_plant_stamps_encoder_values_on_the_ros_clock(crane, spin_until):
    _publisher, samples, _truths = crane(mode='realtime', command_timeout_s=0.05)
    assert spin_until(lambda: len(samples) >= 100)
    for sample in samples[5:100]:
        age_s = stamp_to_seconds(sample.header.stamp) - stamp_to_seconds(sample.stroke_stamp)
        assert -1e-9 <= age_s <= 0.012 + 1e-6
    assert samples[99].stroke_update_count >= 5
