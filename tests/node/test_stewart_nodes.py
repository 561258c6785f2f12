"""pose_observer and stewart_controller in-process: estimates, answers, bad input, parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.core.topics import STEWART_SENSORS, VALVE_COMMAND
from hydraulic_controllers.stewart_controller_node import StewartControllerNode
from hydraulic_interfaces.msg import (ControllerStatus, PlatformPoseEstimate, StewartSensors,
                                      ValveCommand)
from hydraulic_plant_sim.core.stewart_platform import StewartPlatformConfig, holding_pressures
from sim_clock import SIM_TIME, SimClock
from stewart_observer.pose_observer_node import PoseObserverNode

TEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
CONFIG = StewartPlatformConfig()
CAP, ROD = holding_pressures(CONFIG)
FORCE = CONFIG.actuator.cap_area_m2 * CAP - CONFIG.actuator.rod_area_m2 * ROD


class FakePlant:
    """Publishes resting-platform sensor samples; collects everything the nodes publish."""

    def __init__(self, context, spin_until) -> None:
        self.node = rclpy.create_node('fake_stewart_plant', context=context)
        self.clock = SimClock(self.node, spin_until)
        self.pub = self.node.create_publisher(StewartSensors, STEWART_SENSORS, TEST_QOS)
        self.received: dict[str, list] = {}
        for topic, kind in (('platform_pose_estimate', PlatformPoseEstimate),
                            ('platform_pose_newton_raphson', PlatformPoseEstimate),
                            (VALVE_COMMAND, ValveCommand),
                            ('/stewart_controller/status', ControllerStatus)):
            self.received[topic] = []
            self.node.create_subscription(kind, topic, self.received[topic].append, TEST_QOS)

    def publish(self, sequence: int, leg_length=None) -> None:
        message = StewartSensors()
        message.header.stamp.sec, nanoseconds = divmod(sequence * 1_000_000, 1_000_000_000)
        message.header.stamp.nanosec = nanoseconds
        message.sequence = sequence
        message.leg_length = list(leg_length if leg_length is not None else [0.6079] * 6)
        message.actuator_force = FORCE.tolist()
        message.pressure_cap = CAP.tolist()
        message.pressure_rod = ROD.tolist()
        message.valve_current = [0.0] * 6
        self.clock.advance(sequence * 1e-3)
        self.pub.publish(message)


@pytest.fixture
def graph(ros_context, ros_executor, spin_until):
    made = []

    def make(node_class, **parameters):
        node = node_class(context=ros_context, parameter_overrides=[SIM_TIME] + [
            Parameter(name, value=value) for name, value in parameters.items()])
        plant = FakePlant(ros_context, spin_until)
        plant.clock.watched.append(node)
        ros_executor.add_node(node)
        ros_executor.add_node(plant.node)
        made.append((node, plant))
        return node, plant

    yield make
    for node, plant in made:
        ros_executor.remove_node(node)
        ros_executor.remove_node(plant.node)
        node.destroy_node()
        plant.node.destroy_node()


def _feed(plant, spin_until, topic, count, start=0, **kwargs):
    for sequence in range(start, start + count):
        plant.publish(sequence, **kwargs)
        assert spin_until(lambda: any(m.sensor_sequence == sequence
                                      for m in plant.received[topic][-3:]))


def test_pose_observer_converges_and_newton_raphson_solves_the_resting_platform(graph,
                                                                                spin_until):
    node, plant = graph(PoseObserverNode, initial_posture=[0.01, 0.0, 0.56, 0.0, 0.0, 0.0])
    _feed(plant, spin_until, 'platform_pose_newton_raphson', 150)
    estimate = plant.received['platform_pose_estimate'][-1]
    assert estimate.method == PlatformPoseEstimate.METHOD_OBSERVER
    assert list(estimate.posture) == pytest.approx([0, 0, 0.55, 0, 0, 0], abs=1e-4)
    assert estimate.valid
    assert not plant.received['platform_pose_estimate'][0].valid     # 1 cm off: not yet
    solution = plant.received['platform_pose_newton_raphson'][-1]
    assert solution.valid and solution.iterations >= 1
    assert list(solution.posture) == pytest.approx([0, 0, 0.55, 0, 0, 0], abs=1e-9)
    assert solution.residual < 1e-9


def test_pose_observer_marks_unreachable_lengths_invalid(graph, spin_until):
    node, plant = graph(PoseObserverNode)
    _feed(plant, spin_until, 'platform_pose_newton_raphson', 3)
    _feed(plant, spin_until, 'platform_pose_newton_raphson', 1, start=3, leg_length=[5.0] * 6)
    assert not plant.received['platform_pose_newton_raphson'][-1].valid
    _feed(plant, spin_until, 'platform_pose_estimate', 1, start=4,
          leg_length=[math.nan] * 6)
    assert not plant.received['platform_pose_estimate'][-1].valid


@pytest.mark.parametrize('leg_length', [[0.0] + [0.6079] * 5, [0.0] * 6, [-0.6079] * 6])
def test_pose_observer_rejects_a_zero_leg_length_and_goes_on(graph, spin_until, leg_length):
    node, plant = graph(PoseObserverNode)
    _feed(plant, spin_until, 'platform_pose_newton_raphson', 3)
    _feed(plant, spin_until, 'platform_pose_estimate', 1, start=3, leg_length=leg_length)
    assert not plant.received['platform_pose_estimate'][-1].valid
    assert node._guard.samples_rejected.by_kind == {'out_of_range': 1}
    _feed(plant, spin_until, 'platform_pose_newton_raphson', 3, start=4)    # still answering
    assert plant.received['platform_pose_newton_raphson'][-1].valid


def test_controller_answers_each_sample_waits_for_the_observer_then_runs(graph, spin_until):
    node, plant = graph(StewartControllerNode, reference_source='hold',
                        observer_initial_posture=[0.0, 0.0, 0.56, 0.0, 0.0, 0.0])
    _feed(plant, spin_until, VALVE_COMMAND, 150)
    commands = plant.received[VALVE_COMMAND]
    assert [c.sensor_sequence for c in commands] == list(range(150))
    assert all(len(c.current) == 6 for c in commands)
    statuses = plant.received['/stewart_controller/status']
    assert spin_until(lambda: len(statuses) >= 150)
    states = [s.state for s in statuses if s.state != 'waiting_for_sensor']
    assert states[0] == 'waiting_for_observer' and states[-1] == 'running'
    assert all(list(c.current) == [0.0] * 6 for c, s in zip(commands, states)
               if s == 'waiting_for_observer')
    # Holding the resting platform at its start posture needs (almost) no flow.
    assert max(abs(v) for v in commands[-1].current) < 1e-4


def test_controller_commands_zero_on_non_finite_sensors(graph, spin_until):
    node, plant = graph(StewartControllerNode, reference_source='hold',
                        start_when_converged=False)
    _feed(plant, spin_until, VALVE_COMMAND, 3)
    _feed(plant, spin_until, VALVE_COMMAND, 1, start=3, leg_length=[math.nan] + [0.6079] * 5)
    assert list(plant.received[VALVE_COMMAND][-1].current) == [0.0] * 6
    statuses = plant.received['/stewart_controller/status']
    assert spin_until(lambda: statuses and statuses[-1].sensor_sequence == 3)
    assert statuses[-1].state in ('invalid_sensor', 'estimate_unhealthy')


def test_controller_commands_zero_on_a_zero_leg_length(graph, spin_until):
    node, plant = graph(StewartControllerNode, reference_source='hold',
                        start_when_converged=False)
    _feed(plant, spin_until, VALVE_COMMAND, 3)
    _feed(plant, spin_until, VALVE_COMMAND, 1, start=3, leg_length=[0.0] * 6)
    assert list(plant.received[VALVE_COMMAND][-1].current) == [0.0] * 6
    statuses = plant.received['/stewart_controller/status']
    assert spin_until(lambda: statuses and statuses[-1].sensor_sequence == 3)
    assert statuses[-1].state == 'invalid_sensor'
    assert statuses[-1].samples_rejected == 1
    _feed(plant, spin_until, VALVE_COMMAND, 3, start=4)                    # still answering


def test_controller_gains_change_at_runtime_and_bad_ones_are_rejected(graph):
    node, _plant = graph(StewartControllerNode)
    assert node.set_parameters([Parameter('k_tau', value=300.0)])[0].successful
    assert node._controller.config.k_tau == 300.0
    result = node.set_parameters([Parameter('kp', value=[1.0, 2.0])])[0]
    assert not result.successful and 'kp' in result.reason
    result = node.set_parameters([Parameter('kd', value=[1.0, 1.0, 1.0, 1.0, 1.0, -1.0])])[0]
    assert not result.successful
    assert not node.set_parameters([Parameter('k_tau', value=math.nan)])[0].successful
    assert np.all(np.asarray(node._controller.config.kd) > 0)


def test_controller_follows_a_topic_reference_and_rejects_a_malformed_one(graph, spin_until):
    from hydraulic_interfaces.msg import Reference

    node, plant = graph(StewartControllerNode, reference_source='topic',
                        start_when_converged=False)
    publisher = plant.node.create_publisher(Reference, '/stewart_controller/reference', TEST_QOS)
    target = [0.0, 0.0, 0.56, 0.0, 0.01, 0.0]
    assert spin_until(lambda: publisher.get_subscription_count() > 0)
    publisher.publish(Reference(value=[1.0, 2.0]))                  # wrong size: ignored
    publisher.publish(Reference(value=target))
    statuses = plant.received['/stewart_controller/status']
    for sequence in range(30):
        plant.publish(sequence)
        assert spin_until(lambda: statuses and statuses[-1].sensor_sequence == sequence)
        if list(statuses[-1].reference) == pytest.approx(target):
            break
    assert list(statuses[-1].reference) == pytest.approx(target)
    # 1 cm above: the legs are told to extend.
    assert min(plant.received[VALVE_COMMAND][-1].current) > 0.0


def test_a_stale_topic_reference_is_held_with_zero_rates(graph, spin_until):
    from hydraulic_interfaces.msg import Reference

    node, plant = graph(StewartControllerNode, reference_source='topic',
                        start_when_converged=False, reference_timeout_s=0.005)
    publisher = plant.node.create_publisher(Reference, '/stewart_controller/reference', TEST_QOS)
    assert spin_until(lambda: publisher.get_subscription_count() > 0)
    _feed(plant, spin_until, VALVE_COMMAND, 2)
    publisher.publish(Reference(value=[0.0, 0.0, 0.55, 0.0, 0.0, 0.0],
                                first_derivative=[0.0, 0.0, 0.1, 0.0, 0.0, 0.0]))
    assert spin_until(lambda: node._topic_reference is not None)
    assert node._reference(0.002).rate[2] == pytest.approx(0.1)
    assert node._reference(0.5).rate[2] == 0.0                # 0.5 s later: stale
    assert node._reference(0.5).value[2] == pytest.approx(0.55)
