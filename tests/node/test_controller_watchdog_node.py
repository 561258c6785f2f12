"""Every controller's sensor watchdog and stamp checks, through its real subscriptions.

Each controller runs with ``use_sim_time``; a fake plant publishes ``/clock`` and samples, as
a lockstep plant_sim does. Pinned down for force, PWM, crane, stewart controllers and the
excitation:

* before the first fresh sample nothing is commanded and ``~/status`` says waiting_for_sensor;
* a sample stamped in the future or too old is not answered and is counted;
* samples stop while simulated time goes on -> exactly one zero command answering the last
  sample, ``stale_sensor``, then nothing; the same when ``/clock`` stops too (wall clock);
* a fresh sample afterwards is answered again; the force loop resumes without a jump.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hydraulic_common.conversions import seconds_to_stamp
from hydraulic_common.core.topics import (ACTUATOR_STATE, CRANE_JOINT_MEASUREMENT,
                                          FORCE_SENSOR_STATE, STEWART_SENSORS, VALVE_COMMAND)
from hydraulic_controllers.crane_controller_node import CraneControllerNode
from hydraulic_controllers.force_controller_node import ForceControllerNode
from hydraulic_controllers.pwm_force_controller_node import PwmForceControllerNode
from hydraulic_controllers.stewart_controller_node import StewartControllerNode
from hydraulic_identification.crane_excitation_node import CraneExcitationNode
from hydraulic_interfaces.msg import (ActuatorState, ControllerStatus, CraneJointMeasurement,
                                      ForceSensorState, StewartSensors, ValveCommand)
from hydraulic_plant_sim.plants import PLANTS
from sim_clock import SIM_TIME, SimClock

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
T0_S = 1.0           # simulated time of the first sample [s]
TIMEOUT_S = 0.05     # sensor_timeout_s of the controllers under test [s]


def _stewart_sample(sequence: int) -> StewartSensors:
    return StewartSensors(sequence=sequence, leg_length=[0.6079] * 6,
                          actuator_force=[1000.0] * 6, pressure_cap=[5e6] * 6,
                          pressure_rod=[1e6] * 6, valve_current=[0.0] * 6)


@dataclass(frozen=True)
class Case:
    node_class: type
    name: str
    topic: str
    sample: Callable[[int], object]
    valves: int
    parameters: tuple = ()


CASES = [
    Case(ForceControllerNode, 'force_controller', ACTUATOR_STATE,
         lambda k: ActuatorState(sequence=k, force=400.0), 1,
         (('reference_force_n', 500.0),)),
    Case(PwmForceControllerNode, 'pwm_force_controller', FORCE_SENSOR_STATE,
         lambda k: ForceSensorState(sequence=k, deflection=1e-3), 1,
         (('reference_force_n', 20.0), ('control_rate_hz', 1000.0))),
    Case(CraneControllerNode, 'crane_controller', CRANE_JOINT_MEASUREMENT,
         lambda k: CraneJointMeasurement(sequence=k, stroke=0.3), 1,
         (('trajectory', 'A'),)),
    Case(StewartControllerNode, 'stewart_controller', STEWART_SENSORS, _stewart_sample, 6,
         (('start_when_converged', False), ('reference_source', 'hold'))),
    Case(CraneExcitationNode, 'crane_excitation', CRANE_JOINT_MEASUREMENT,
         lambda k: CraneJointMeasurement(sequence=k, stroke=0.3), 1,
         (('exit_when_done', False),)),
]


class FakePlant:
    def __init__(self, context, spin_until, case: Case, controller) -> None:
        self.node = rclpy.create_node('fake_plant', context=context)
        self.case = case
        self.spin_until = spin_until
        self.commands: list[ValveCommand] = []
        self.statuses: list[ControllerStatus] = []
        self.publisher = self.node.create_publisher(type(case.sample(0)), case.topic, QOS)
        self.node.create_subscription(ValveCommand, VALVE_COMMAND, self.commands.append, QOS)
        self.node.create_subscription(ControllerStatus, f'/{case.name}/status',
                                      self.statuses.append, QOS)
        self.clock = SimClock(self.node, spin_until)
        self.clock.watched.append(controller)
        self.time_s = T0_S

    def publish(self, sequence: int, stamp_s: float):
        message = self.case.sample(sequence)
        seconds_to_stamp(stamp_s, message.header.stamp)
        self.publisher.publish(message)

    def fresh(self, sequence: int) -> ValveCommand:
        """Advance the clock one sample, publish it, return its answer."""
        self.time_s = T0_S + sequence * 1e-3
        self.clock.advance(self.time_s)
        expected = len(self.commands) + 1
        self.publish(sequence, self.time_s)
        assert self.spin_until(lambda: len(self.commands) >= expected), \
            f'fresh sample {sequence} not answered'
        return self.commands[-1]

    def quiet(self, seconds: float) -> None:
        self.spin_until(lambda: False, timeout_s=seconds)


@pytest.fixture
def graph(ros_context, ros_executor, spin_until):
    made = []

    def make(case: Case, **overrides):
        parameters = {'sensor_timeout_s': TIMEOUT_S, 'sensor_wall_timeout_s': 2.0,
                      **dict(case.parameters), **overrides}
        controller = case.node_class(context=ros_context, parameter_overrides=[SIM_TIME] + [
            Parameter(name, value=value) for name, value in parameters.items()])
        plant = FakePlant(ros_context, spin_until, case, controller)
        for node in (controller, plant.node):
            ros_executor.add_node(node)
        made.append((controller, plant))
        assert spin_until(lambda: plant.publisher.get_subscription_count() >= 1)
        plant.clock.advance(T0_S)
        return controller, plant

    yield make
    for controller, plant in made:
        for node in (plant.node, controller):
            ros_executor.remove_node(node)
            node.destroy_node()


@pytest.mark.parametrize('case', CASES, ids=[case.name for case in CASES])
def test_controller_waits_rejects_goes_stale_once_and_resumes(graph, case):
    controller, plant = graph(case)
    # Nothing before the first fresh sample; the status says why.
    assert plant.spin_until(lambda: any(s.state == 'waiting_for_sensor'
                                        for s in plant.statuses))
    assert plant.commands == []
    for sequence in range(10):
        plant.fresh(sequence)
    answered = len(plant.commands)
    # Stamped 1 s in the future, 1 s old: rejected, not answered, counted.
    plant.publish(10, plant.time_s + 1.0)
    plant.publish(10, plant.time_s - 1.0)
    plant.quiet(0.2)
    assert len(plant.commands) == answered
    assert controller._guard.samples_rejected.by_kind == {'future': 1, 'too_old': 1}
    # Samples stop, simulated time goes on: one zero command for the last sample, then none.
    plant.clock.advance(plant.time_s + 2 * TIMEOUT_S)
    assert plant.spin_until(lambda: len(plant.commands) > answered), 'no zero command'
    plant.quiet(0.2)
    plant.clock.advance(plant.time_s + 10 * TIMEOUT_S)
    plant.quiet(0.2)
    assert len(plant.commands) == answered + 1
    final = plant.commands[-1]
    assert list(final.current) == [0.0] * case.valves and final.sensor_sequence == 9
    assert plant.spin_until(lambda: any(s.state == 'stale_sensor' and s.stale_sensor_events == 1
                                        and s.samples_rejected == 2 for s in plant.statuses))
    # A fresh sample: answered again.
    plant.time_s += 20 * TIMEOUT_S
    plant.clock.advance(plant.time_s)
    plant.publish(11, plant.time_s)
    assert plant.spin_until(lambda: len(plant.commands) == answered + 2)
    assert plant.commands[-1].sensor_sequence == 11
    assert controller._guard.state == 'running'


@pytest.mark.parametrize('case', CASES[:1], ids=[CASES[0].name])
def test_stale_on_the_wall_clock_when_clock_and_samples_stop(graph, case):
    controller, plant = graph(case, sensor_wall_timeout_s=0.3)
    for sequence in range(5):
        plant.fresh(sequence)
    started = time.monotonic()
    assert plant.spin_until(lambda: len(plant.commands) == 6, timeout_s=5.0)
    assert time.monotonic() - started >= 0.3 - 0.02   # not before the wall timeout
    assert list(plant.commands[-1].current) == [0.0]
    assert controller._guard.state == 'stale_sensor'


@pytest.mark.parametrize('strategy', ['force_feedback', 'state_feedback',
                                      'state_feedback_integral'])
def test_force_loop_resumes_after_an_outage_without_a_bigger_step_than_normal(graph, strategy):
    # The fake plant is the force_actuator model itself, stepped 1 ms per answered sample.
    adapter = PLANTS['force_actuator']
    model = adapter.make_model(adapter.build_config(
        {spec.name: spec.default for spec in adapter.parameters}))
    case = CASES[0]
    _controller, plant = graph(case, strategy=strategy)

    def run(first: int, count: int) -> list[float]:
        currents = []
        for sequence in range(first, first + count):
            plant.case = Case(case.node_class, case.name, case.topic,
                              lambda k: _state(k, model), 1)
            command = plant.fresh(sequence)
            currents.append(command.current[0])
            model.step(command.current[0], 1e-3)
        return currents

    before = run(0, 300)
    # Outage: 0.2 s of simulated time without samples; the valve gets the zero command.
    plant.clock.advance(plant.time_s + 0.2)
    assert plant.spin_until(lambda: plant.commands[-1].current[0] == 0.0)
    for _ in range(200):
        model.step(0.0, 1e-3)
    after = run(500, 100)
    # Normal: the steps of the first run, from the valve at 0 A at start-up on; the resume
    # also starts from the 0 A the outage left.
    normal = max(abs(b - a) for a, b in zip([0.0] + before, before))
    resume = max(abs(b - a) for a, b in zip([0.0] + after, after))
    print(f'{strategy}: largest command step {normal:.3g} A in normal running, '
          f'{resume:.3g} A at the resume after a 0.2 s outage')
    assert resume <= normal, f'resume step {resume:.3g} A > normal {normal:.3g} A'


def _state(sequence: int, model) -> ActuatorState:
    message = ActuatorState(sequence=sequence)
    PLANTS['force_actuator'].fill_state(message, model.measurement())
    return message


def test_force_reference_is_held_when_stale_and_a_future_stamped_one_is_refused(graph):
    from hydraulic_interfaces.msg import Reference

    controller, plant = graph(CASES[0], reference_timeout_s=0.005,
                              proportional_gain_a_per_n=1e-5)
    references = plant.node.create_publisher(Reference, '/force_controller/reference', QOS)
    assert plant.spin_until(lambda: references.get_subscription_count() >= 1)
    plant.fresh(0)
    references.publish(Reference(value=[300.0]))          # unstamped: fresh on arrival
    assert plant.spin_until(lambda: controller._reference_n == 300.0)
    future = Reference(value=[900.0])
    seconds_to_stamp(plant.time_s + 1.0, future.header.stamp)
    references.publish(future)
    assert plant.spin_until(lambda: controller._guard.references_rejected.total == 1)
    states = []
    for sequence in range(1, 12):
        command = plant.fresh(sequence)
        # Held: Kp (300 N - 400 N) on every sample, fresh or stale.
        assert command.current[0] == pytest.approx(1e-5 * (300.0 - 400.0), rel=1e-12)
    assert plant.spin_until(lambda: any(s.sensor_sequence == 11 for s in plant.statuses))
    states = {s.sensor_sequence: s.state for s in plant.statuses if s.sensor_sequence}
    assert states[2] == 'running' and states[11] == 'stale_reference'
