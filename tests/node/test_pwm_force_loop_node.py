"""pwm_force_controller with plant_sim's pwm_force_sensor model, in-process and in lockstep.

Both nodes share one Context and executor with a listener; the plant steps only when the
controller has answered the sample, so the run is deterministic.
"""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.core.topics import FORCE_SENSOR_STATE, VALVE_COMMAND
from hydraulic_models.yaman import YamanParameters
from hydraulic_controllers.pwm_force_controller_node import PwmForceControllerNode
from hydraulic_interfaces.msg import ControllerStatus, ForceSensorState, Reference, ValveCommand
from sim_clock import SIM_TIME
from hydraulic_plant_sim.plant_sim_node import PlantSimNode
from std_srvs.srv import Trigger

Y = YamanParameters()
TEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class Listener:
    def __init__(self, context) -> None:
        self.node = rclpy.create_node('listener', context=context)
        self.states: list[ForceSensorState] = []
        self.commands: list[ValveCommand] = []
        self.statuses: list[ControllerStatus] = []
        self.node.create_subscription(ForceSensorState, FORCE_SENSOR_STATE,
                                      self.states.append, TEST_QOS)
        self.node.create_subscription(ValveCommand, VALVE_COMMAND, self.commands.append,
                                      TEST_QOS)
        self.node.create_subscription(ControllerStatus, '/pwm_force_controller/status',
                                      self.statuses.append, TEST_QOS)
        self.start_client = self.node.create_client(Trigger, '/plant_sim/start')
        self.reference_pub = self.node.create_publisher(
            Reference, '/pwm_force_controller/reference', TEST_QOS)


@pytest.fixture
def loop(ros_context, ros_executor):
    made = []

    def make(controller_parameters=None, plant_parameters=None):
        plant = PlantSimNode(context=ros_context, parameter_overrides=[
            Parameter(name, value=value) for name, value in {
                'model': 'pwm_force_sensor', 'mode': 'lockstep', 'start_paused': True,
                'lockstep_wait_for_subscribers': 2, 'lockstep_timeout_s': 5.0,
                **(plant_parameters or {})}.items()])
        controller = PwmForceControllerNode(context=ros_context, parameter_overrides=[
            SIM_TIME] + [Parameter(name, value=value) for name, value in {
                'reference_force_n': 20.0, **(controller_parameters or {})}.items()])
        listener = Listener(ros_context)
        for node in (plant, controller, listener.node):
            ros_executor.add_node(node)
        made.extend([plant, controller, listener.node])
        return plant, controller, listener

    yield make
    for node in made:
        if hasattr(node, 'on_shutdown') and isinstance(node, PlantSimNode):
            node.on_shutdown()
        ros_executor.remove_node(node)
        node.destroy_node()


def _start(plant, listener, spin_until):
    """Release the paused plant through its ~/start service once both readers are matched."""
    assert spin_until(lambda: plant.count_subscribers(
        plant.resolve_topic_name(FORCE_SENSOR_STATE)) >= 2
        and listener.start_client.service_is_ready())
    future = listener.start_client.call_async(Trigger.Request())
    assert spin_until(future.done) and future.result().success


def _by_sequence(messages, key):
    result = {}
    for message in messages:
        result.setdefault(getattr(message, key), message)
    return result


def test_every_sample_is_answered_and_held_between_400_hz_instants(loop, spin_until):
    plant, _controller, listener = loop()
    _start(plant, listener, spin_until)
    assert spin_until(lambda: len(_by_sequence(listener.statuses, 'sensor_sequence')) >= 201,
                      timeout_s=60.0)
    # (a waiting_for_sensor status before the first sample answers no sample)
    statuses = _by_sequence([s for s in listener.statuses if s.state != 'waiting_for_sensor'],
                            'sensor_sequence')
    commands = _by_sequence(listener.commands, 'sensor_sequence')
    assert all(k in commands for k in range(200)), 'a sample went unanswered'
    running = [k for k in range(200) if statuses[k].state == 'running']
    assert running[:9] == [0, 3, 5, 8, 10, 13, 15, 18, 20]
    for k in range(1, 200):
        if statuses[k].state == 'holding':
            assert commands[k].current[0] == commands[k - 1].current[0]


def test_force_loop_moves_the_spring_to_the_reference(loop, spin_until):
    plant, _controller, listener = loop(plant_parameters={'pwm_frequency_hz': 200.0})
    _start(plant, listener, spin_until)
    assert spin_until(lambda: len(_by_sequence(listener.states, 'sequence')) >= 400,
                      timeout_s=90.0)
    states = _by_sequence(listener.states, 'sequence')
    late = [states[k].force for k in range(300, 400)]
    # P loop, tau = 1 / (Ga Kp Ks Kh/A) = 19 ms: after 0.3 s the mean is at 20 N within the
    # PWM ripple (about 2 N peak-to-peak at 200 Hz).
    assert sum(late) / len(late) == pytest.approx(20.0, abs=1.5)
    assert all(states[k].valve_current in (Y.rated_current_a, -Y.rated_current_a)
               for k in range(1, 400))   # the coil only ever sees the two PWM levels
    assert states[0].force == 0.0


def test_control_rate_change_at_runtime_makes_every_sample_an_instant(loop, spin_until):
    plant, controller, listener = loop()
    _start(plant, listener, spin_until)
    assert spin_until(lambda: len(listener.statuses) >= 20, timeout_s=60.0)
    result = controller.set_parameters([Parameter('control_rate_hz', value=1000.0)])
    assert result[0].successful
    first = _by_sequence(listener.statuses, 'sensor_sequence')
    after = max(first) + 3
    assert spin_until(lambda: max(_by_sequence(listener.statuses, 'sensor_sequence'))
                      >= after + 20, timeout_s=60.0)
    statuses = _by_sequence(listener.statuses, 'sensor_sequence')
    assert all(statuses[k].state == 'running' for k in range(after, after + 20))


@pytest.mark.parametrize('name, value', [('control_rate_hz', 0.0), ('strategy', 'pid'),
                                         ('proportional_gain', math.nan),
                                         ('feedback', 'pressure')])
def test_bad_parameter_is_rejected_and_the_old_value_kept(loop, name, value):
    _plant, controller, _listener = loop()
    old = controller.get_parameter(name).value
    result = controller.set_parameters([Parameter(name, value=value)])
    assert not result[0].successful and result[0].reason
    assert controller.get_parameter(name).value == old


def test_reference_message_in_newtons_becomes_the_deflection_reference(loop, spin_until):
    plant, controller, listener = loop()
    _start(plant, listener, spin_until)
    assert spin_until(lambda: listener.reference_pub.get_subscription_count() >= 1)
    listener.reference_pub.publish(Reference(value=[-30.0]))
    assert spin_until(lambda: listener.statuses and listener.statuses[-1].reference[0] == -30.0,
                      timeout_s=60.0)
    listener.reference_pub.publish(Reference(value=[math.nan]))
    spin_until(lambda: False, timeout_s=0.2)
    assert listener.statuses[-1].reference[0] == -30.0


def test_pulse_frequency_change_at_runtime_reaches_the_running_model(loop, spin_until):
    plant, _controller, listener = loop(plant_parameters={'pwm_frequency_hz': 10.0})
    _start(plant, listener, spin_until)
    assert spin_until(lambda: len(listener.states) >= 30, timeout_s=60.0)
    assert plant.set_parameters([Parameter('pwm_frequency_hz', value=200.0)])[0].successful
    rejected = plant.set_parameters([Parameter('pwm_frequency_hz', value=0.0)])[0]
    assert not rejected.successful and plant.get_parameter('pwm_frequency_hz').value == 200.0
    changed_at = max(_by_sequence(listener.states, 'sequence')) + 2
    assert spin_until(lambda: max(_by_sequence(listener.states, 'sequence')) >= changed_at + 40,
                      timeout_s=60.0)
    states = _by_sequence(listener.states, 'sequence')
    levels = [states[k].valve_current for k in range(changed_at, changed_at + 40)]
    # A 200 Hz carrier switches the coil at least once every 5 ms; at 10 Hz (50 ms halves
    # around zero command) 40 ms could pass without a single switch.
    switches = sum(1 for a, b in zip(levels, levels[1:]) if a != b)
    assert switches >= 8
