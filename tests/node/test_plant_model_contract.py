"""Every plant model plant_sim can run satisfies the contract of
:class:`hydraulic_plant_sim.core.plant_model.PlantModel`, built through its adapter from the
defaults of its parameter rows (no ROS graph: the adapters import message types only)."""

from __future__ import annotations

import math

import pytest

from hydraulic_plant_sim.core.limits import LimitCounter
from hydraulic_plant_sim.core.plant_model import PlantModel
from hydraulic_plant_sim.plants import PLANTS

DT_S = 1e-3


def _model(adapter):
    config = adapter.build_config({spec.name: spec.default for spec in adapter.parameters})
    return config, adapter.make_model(config)


def _input(adapter, current_a: float):
    return current_a if adapter.valve_count == 1 else (current_a,) * adapter.valve_count


def _zero_input(adapter):
    return _input(adapter, 0.0)


def _finite_fields(measurement) -> dict[str, float]:
    values = {}
    for name, value in measurement._asdict().items():
        if isinstance(value, float):
            values[name] = value
    return values


@pytest.mark.parametrize('name', list(PLANTS))
def test_the_model_is_a_plant_model_and_steps(name):
    adapter = PLANTS[name]
    _, model = _model(adapter)
    assert isinstance(model, PlantModel)
    assert isinstance(model.limit_counter, LimitCounter)
    before = model.measurement()
    assert hasattr(before, '_asdict') and hasattr(before, 'limits_active')
    for _ in range(10):
        model.step(_zero_input(adapter), DT_S)
    after = model.measurement()
    assert type(after) is type(before)
    floats = _finite_fields(after)
    assert floats and all(math.isfinite(v) for v in floats.values()), floats


@pytest.mark.parametrize('name', list(PLANTS))
def test_reconfigure_with_the_same_parameters_keeps_the_state(name):
    adapter = PLANTS[name]
    config, model = _model(adapter)
    initial = _finite_fields(model.measurement())
    current_a = 0.2 * adapter.rated_current_a(config)
    for _ in range(20):
        model.step(_input(adapter, current_a), DT_S)
    before = _finite_fields(model.measurement())
    assert before != initial, 'the input moved nothing: the check below would prove nothing'
    model.reconfigure(config)
    assert _finite_fields(model.measurement()) == before


@pytest.mark.parametrize('name', list(PLANTS))
def test_time_s_is_a_read_only_clock_the_steps_advance(name):
    adapter = PLANTS[name]
    _, model = _model(adapter)
    assert isinstance(type(model).__dict__.get('time_s'), property)
    assert model.time_s == 0.0 == model.measurement().time_s
    for _ in range(10):
        model.step(_zero_input(adapter), DT_S)
    assert model.time_s == pytest.approx(10 * DT_S, abs=1e-12)
    assert model.measurement().time_s == model.time_s
    with pytest.raises(AttributeError):
        model.time_s = 0.0


@pytest.mark.parametrize('dt_s', [0.0, -1e-3, math.nan, math.inf, -math.inf, True, 'x'])
@pytest.mark.parametrize('name', list(PLANTS))
def test_a_step_length_not_above_zero_is_refused_and_changes_nothing(name, dt_s):
    adapter = PLANTS[name]
    config, model = _model(adapter)
    for _ in range(3):
        model.step(_input(adapter, 0.2 * adapter.rated_current_a(config)), DT_S)
    before = _finite_fields(model.measurement())
    with pytest.raises(ValueError, match='dt_s'):
        model.step(_zero_input(adapter), dt_s)
    assert _finite_fields(model.measurement()) == before
