"""Property-based and volume fuzzing of every path from a message to a valve current (no ROS).

Plant: the decision plant_sim's ``valve_command`` callback makes (``CommandGate``) and the
schedule it feeds (``CommandSchedule``, whose segments are the currents the model integrates).
Controllers: the chain each node's sample and reference callbacks run - the input guard
(stamp window, sizes, finiteness), the control law, the output guard ``safe_command`` - for
the force, PWM and crane laws and the excitation (stewart_controller's law is too slow for
volume here: the node tier drives its real callback).

Property checked everywhere: no current that reaches a valve (plant) or is sent (controller) is
non-finite or beyond its limit, and nothing raises except the documented rejections.

Volume: numpy draws ``PLANT_COMMANDS`` commands for the plant (2 x 10^5 in the suite, 10^6
in the bench: ``tests/volume.py``) and ``CONTROLLER_SAMPLES`` per controller law; hypothesis
adds structured and shrinking cases (a third to a quarter of the bench's examples in the
suite). The counts are printed (``pytest -s``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hydraulic_common.core.controller_guard import (GuardConfig, InputRejected, SensorWatchdog,
                                                    require_finite, safe_command)
from hydraulic_common.core.valve_command import CommandGate, CommandRejected
from hydraulic_controllers.core.conrad_jensen_force import (STRATEGIES,
                                                            ConradJensenForceController,
                                                            ForceControlSpec,
                                                            design_force_control)
from hydraulic_controllers.core.crane_feedforward import CraneController, CraneControllerConfig
from hydraulic_controllers.core.force_feedback import ForceFeedbackConfig
from hydraulic_controllers.core.pwm_force_control import PwmForceControlConfig, PwmForceController
from hydraulic_plant_sim.core.command_schedule import CommandSchedule
from volume import volume

PLANT_COMMANDS = volume(200_000, 1_000_000)   # blocks of 10^5 alternate 1 and 6 valves
CONTROLLER_SAMPLES = 100_000      # PWM and crane laws each
FORCE_SAMPLES = 40_000            # per force strategy (5): the numpy observer is the slow one
PERIOD_S = 1e-3
RATED_A = 0.02
TIMEOUT_S = 0.02
TOLERANCE_S = 0.005

# Values a hostile or broken publisher sends: ordinary, beyond rating, huge, tiny, specials.
_SPECIALS = np.array([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 0.0,
                      RATED_A, -RATED_A, 1.0, -1.0, 1e6])


def _hostile_values(rng: np.random.Generator, shape, scale: float) -> np.ndarray:
    values = rng.normal(0.0, scale, shape)
    special = rng.random(shape) < 0.1
    values[special] = rng.choice(_SPECIALS, int(special.sum()))
    return values


def _assert_safe(currents, limit: float, what: str) -> None:
    for value in currents:
        assert math.isfinite(value) and abs(value) <= limit, f'{what}: unsafe current {value}'


# --- the plant ------------------------------------------------------------------------------

class _Plant:
    """gate + schedule, driven as plant_sim drives them in lockstep."""

    def __init__(self, valve_count: int) -> None:
        self.gate = CommandGate(valve_count, RATED_A)
        self.schedule = CommandSchedule(valve_count, TIMEOUT_S)
        self.step = 0
        self.applied = 0

    def command(self, current, unit, sequence, stamp_s) -> None:
        now_s = self.step * PERIOD_S
        try:
            currents, _ = self.gate.admit(current, unit, sequence, stamp_s, now_s, self.step,
                                          TIMEOUT_S, TOLERANCE_S)
        except CommandRejected:
            return
        _assert_safe(currents, RATED_A, 'admitted')
        assert len(currents) == self.gate.valve_count
        self.schedule.submit(tuple(currents), now_s, sequence * PERIOD_S + 1e-3)
        self.applied += 1

    def advance(self) -> None:
        for segment in self.schedule.segments(self.step * PERIOD_S,
                                              (self.step + 1) * PERIOD_S):
            _assert_safe(segment.current_a, RATED_A, 'applied')
        self.step += 1


def test_random_commands_never_apply_an_unsafe_current() -> None:
    rng = np.random.default_rng(20261212)
    plants = {1: _Plant(1), 6: _Plant(6)}
    block = 100_000
    sent = 0
    while sent < PLANT_COMMANDS:
        valve_count = 1 if sent % (2 * block) == 0 else 6
        plant = plants[valve_count]
        sizes = rng.choice([valve_count] * 6 + [0, 1, 2, 5, 6, 7], block)
        units = rng.choice([0, 0, 0, 1, 1, 2, 255], block)
        values = _hostile_values(rng, (block, 7), RATED_A).tolist()
        normalised = _hostile_values(rng, (block, 7), 0.7).tolist()
        sequence_offsets = rng.choice([-3, -1, 0, 0, 0, 0, 1, 2], block).tolist()
        stamp_offsets = rng.choice([0.0, 0.0, 0.0, -1e-3, 4e-3, 6e-3, -0.019, -0.021, -1e9, 1e9,
                                    math.nan], block).tolist()
        commands_per_step = rng.integers(1, 4, block).tolist()
        index = 0
        while index < block:
            for _ in range(commands_per_step[index]):
                if index >= block:
                    break
                unit = int(units[index])
                row = normalised[index] if unit == 1 else values[index]
                sequence = max(0, plant.step + sequence_offsets[index])
                plant.command(row[:sizes[index]], unit, sequence,
                              plant.step * PERIOD_S + stamp_offsets[index])
                index += 1
            plant.advance()
        sent += block
    gates = [plant.gate for plant in plants.values()]
    accepted = sum(gate.accepted for gate in gates)
    rejected = {kind: sum(gate.rejected[kind] for gate in gates) for kind in CommandGate.KINDS}
    assert accepted + sum(rejected.values()) == sent
    # The stream exercised every branch.
    assert accepted > 0.1 * sent and all(count > 1000 for count in rejected.values())
    print(f'plant command path: {sent} random commands, {accepted} accepted '
          f'({sum(gate.clamped for gate in gates)} clamped), rejected {rejected}; '
          f'{sum(plant.step for plant in plants.values())} steps; 0 unsafe currents')


@settings(max_examples=volume(1000, 3000), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(current=st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
       unit=st.integers(0, 255), sequence=st.integers(0, 2**64 - 1),
       latest=st.integers(0, 10**6),
       stamp_s=st.floats(allow_nan=True, allow_infinity=True),
       valve_count=st.sampled_from([1, 6]))
def test_gate_admits_only_safe_currents_or_rejects(current, unit, sequence, latest, stamp_s,
                                                   valve_count) -> None:
    gate = CommandGate(valve_count, RATED_A)
    now_s = latest * PERIOD_S
    try:
        currents, _ = gate.admit(current, unit, sequence, stamp_s, now_s, latest, TIMEOUT_S,
                                 TOLERANCE_S)
    except CommandRejected as error:
        assert error.kind in CommandGate.KINDS and error.reason
        assert gate.rejected_total == 1
        return
    assert len(currents) == valve_count
    _assert_safe(currents, RATED_A, 'admitted')
    assert sequence <= latest


# --- controllers ----------------------------------------------------------------------------

GUARD = GuardConfig(sensor_timeout_s=0.1, wall_timeout_s=2.0, stamp_tolerance_s=TOLERANCE_S)


def _stamp_stream(rng, count: int) -> tuple[list[float], list[float]]:
    """(stamp, node clock) per sample: mostly fresh, some future, old or non-finite."""
    now = (np.arange(count) * PERIOD_S + 1.0)
    offsets = rng.choice([0.0] * 12 + [-2e-3, 4e-3, 6e-3, -0.2, 1e6, math.nan, math.inf],
                         count)
    return (now + offsets).tolist(), now.tolist()


def _drive(law, limit: float, rng, count: int, width: int = 3) -> tuple[int, int]:
    """Run the node's order of checks over a hostile stream; return (sent, rejected)."""
    watchdog = SensorWatchdog(GUARD)
    stamps, clock = _stamp_stream(rng, count)
    with np.errstate(over='ignore', invalid='ignore'):
        inputs = _hostile_values(rng, (count, width), 1.0) * rng.choice(
            [1e-3, 1.0, 1e3, 1e300], (count, 1))
    inputs = inputs.tolist()
    sent = 0
    with np.errstate(over='ignore', invalid='ignore'):   # 1e300-scale inputs overflow
        for index in range(count):
            sent += _one(law, limit, watchdog, stamps[index], clock[index], inputs[index])
    return sent, count - sent


def _one(law, limit, watchdog, stamp_s, clock_s, values) -> bool:
    """One sample through the node's order of checks; True if a command was sent."""
    try:
        watchdog.admit(stamp_s, clock_s, clock_s)
        require_finite('sample', values)
    except InputRejected:
        return False
    command, _ = safe_command(law(*values), limit)
    _assert_safe(command, limit, 'sent')
    return True


@pytest.mark.parametrize('strategy', STRATEGIES)
def test_force_controller_chain_never_sends_an_unsafe_current(strategy) -> None:
    feedback = ForceFeedbackConfig(proportional_gain_a_per_n=7.4e-7,
                                   integral_gain_a_per_n_s=1e-5, current_limit_a=RATED_A)
    controller = ConradJensenForceController(design_force_control(ForceControlSpec()), strategy,
                                             feedback, 'orifice')

    def law(force_n, velocity, pressure):
        reference_n = force_n * 0.5 + 500.0
        current = controller.update(reference_n, force_n, velocity, pressure * 1e6)
        # The law's state never keeps a NaN or an overflow (it would turn into +-limit).
        assert np.all(np.isfinite(controller.x_hat)) and math.isfinite(controller.costate)
        return (current,)

    sent, rejected = _drive(law, RATED_A, np.random.default_rng(STRATEGIES.index(strategy)),
                            FORCE_SAMPLES)
    assert sent > 0.5 * FORCE_SAMPLES and rejected > 0.05 * FORCE_SAMPLES
    print(f'force_controller {strategy}: {FORCE_SAMPLES} samples, {sent} answered, '
          f'{rejected} rejected, 0 unsafe')


def test_pwm_force_controller_chain_never_sends_an_unsafe_current() -> None:
    config = PwmForceControlConfig(strategy='pi', disturbance_feedforward=True)
    controller = PwmForceController(config)
    t = [0.0]

    def law(reference, measured, disturbance):
        t[0] += PERIOD_S
        current, _instant = controller.update(t[0], reference * 100.0, measured * 1e-3,
                                              disturbance * 1e-3)
        return (current,)

    sent, rejected = _drive(law, config.current_limit_a, np.random.default_rng(11),
                            CONTROLLER_SAMPLES)
    assert sent > 0.5 * CONTROLLER_SAMPLES
    print(f'pwm_force_controller: {CONTROLLER_SAMPLES} samples, {sent} answered, {rejected} '
          f'rejected, 0 unsafe')


def test_crane_controller_chain_never_sends_an_unsafe_input() -> None:
    controller = CraneController(CraneControllerConfig())

    def law(reference, velocity, measured):
        u, _u_star = controller.update(reference, velocity, measured)
        return (u,)

    sent, rejected = _drive(law, 1.0, np.random.default_rng(12), CONTROLLER_SAMPLES)
    assert sent > 0.5 * CONTROLLER_SAMPLES
    print(f'crane_controller: {CONTROLLER_SAMPLES} samples, {sent} answered, {rejected} '
          f'rejected, 0 unsafe')


@settings(max_examples=volume(300, 1000), deadline=None)
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(allow_nan=True, allow_infinity=True)),
                min_size=1, max_size=30),
       st.sampled_from(STRATEGIES))
def test_force_law_sequences_keep_a_finite_state_and_a_safe_output(samples, strategy) -> None:
    controller = ConradJensenForceController(
        design_force_control(ForceControlSpec()), strategy,
        ForceFeedbackConfig(7.4e-7, 1e-5, RATED_A), 'orifice')
    for force_n, velocity, pressure in samples:
        if not all(math.isfinite(v) for v in (force_n, velocity, pressure)):
            continue                       # the node answers those with 0 A before the law
        with np.errstate(over='ignore', invalid='ignore'):
            current = controller.update(500.0, force_n, velocity, pressure)
        _assert_safe([current], RATED_A, 'sent')
        assert np.all(np.isfinite(controller.x_hat))


@settings(max_examples=volume(500, 2000), deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
       st.floats(min_value=1e-9, max_value=1e3))
def test_safe_command_output_is_always_finite_and_within_the_limit(values, limit) -> None:
    command, zeroed = safe_command(values, limit)
    assert len(command) == len(values)
    _assert_safe(command, limit, 'safe_command')
    assert zeroed == (not all(math.isfinite(v) for v in values))
