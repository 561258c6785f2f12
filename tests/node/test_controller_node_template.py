"""The controller template (hydraulic_common.controller_node) through a minimal stand-in.

``StandIn`` is the smallest controller the template allows: a table of two rows plus the
guard's, a config, and ``u = gain * velocity``. Its sample callback is called directly
(stamped on the node's own clock) and the command and status publishers are captured, so the
chain is checked without DDS in between; the watchdog test spins the node for its timer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest
from rclpy.parameter import Parameter

from hydraulic_common.core.topics import ACTUATOR_STATE
from hydraulic_common.diagnostics import diagnostics_parameter_rows
from hydraulic_common.output_readers import reader_wait_parameter_rows
from hydraulic_common.core.controller_guard import GuardConfig, InputRejected
from hydraulic_common.controller_node import INVALID_SENSOR, ControllerNode, Cycle
from hydraulic_common.conversions import seconds_to_stamp
from hydraulic_common.guarded_controller import (REFERENCE_TIMEOUT_ROW, guard_config,
                                                 guard_parameter_rows)
from hydraulic_common.parameters import ParameterSpec, ParameterTable
from hydraulic_controllers.pwm_force_controller_node import PwmForceControllerNode
from hydraulic_interfaces.msg import ActuatorState, ForceSensorState, Reference
from wire import as_command as _as_command

LIMIT_A = 0.02

STAND_IN_PARAMETERS = ParameterTable([
    ParameterSpec('gain_a_s_per_m', 0.1, 'u = gain * velocity.', 'A s/m', 0.0, 10.0),
    ParameterSpec('current_limit_a', LIMIT_A, 'Largest current.', 'A', 1e-6, 1.0),
    REFERENCE_TIMEOUT_ROW,
] + guard_parameter_rows() + diagnostics_parameter_rows()
    + reader_wait_parameter_rows())


@dataclass(frozen=True)
class StandInConfig:
    gain_a_s_per_m: float
    current_limit_a: float
    reference_timeout_s: float
    guard: GuardConfig

    def __post_init__(self) -> None:
        if self.gain_a_s_per_m > self.current_limit_a * 100.0:
            raise ValueError(f'gain_a_s_per_m {self.gain_a_s_per_m} is more than 100 x '
                             f'current_limit_a')


class StandIn(ControllerNode):
    parameters = STAND_IN_PARAMETERS
    sample_type, sample_topic = ActuatorState, ACTUATOR_STATE

    def __init__(self, **kwargs) -> None:
        self.resumed_at: list[float] = []
        self.reconfigured: list[frozenset[str]] = []
        self.stopped: list[tuple[bool, bool]] = []
        super().__init__('stand_in', **kwargs)

    @staticmethod
    def build_config(values) -> StandInConfig:
        return StandInConfig(float(values['gain_a_s_per_m']), float(values['current_limit_a']),
                             float(values['reference_timeout_s']), guard_config(values))

    def on_configure(self, config: StandInConfig) -> None:
        self.configured_with = config

    def on_reconfigure(self, config, previous, changed) -> None:
        assert self._config is config and previous is not config
        self.reconfigured.append(changed)

    def _on_reference(self, message: Reference) -> None:
        pass

    def strategy(self) -> str:
        return 'stand_in'

    def command_limit(self) -> float:
        return self._config.current_limit_a

    def screen(self, sample: ActuatorState) -> bool:
        if sample.pressure_a < 0.0:
            raise InputRejected('negative_pressure', 'pressure_a < 0')
        return True

    def on_resume(self, sample, stamp_s: float) -> None:
        self.resumed_at.append(stamp_s)

    def compute(self, sample: ActuatorState, stamp_s: float) -> Cycle:
        if not math.isfinite(sample.force):
            raise InputRejected('non_finite', f'non-finite force {sample.force}')
        return Cycle((self._config.gain_a_s_per_m * sample.velocity,), detail=sample.force)

    def fill_status(self, status, sample, cycle: Cycle) -> None:
        status.measured[0] = sample.force if cycle.detail is None else cycle.detail

    def on_stop(self, acked: bool, plant_gone: bool) -> None:
        self.stopped.append((acked, plant_gone))


class Captured:
    """The node's commands and statuses as (sequence, currents) / field tuples."""

    def __init__(self, node: ControllerNode) -> None:
        self.commands: list[tuple[int, list[float]]] = []
        self.statuses: list[tuple] = []
        node._output.publisher.publish = lambda data: self.commands.append(
            (lambda message: (message.sensor_sequence, list(message.current)))(
                _as_command(data)))
        # The node fills one status message again each cycle: copy what matters now.
        node._status_pub.publish = lambda s: self.statuses.append(
            (s.sensor_sequence, s.strategy, s.state, list(s.command), list(s.measured),
             s.samples_rejected, s.stale_sensor_events))


def _sample(node, sequence: int, age_s: float = 0.0, **fields) -> ActuatorState:
    message = ActuatorState(sequence=sequence, **fields)
    seconds_to_stamp(node.get_clock().now().nanoseconds * 1e-9 - age_s, message.header.stamp)
    return message


@pytest.fixture
def stand_in(ros_context):
    made = []

    def make(**parameters):
        node = StandIn(context=ros_context, parameter_overrides=[
            Parameter(name, value=value) for name, value in parameters.items()])
        made.append(node)
        return node, Captured(node)

    yield make
    for node in made:
        node.destroy_node()


def test_each_sample_gets_the_laws_command_and_one_status(stand_in):
    node, out = stand_in()
    assert node.configured_with is node._config
    node._on_sample(_sample(node, 7, force=100.0, velocity=0.05))
    node._on_sample(_sample(node, 8, force=101.0, velocity=1.0))      # 0.1 A: clamped
    assert out.commands == [(7, [pytest.approx(0.005)]), (8, [LIMIT_A])]
    assert [s[:4] for s in out.statuses] == [(7, 'stand_in', 'running', [pytest.approx(0.005)]),
                                             (8, 'stand_in', 'running', [LIMIT_A])]
    assert [s[4] for s in out.statuses] == [[100.0], [101.0]]
    assert node._cycles == 2


def test_a_non_finite_law_output_gives_a_zero_command(stand_in):
    node, out = stand_in()
    for sequence, velocity in enumerate([math.inf, -math.inf, math.nan]):
        node._on_sample(_sample(node, sequence, force=1.0, velocity=velocity))
    assert out.commands == [(0, [0.0]), (1, [0.0]), (2, [0.0])]
    assert [s[3] for s in out.statuses] == [[0.0]] * 3


def test_values_the_law_refuses_are_answered_with_zero_and_counted(stand_in):
    node, out = stand_in()
    node._on_sample(_sample(node, 3, force=math.nan, velocity=0.05))
    assert out.commands == [(3, [0.0])]
    sequence, _strategy, state, command, measured, rejected, _stale = out.statuses[0]
    assert (sequence, state, command, rejected) == (3, INVALID_SENSOR, [0.0], 1)
    assert math.isnan(measured[0])
    assert node._guard.samples_rejected.by_kind == {'non_finite': 1}
    assert node._cycles == 1


def test_stale_future_and_screened_samples_are_counted_not_answered(stand_in):
    node, out = stand_in(sensor_timeout_s=0.1)
    node._on_sample(_sample(node, 1, age_s=1.0, force=1.0))            # stale on arrival
    node._on_sample(_sample(node, 2, age_s=-1.0, force=1.0))           # 1 s in the future
    node._on_sample(_sample(node, 3, force=1.0, pressure_a=-1.0))      # screened out
    assert out.commands == [] and out.statuses == []
    assert node._guard.samples_rejected.by_kind == {'too_old': 1, 'future': 1,
                                                    'negative_pressure': 1}
    assert node._cycles == 0


def test_samples_stopping_give_exactly_one_zero_command_then_a_resume(stand_in, ros_executor,
                                                                      spin_until):
    node, out = stand_in(sensor_timeout_s=0.02)
    ros_executor.add_node(node)
    try:
        node._on_sample(_sample(node, 5, force=1.0, velocity=0.1))
        assert out.commands == [(5, [pytest.approx(0.01)])]
        assert spin_until(lambda: len(out.commands) == 2)
        assert out.commands[1] == (5, [0.0])                  # answers the last sample seen
        spin_until(lambda: False, timeout_s=0.2)
        assert len(out.commands) == 2 and node._guard.state == 'stale_sensor'
        assert node.resumed_at == []
        node._on_sample(_sample(node, 6, force=1.0, velocity=0.1))
        assert out.commands[2] == (6, [pytest.approx(0.01)])
        assert len(node.resumed_at) == 1 and node._guard.state == 'running'
        assert out.statuses[-1][-1] == 1                      # stale_sensor_events
    finally:
        ros_executor.remove_node(node)


def test_a_parameter_change_arrives_whole_and_a_bad_one_is_refused_with_the_reason(stand_in):
    node, _out = stand_in()
    before = node._config
    result = node.set_parameters_atomically([Parameter('gain_a_s_per_m', value=5.0)])
    assert not result.successful and 'gain_a_s_per_m' in result.reason
    assert node._config is before and node.reconfigured == []
    result = node.set_parameters_atomically([Parameter('gain_a_s_per_m', value=0.5),
                                             Parameter('sensor_timeout_s', value=0.5)])
    assert result.successful
    assert node.reconfigured == [frozenset({'gain_a_s_per_m', 'sensor_timeout_s'})]
    assert node._config.gain_a_s_per_m == 0.5
    assert node._guard.config.sensor_timeout_s == 0.5


def test_shutdown_sends_a_final_zero_for_the_last_sample(stand_in):
    node, out = stand_in()
    node.on_shutdown()
    assert out.commands == [] and node.stopped == [(True, False)]   # nothing sent: nothing
    node._on_sample(_sample(node, 9, force=1.0, velocity=0.1))
    node.on_shutdown()
    assert out.commands[-1] == (9, [0.0])


def test_pwm_controller_answers_a_non_finite_reading_between_instants_with_zero(ros_context):
    # 400 Hz law on 1 kHz samples: sample 1 falls between two control instants.
    node = PwmForceControllerNode(context=ros_context, parameter_overrides=[
        Parameter('reference_force_n', value=20.0)])
    out = Captured(node)
    try:
        now_s = node.get_clock().now().nanoseconds * 1e-9 - 0.01
        for sequence, deflection in enumerate([1e-3, math.nan]):
            message = ForceSensorState(sequence=sequence, deflection=deflection)
            seconds_to_stamp(now_s + sequence * 1e-3, message.header.stamp)
            node._on_sample(message)
        assert out.commands[0][1][0] != 0.0
        assert out.commands[1] == (1, [0.0])
        assert out.statuses[1][2] == INVALID_SENSOR
    finally:
        node.destroy_node()


def test_a_repeated_sample_gets_the_same_answer_and_does_not_advance_the_law(ros_context):
    # A lockstep plant republishes its first sample until it is answered; when both copies
    # reach the controller, the observer and co-state must still advance once per sample, or
    # the run would depend on the load.
    from hydraulic_controllers.force_controller_node import ForceControllerNode

    def commands(repeat_first: bool) -> list:
        node = ForceControllerNode(context=ros_context, parameter_overrides=[
            Parameter('strategy', value='state_feedback_integral'),
            Parameter('reference_force_n', value=500.0)])
        out = Captured(node)
        try:
            start_s = node.get_clock().now().nanoseconds * 1e-9 - 0.01
            for sequence in range(5):
                message = ActuatorState(sequence=sequence, force=20.0 * sequence)
                seconds_to_stamp(start_s + sequence * 1e-3, message.header.stamp)
                node._on_sample(message)
                if repeat_first and sequence == 0:
                    node._on_sample(message)
            assert node.samples_repeated == (1 if repeat_first else 0)
            return out.commands
        finally:
            node.destroy_node()

    once, twice = commands(False), commands(True)
    assert twice[0] == twice[1] == once[0]
    assert twice[:1] + twice[2:] == once
    assert len({tuple(current) for _, current in once}) == 5     # the law did move each time
