"""excitation in-process: one normalised command per sample, the sinusoid, the end, a final 0."""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.conversions import seconds_to_stamp
from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT, VALVE_COMMAND
from hydraulic_identification.crane_excitation_node import (CraneExcitationConfig,
                                                            CraneExcitationNode)
from hydraulic_interfaces.msg import CraneJointMeasurement, ValveCommand
from sim_clock import SIM_TIME, SimClock

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
# 50 Hz over 1 kHz samples: u(k) = 0.5 sin(2 pi 50 k 1e-3), non-zero from k = 1 on.
AMPLITUDE, FREQUENCY_HZ, DURATION_S = 0.5, 50.0, 0.0035


@pytest.fixture
def loop(ros_context, ros_executor, spin_until):
    excitation = CraneExcitationNode(context=ros_context, parameter_overrides=[
        Parameter('amplitude', value=AMPLITUDE), Parameter('frequency_hz', value=FREQUENCY_HZ),
        Parameter('duration_s', value=DURATION_S), Parameter('valve_count', value=2),
        Parameter('valve_index', value=1), SIM_TIME])
    plant = rclpy.create_node('fake_crane_plant', context=ros_context)
    commands: list[ValveCommand] = []
    publisher = plant.create_publisher(CraneJointMeasurement, CRANE_JOINT_MEASUREMENT, QOS)
    plant.create_subscription(ValveCommand, VALVE_COMMAND, commands.append, QOS)
    clock = SimClock(plant, spin_until)
    clock.watched.append(excitation)
    ros_executor.add_node(excitation)
    ros_executor.add_node(plant)
    assert spin_until(lambda: publisher.get_subscription_count() >= 1
                      and plant.count_publishers(VALVE_COMMAND) >= 1)

    def sample(sequence: int) -> ValveCommand:
        message = CraneJointMeasurement(sequence=sequence, stroke=0.3)
        stamp_s = 10.0 + sequence * 1e-3                                 # time from sample 0
        clock.advance(stamp_s)   # the excitation judges sample stamps on its (simulated) clock
        seconds_to_stamp(stamp_s, message.header.stamp)
        publisher.publish(message)
        assert spin_until(lambda: commands and commands[-1].sensor_sequence == sequence)
        return commands[-1]

    yield excitation, sample, commands
    ros_executor.remove_node(excitation)
    ros_executor.remove_node(plant)
    excitation.destroy_node()
    plant.destroy_node()


def test_each_sample_is_answered_with_the_sinusoid_on_its_valve(loop):
    _excitation, sample, commands = loop
    for k in range(4):
        command = sample(k)
        assert command.unit == ValveCommand.UNIT_NORMALIZED
        expected = AMPLITUDE * math.sin(2.0 * math.pi * FREQUENCY_HZ * k * 1e-3)
        assert list(command.current) == [0.0, pytest.approx(expected, abs=1e-12)]
    assert len(commands) == 4 and abs(commands[1].current[1]) > 0.1


def test_after_the_duration_the_input_is_zero_and_the_node_finishes(loop):
    excitation, sample, _commands = loop
    for k in range(4):
        sample(k)
    assert not excitation.finished.is_set()
    assert list(sample(4).current) == [0.0, 0.0]          # t = 4 ms > duration_s: the end
    assert excitation.finished.is_set() and excitation.exit_code == 0


def test_shutdown_sends_a_final_zero_answering_the_last_sample(loop, spin_until):
    excitation, sample, commands = loop
    sample(0)
    assert sample(1).current[1] != 0.0
    excitation.on_shutdown()
    assert spin_until(lambda: len(commands) == 3)
    final = commands[-1]
    assert (final.sensor_sequence, list(final.current)) == (1, [0.0, 0.0])
    assert final.unit == ValveCommand.UNIT_NORMALIZED


def test_the_ramp_waveform_rises_linearly_from_the_offset():
    # Paper Fig. 7: a low-rate input ramp from rest; 0 again from duration_s on.
    config = CraneExcitationConfig(amplitude=0.5, frequency_hz=1.0, offset=0.1, duration_s=2.0,
                              valve_count=1, valve_index=0, exit_when_done=True,
                              waveform='ramp')
    assert [config.input_at(t) for t in (0.0, 1.0, 1.5)] == pytest.approx([0.1, 0.35, 0.475])
    assert config.input_at(2.0) == 0.0 and config.input_at(-0.1) == 0.0
    with pytest.raises(ValueError, match='waveform'):
        CraneExcitationConfig(amplitude=0.5, frequency_hz=1.0, offset=0.0, duration_s=2.0,
                         valve_count=1, valve_index=0, exit_when_done=True, waveform='square')
