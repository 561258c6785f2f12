"""The 1 kHz streams' QoS follows the node's clock (hydraulic_common.qos): best effort in
realtime, reliable and transient-local in lockstep; the standard override makes a realtime
stream reliable."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from hydraulic_common.core.topics import ACTUATOR_STATE, VALVE_COMMAND
from hydraulic_controllers.force_controller_node import ForceControllerNode
from hydraulic_plant_sim.plant_sim_node import PlantSimNode

BEST_EFFORT = (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
RELIABLE = (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)


def _offered(node, topic: str) -> tuple:
    (info,) = [i for i in node.get_publishers_info_by_topic(topic)
               if i.node_name == node.get_name()]
    return info.qos_profile.reliability, info.qos_profile.durability


def _requested(node, topic: str) -> ReliabilityPolicy:
    (info,) = [i for i in node.get_subscriptions_info_by_topic(topic)
               if i.node_name == node.get_name()]
    return info.qos_profile.reliability


def _make(node_class, context, **parameters):
    return node_class(context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in parameters.items()])


@pytest.mark.parametrize('mode, offered, requested', [
    ('realtime', BEST_EFFORT, ReliabilityPolicy.BEST_EFFORT),
    ('lockstep', RELIABLE, ReliabilityPolicy.RELIABLE)])
def test_the_plant_offers_and_asks_by_its_mode(ros_context, mode, offered, requested):
    plant = _make(PlantSimNode, ros_context, mode=mode, start_paused=True)
    try:
        assert plant.streams_realtime() == (mode == 'realtime')
        assert _offered(plant, ACTUATOR_STATE) == offered
        assert _offered(plant, '/plant_status') == offered
        assert _requested(plant, VALVE_COMMAND) == requested
    finally:
        plant.on_shutdown()
        plant.destroy_node()


@pytest.mark.parametrize('sim_time, offered, requested', [
    (False, BEST_EFFORT, ReliabilityPolicy.BEST_EFFORT),
    (True, RELIABLE, ReliabilityPolicy.RELIABLE)])
def test_a_controller_offers_and_asks_by_its_clock(ros_context, sim_time, offered, requested):
    controller = _make(ForceControllerNode, ros_context, use_sim_time=sim_time)
    try:
        assert _offered(controller, VALVE_COMMAND) == offered
        assert _offered(controller, '/force_controller/status') == offered
        assert _requested(controller, ACTUATOR_STATE) == requested
    finally:
        controller.destroy_node()


def test_the_override_makes_a_realtime_stream_reliable(ros_context):
    controller = _make(ForceControllerNode, ros_context, **{
        f'qos_overrides./{VALVE_COMMAND}.publisher.reliability': 'reliable'})
    try:
        assert _offered(controller, VALVE_COMMAND)[0] == ReliabilityPolicy.RELIABLE
        assert _offered(controller, '/force_controller/status') == BEST_EFFORT   # not its
    finally:
        controller.destroy_node()
