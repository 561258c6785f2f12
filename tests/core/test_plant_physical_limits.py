"""Physical limits of the four plant models: each limit driven, bounded, flagged and counted.

Per model: normal operation leaves every flag clear; each limit (cavitation floor, relief valve,
both end stops, valve and spool saturation) driven on purpose keeps the state within its bounds
and sets its bit; the end-stop contact opposes the motion into the stop and gives back no more
energy than it got; and the contact converges as the sub-step shrinks.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hydraulic_plant_sim.core.crane_joint import CraneJointConfig, CraneJointModel
from hydraulic_plant_sim.core.force_actuator import (ForceActuatorConfig, ForceActuatorModel,
                                                     steady_operating_point)
from hydraulic_plant_sim.core.limits import (LIMIT_BITS, LIMIT_CAVITATION,
                                             LIMIT_END_STOP_EXTENDED, LIMIT_END_STOP_RETRACTED,
                                             LIMIT_RELIEF, LIMIT_SPOOL_SATURATED,
                                             LIMIT_VALVE_SATURATED, LimitCounter, combined_mask,
                                             limit_names)
from hydraulic_plant_sim.core.pwm import PwmConfig
from hydraulic_plant_sim.core.pwm_force_sensor import (PwmForceSensorConfig,
                                                       PwmForceSensorModel)
from hydraulic_plant_sim.core.stewart_platform import (StewartPlatformConfig,
                                                       StewartPlatformModel)

DT_S = 1e-3
PRESSURE_BITS = LIMIT_CAVITATION | LIMIT_RELIEF
STOP_BITS = LIMIT_END_STOP_RETRACTED | LIMIT_END_STOP_EXTENDED


# --- the scheme ----------------------------------------------------------------------------

def test_limit_bits_are_distinct_single_bits_with_names():
    bits = list(LIMIT_BITS)
    assert all(bit & (bit - 1) == 0 for bit in bits)
    assert len(set(bits)) == len(bits) == 6
    assert limit_names(LIMIT_RELIEF | LIMIT_END_STOP_EXTENDED) == ['relief', 'end_stop_extended']
    assert combined_mask([LIMIT_RELIEF, 0, LIMIT_CAVITATION]) == PRESSURE_BITS


def test_counter_counts_steps_per_limit_over_actuators():
    counter = LimitCounter()
    counter.record(0)
    counter.record([LIMIT_RELIEF, LIMIT_RELIEF, 0])      # one step, two legs: counted once
    counter.record(LIMIT_RELIEF | LIMIT_VALVE_SATURATED)
    assert counter.total_steps == 3
    assert counter.active() == {'relief': 2, 'valve_saturated': 1}


# --- force actuator (Conrad & Jensen) ------------------------------------------------------

def _force_run(config: ForceActuatorConfig, steps: int, current_a: float | None = None,
               reset_at_working_point: bool = True):
    model = ForceActuatorModel(config)
    point = steady_operating_point(config)
    if reset_at_working_point:
        model.reset(point)
    current = point.valve_current_a if current_a is None else current_a
    out = []
    for _ in range(steps):
        model.step(current, DT_S)
        out.append(model.measurement())
    return model, out


def test_force_actuator_holding_its_working_point_has_no_limit_active():
    model, out = _force_run(ForceActuatorConfig(), 300)
    assert all(m.limits_active == 0 for m in out)
    assert model.limit_counter.active() == {}
    assert model.limit_counter.total_steps == 300


def test_force_actuator_rod_pushed_against_a_closed_valve_reaches_relief_and_cavitation():
    # Valve closed (0 A), the rod moved by 0.05 m at 5 Hz (1.6 m/s at its fastest): each
    # chamber in turn is compressed beyond supply and expanded below tank pressure.
    for ratio in (1.0, 1.2):
        config = ForceActuatorConfig(disturbance_enabled=True, disturbance_amplitude_m=0.05,
                                     disturbance_frequency_hz=5.0, relief_pressure_ratio=ratio)
        model, out = _force_run(config, 400, current_a=0.0, reset_at_working_point=False)
        relief = ratio * config.params.supply_pressure_pa
        for m in out:
            assert 0.0 <= m.pressure_a_pa <= relief and 0.0 <= m.pressure_b_pa <= relief
        assert max(m.pressure_b_pa for m in out) == relief
        assert min(m.pressure_a_pa for m in out) == 0.0
        flagged = combined_mask([m.limits_active for m in out])
        assert flagged & PRESSURE_BITS == PRESSURE_BITS and not flagged & STOP_BITS
        assert model.limit_counter.counts['relief'] > 0
        assert model.limit_counter.counts['cavitation'] > 0


def test_force_actuator_current_beyond_rated_is_flagged_as_valve_saturation():
    _model, out = _force_run(ForceActuatorConfig(), 5, current_a=0.05)
    assert out[-1].valve_current_a == ForceActuatorConfig().params.rated_current_a
    assert out[-1].limits_active & LIMIT_VALVE_SATURATED


@pytest.mark.parametrize('ramp_m_s, bit', [(0.1, LIMIT_END_STOP_EXTENDED),
                                           (-0.1, LIMIT_END_STOP_RETRACTED)])
def test_force_actuator_end_stop_holds_the_piston_and_its_reaction_opposes_the_push(ramp_m_s,
                                                                                   bit):
    config = ForceActuatorConfig(disturbance_enabled=True, disturbance_amplitude_m=0.0,
                                 disturbance_ramp_velocity_m_s=ramp_m_s)
    model, out = _force_run(config, 1100)
    side = math.copysign(1.0, ramp_m_s)
    before = [m for m in out if not m.limits_active & STOP_BITS]
    on_stop = [m for m in out if m.limits_active & bit]
    assert len(before) == 999 and len(on_stop) == 101     # the stop at 0.1 m, reached at 1 s
    for m in on_stop[1:]:
        assert m.position_m == side * config.half_stroke_m and m.velocity_m_s == 0.0
        assert 0.0 <= m.pressure_a_pa <= config.params.supply_pressure_pa
    # The stop's reaction opposes the motion into it, growing with the penetration: the load
    # cell (rod force on the load) sees the environment held back.
    hydraulic = [config.params.piston_area_m2 * (m.pressure_a_pa - m.pressure_b_pa)
                 for m in on_stop[1:]]
    reactions = [m.force_n - h for m, h in zip(on_stop[1:], hydraulic)]
    assert all(side * r < 0.0 for r in reactions)
    assert all(abs(b) > abs(a) for a, b in zip(reactions, reactions[1:]))
    # 0.1 s beyond at 0.1 m/s: 0.01 m pressed in, k e + c de/dt = 1e6 N + 2.3e3 N.
    assert abs(reactions[-1]) == pytest.approx(1e8 * 0.01 + 2.3e4 * 0.1, rel=1e-6)
    assert model.limit_counter.counts[LIMIT_BITS[bit]] == 101


def test_force_actuator_end_stop_contact_converges_with_the_sub_step():
    forces = []
    for substep_s in (1e-4, 5e-5, 2.5e-5):
        config = ForceActuatorConfig(disturbance_enabled=True, disturbance_amplitude_m=0.0,
                                     disturbance_ramp_velocity_m_s=0.1, max_substep_s=substep_s)
        _model, out = _force_run(config, 1050)
        forces.append(np.array([m.force_n for m in out[990:]]))
    coarse, medium = (np.max(np.abs(forces[i] - forces[-1])) for i in (0, 1))
    assert medium < 0.6 * coarse             # first order across the contact instant
    assert coarse < 2.0                      # N, against a 500 N working force


# --- crane joint ---------------------------------------------------------------------------

def _crane(**changes) -> CraneJointModel:
    quiet = dict(encoder_noise_m=0.0, encoder_vibration_amplitude_m=0.0, transport_delay_s=0.0)
    return CraneJointModel(CraneJointConfig(**{**quiet, **changes}))


def _crane_run(model: CraneJointModel, inputs):
    out = []
    for u in inputs:
        model.step(u, DT_S)
        out.append(model.measurement())
    return out


def test_crane_identification_excitation_has_no_limit_active():
    model = _crane(transport_delay_s=0.045)
    inputs = [0.8 * math.sin(2 * math.pi * 0.2 * k * DT_S) for k in range(10000)]
    out = _crane_run(model, inputs)
    assert all(m.limits_active == 0 for m in out)
    assert model.limit_counter.active() == {}


def test_crane_driven_out_stops_at_the_extended_stop_and_the_pressure_at_relief():
    model = _crane()
    config = model.config
    out = _crane_run(model, [1.0] * 20000)
    relief = config.supply_pressure_pa
    for m in out:
        assert 0.0 <= m.pressure_pa <= relief
        # Penetration bounded by what the relief pressure can press in:
        # (A ps - F_load) / k = 0.14 mm.
        assert m.true_stroke_m <= config.stroke_max_m + 0.2e-3
    last = out[-1]
    assert last.limits_active & LIMIT_END_STOP_EXTENDED and last.limits_active & LIMIT_RELIEF
    assert last.limits_active & LIMIT_VALVE_SATURATED
    assert last.pressure_pa == relief and abs(last.true_velocity_m_s) < 1e-5
    counts = model.limit_counter.counts
    assert counts['end_stop_extended'] > 5000 and counts['relief'] > 5000
    assert counts['valve_saturated'] == 20000


def test_crane_driven_in_rests_on_the_retracted_stop_with_the_chamber_at_the_floor():
    model = _crane()
    out = _crane_run(model, [-1.0] * 20000)
    for m in out:
        assert m.pressure_pa >= 0.0 and m.true_stroke_m >= -1e-3
    last = out[-1]
    assert last.limits_active & LIMIT_END_STOP_RETRACTED
    assert last.limits_active & LIMIT_CAVITATION and last.pressure_pa == 0.0
    # At rest on the stop, the stop carries the whole load: k e = F_load.
    assert -last.true_stroke_m == pytest.approx(model.config.load_force_n / 1e9, rel=1e-2)


def test_crane_end_stop_never_pulls_and_returns_less_speed_than_it_got():
    model = _crane()
    out = _crane_run(model, [1.0] * 14000)
    first = next(k for k, m in enumerate(out) if m.limits_active & LIMIT_END_STOP_EXTENDED)
    impact_speed = max(m.true_velocity_m_s for m in out[:first])
    rebound_speed = max(-m.true_velocity_m_s for m in out[first:])
    assert impact_speed > 0.03
    assert rebound_speed < impact_speed     # no energy gained in the contact
    # Never pulls: the stroke only leaves the stop with the stop force at zero (above
    # stroke_max the net of the other forces pushes it back, not a sticky stop).
    assert all(m.true_stroke_m < model.config.stroke_max_m + 0.2e-3 for m in out[first:])


def test_crane_end_stop_contact_converges_with_the_sub_step():
    runs = []
    for substep_s in (1e-3, 5e-4, 2.5e-4):
        model = _crane(max_substep_s=substep_s)
        out = _crane_run(model, [1.0] * 13000)
        runs.append(np.array([m.true_stroke_m for m in out[11500:]]))
    # The stop is in reach, so every run takes sub-steps of at most omega_c h = 0.5: they
    # agree to a few um on a contact 0.14 mm deep.
    for run in runs[:-1]:
        assert np.max(np.abs(run - runs[-1])) < 5e-6


def test_crane_minimal_model_stops_inelastically_at_the_stop():
    model = _crane(residual_dynamics=False, stroke_max_m=0.31)
    out = _crane_run(model, [1.0] * 1000)
    assert max(m.true_stroke_m for m in out) == 0.31
    assert out[-1].true_velocity_m_s == 0.0
    assert out[-1].limits_active & LIMIT_END_STOP_EXTENDED


def test_crane_spool_overshoot_beyond_full_opening_is_flagged_and_adds_no_flow():
    model = _crane(valve_damping=0.3)            # a lightly damped spool: 37 % overshoot
    out = _crane_run(model, [1.0] * 400)
    assert max(m.spool_position for m in out) > 1.3
    flagged = [m for m in out if m.limits_active & LIMIT_SPOOL_SATURATED]
    assert flagged and all(m.spool_position > 1.0 for m in flagged)
    # Clear before the spool first passes full opening.
    first = next(k for k, m in enumerate(out) if m.spool_position > 1.0 + 1e-6)
    assert first > 0 and all(m.limits_active & LIMIT_SPOOL_SATURATED == 0 for m in out[:first])


def test_crane_stroke_range_is_validated():
    with pytest.raises(ValueError, match='stroke_min_m'):
        CraneJointConfig(stroke_min_m=0.5, stroke_max_m=0.4, initial_stroke_m=0.45)
    with pytest.raises(ValueError, match='initial_stroke_m'):
        CraneJointConfig(initial_stroke_m=0.7)
    with pytest.raises(ValueError, match='relief_pressure_ratio'):
        CraneJointConfig(relief_pressure_ratio=0.9)


# --- Stewart platform ----------------------------------------------------------------------

def _stewart_at(config: StewartPlatformConfig, heave_m: float, cap_pa: float, rod_pa: float):
    model = StewartPlatformModel(config)
    posture = config.geometry.home_posture.copy()
    posture[2] = heave_m
    model.reset(posture=posture, cap_pressure_pa=[cap_pa] * 6, rod_pressure_pa=[rod_pa] * 6)
    return model


def test_stewart_extending_freely_has_no_limit_active_per_leg():
    model = StewartPlatformModel(StewartPlatformConfig())
    for _ in range(50):
        model.step([0.003] * 6, DT_S)           # off the bottom stops
    masks = []
    for _ in range(200):
        model.step([0.003] * 6, DT_S)
        masks.append(model.measurement().limits_active)
    assert all(len(mask) == 6 for mask in masks)
    assert all(combined_mask(mask) == 0 for mask in masks)


def test_stewart_heavy_platform_dropped_on_closed_valves_hits_relief_and_cavitation():
    default = StewartPlatformConfig()
    config = StewartPlatformConfig(geometry=dataclasses.replace(default.geometry, mass_kg=2000.0))
    model = _stewart_at(config, 0.85, 0.0, 0.0)
    supply = config.actuator.supply_pressure_pa
    combined = 0
    for _ in range(300):
        model.step([0.0] * 6, DT_S)
        m = model.measurement()
        assert np.all((m.pressure_cap_pa >= 0.0) & (m.pressure_cap_pa <= supply))
        assert np.all((m.pressure_rod_pa >= 0.0) & (m.pressure_rod_pa <= supply))
        combined |= combined_mask(m.limits_active)
    assert combined & PRESSURE_BITS == PRESSURE_BITS
    assert model.limit_counter.counts['relief'] > 0
    assert model.limit_counter.counts['cavitation'] > 0


def test_stewart_relief_setting_above_supply_lets_the_cap_pressure_rise_to_it():
    default = StewartPlatformConfig()
    config = StewartPlatformConfig(geometry=dataclasses.replace(default.geometry, mass_kg=2000.0),
                                   relief_pressure_ratio=1.5)
    model = _stewart_at(config, 0.85, 0.0, 0.0)
    peak = 0.0
    for _ in range(300):
        model.step([0.0] * 6, DT_S)
        peak = max(peak, float(model.measurement().pressure_cap_pa.max()))
    assert default.actuator.supply_pressure_pa < peak <= 1.5 * default.actuator.supply_pressure_pa


def test_stewart_legs_driven_out_stop_at_full_stroke_per_leg():
    config = StewartPlatformConfig()
    model = StewartPlatformModel(config)
    for _ in range(2000):
        model.step([0.01] * 6, DT_S)
        displacement = model.measurement().leg_length_m - config.geometry.nominal_leg_length_m
        assert np.all(displacement <= config.geometry.stroke_m + 2e-3)   # impact
    m = model.measurement()
    assert all(mask & LIMIT_END_STOP_EXTENDED for mask in m.limits_active)
    assert np.all(np.abs(m.leg_velocity_m_s) < 1e-3)


def test_stewart_valve_saturation_is_flagged_on_its_own_leg_only():
    model = StewartPlatformModel(StewartPlatformConfig())
    model.step([0.02, 0.0, 0.0, 0.0, 0.0, -0.01], DT_S)
    masks = model.measurement().limits_active
    saturated = [bool(mask & LIMIT_VALVE_SATURATED) for mask in masks]
    assert saturated == [True, False, False, False, False, True]


def test_stewart_fall_onto_the_bottom_stops_converges_with_the_sub_step():
    postures, deepest = [], []
    for substep_s in (1e-4, 5e-5, 2.5e-5):
        model = _stewart_at(StewartPlatformConfig(max_substep_s=substep_s), 0.60, 0.0, 0.0)
        trace, lowest = [], 0.0
        for _ in range(300):
            model.step([-0.01] * 6, DT_S)
            m = model.measurement()
            trace.append(m.posture.copy())
            lowest = min(lowest, float(np.min(m.leg_length_m
                                              - model.config.geometry.nominal_leg_length_m)))
        assert model.limit_counter.counts['end_stop_retracted'] > 0
        postures.append(np.array(trace))
        deepest.append(lowest)
    coarse, medium = (np.max(np.abs(postures[i] - postures[-1])) for i in (0, 1))
    assert medium < coarse < 1e-3          # m / rad
    assert -1e-3 < deepest[0] < 0.0 and abs(deepest[0] - deepest[-1]) < 1e-4


# --- PWM force sensor ----------------------------------------------------------------------

RATED_A = PwmForceSensorConfig().params.rated_current_a


def _pwm_run(config: PwmForceSensorConfig, steps: int, mean_a: float):
    model = PwmForceSensorModel(config)
    out = []
    for _ in range(steps):
        model.step(mean_a, DT_S)
        out.append((model.state.copy(), model.measurement()))
    return model, out


def test_pwm_sensor_within_its_limits_is_the_exact_linear_model():
    # Analog drive, moderate current, disturbance piston moving: nothing saturates, and the
    # result is bit for bit the model without any limit.
    changes = dict(pwm=PwmConfig(enabled=False), disturbance_enabled=True)
    limited, out = _pwm_run(PwmForceSensorConfig(**changes), 500, 0.3 * RATED_A)
    unlimited, _ = _pwm_run(PwmForceSensorConfig(
        **changes, cylinder_stroke_m=10.0, flow_saturation_current_a=1.0), 500, 0.3 * RATED_A)
    assert all(m.limits_active == 0 for _s, m in out)
    assert np.array_equal(limited.state, unlimited.state)


def test_pwm_pulses_overshoot_full_opening_and_the_flow_saturates():
    config = PwmForceSensorConfig(pwm=PwmConfig(frequency_hz=10.0))
    model, out = _pwm_run(config, 300, 0.2 * RATED_A)
    assert max(abs(s[0]) for s, _m in out) > config.flow_saturation_current_a
    assert any(m.limits_active & LIMIT_SPOOL_SATURATED for _s, m in out)
    assert model.limit_counter.counts['spool_saturated'] > 0
    # The saturation acts (both pulse edges overshoot, so the net motion changes little).
    free, _ = _pwm_run(dataclasses.replace(config, flow_saturation_current_a=1.0), 300,
                       0.2 * RATED_A)
    assert model.state[2] != free.state[2]
    assert abs(model.state[2] - free.state[2]) < 0.01 * abs(free.state[2])


def _decoupled(**changes) -> PwmForceSensorConfig:
    params = dataclasses.replace(PwmForceSensorConfig().params, spring_rate_n_per_m=0.0)
    return PwmForceSensorConfig(params=params, pwm=PwmConfig(enabled=False), **changes)


@pytest.mark.parametrize('side, bit', [(1.0, LIMIT_END_STOP_EXTENDED),
                                       (-1.0, LIMIT_END_STOP_RETRACTED)])
def test_pwm_piston_driven_to_a_stop_stays_at_half_stroke_with_bounded_pressure(side, bit):
    config = _decoupled()
    _model, out = _pwm_run(config, 600, side * RATED_A)
    half = 0.5 * config.cylinder_stroke_m
    supply = config.params.supply_pressure_pa
    static_penetration = config.params.piston_area_m2 * supply / config.end_stop_stiffness_n_per_m
    for state, _m in out:
        assert side * state[2] <= half + 1.1 * static_penetration
        assert abs(state[4]) <= supply
    state, last = out[-1]
    assert last.limits_active & bit and not last.limits_active & (STOP_BITS & ~bit)
    assert last.limits_active & LIMIT_CAVITATION          # |PL| at ps: low chamber at 0 Pa
    assert last.limits_active & LIMIT_VALVE_SATURATED
    assert abs(state[3]) < 1e-6 and abs(state[4]) == supply


def test_pwm_end_stop_returns_less_speed_than_it_got():
    model, out = _pwm_run(_decoupled(), 300, RATED_A)
    first = next(k for k, (_s, m) in enumerate(out) if m.limits_active & LIMIT_END_STOP_EXTENDED)
    impact = max(s[3] for s, _m in out[:first])
    rebound = max(-s[3] for s, _m in out[first:])
    assert impact > 0.1 and rebound < impact


def test_pwm_end_stop_contact_converges_with_the_sub_step():
    finals = []
    for substep_s in (4e-5, 2e-5, 1e-5, 5e-6):
        model, _out = _pwm_run(_decoupled(limit_substep_s=substep_s), 400, RATED_A)
        finals.append(model.state[2])
    errors = [abs(value - finals[-1]) for value in finals[:-1]]
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] < 5e-5                    # m at the 20 us default (stop 0.27 mm deep)


class _NumpyScalarLimits(PwmForceSensorModel):
    """The sub-piece limit scheme written plainly on numpy scalars (how it first was): the
    model's Python-float loop must give the same result bit for bit."""

    def _advance_limited(self, state, duration_s, u):
        config = self._config
        count = max(1, math.ceil(duration_s / config.limit_substep_s - 1e-9))
        h = duration_s / count
        phi, gamma = self._transition(h)
        forced = gamma @ u
        stroke, spool_limit = self._half_stroke_m, self._spool_limit_a
        flow_gain = self._flow_pressure_gain * h
        inverse_mass_h = h / config.params.piston_mass_kg
        for _ in range(count):
            previous = state
            state = phi @ state + forced
            for offset in (0, 5):
                x, y, v, p = offset, offset + 2, offset + 3, offset + 4
                spool = 0.5 * (previous[x] + state[x])
                if abs(spool) > spool_limit:
                    self._limits_active |= LIMIT_SPOOL_SATURATED
                    state[p] -= flow_gain * (spool - math.copysign(spool_limit, spool))
                if abs(state[y]) > stroke:
                    side = 1.0 if state[y] > 0.0 else -1.0
                    self._limits_active |= LIMIT_END_STOP_EXTENDED if side > 0.0 \
                        else LIMIT_END_STOP_RETRACTED
                    push = max(config.end_stop_stiffness_n_per_m * (abs(state[y]) - stroke)
                               + config.end_stop_damping_n_s_per_m * side * state[v], 0.0)
                    state[v] -= side * push * inverse_mass_h
                    state[y] = previous[y] + h * state[v]
                if abs(state[p]) > self._pressure_limit_pa:
                    self._limits_active |= LIMIT_CAVITATION
                    state[p] = math.copysign(self._pressure_limit_pa, state[p])
        return state


@pytest.mark.parametrize('config, mean_a', [
    (PwmForceSensorConfig(pwm=PwmConfig(frequency_hz=100.0)), 0.2 * RATED_A),   # spool
    (_decoupled(), RATED_A),                                    # end stop and cavitation
    (dataclasses.replace(_decoupled(), pwm=PwmConfig(frequency_hz=50.0)), -0.6 * RATED_A),
])
def test_pwm_limit_sub_pieces_are_the_plain_scheme_bit_for_bit(config, mean_a):
    model, reference = PwmForceSensorModel(config), _NumpyScalarLimits(config)
    seen = 0
    for _ in range(400):
        model.step(mean_a, DT_S)
        reference.step(mean_a, DT_S)
        assert np.array_equal(model.state, reference.state)
        assert model.measurement() == reference.measurement()
        seen |= model.measurement().limits_active
    assert seen & (LIMIT_SPOOL_SATURATED | STOP_BITS)
