"""The one regularised orifice root (:mod:`hydraulic_models.orifice`) and the copies the
plants' sub-step loops inline for speed: each copy, observed while the real ``step`` runs,
equals the function bit for bit on a grid across the transition (and at 0)."""

from __future__ import annotations

import inspect
import math
import sys

import numpy as np
import pytest

from hydraulic_models.orifice import signed_root, signed_root_and_slope
from hydraulic_plant_sim.core import force_actuator, stewart_platform
from hydraulic_plant_sim.core.force_actuator import (ForceActuatorConfig, ForceActuatorModel,
                                                     ForceActuatorOperatingPoint)
from hydraulic_plant_sim.core.stewart_platform import StewartPlatformConfig, StewartPlatformModel

PT = 1e5


def _grid(transition_pa: float) -> list[float]:
    """Drops on both sides of +-pt, at +-pt exactly, inside the cubic and 0."""
    ratios = [0.0, 1e-12, 0.01, 0.3, 0.5, 0.999999, 1.0, 1.000001, 1.5, 2.0, 7.0, 60.0]
    drops = [r * transition_pa for r in ratios]
    drops += [math.nextafter(transition_pa, 0.0), math.nextafter(transition_pa, math.inf)]
    drops += list(np.linspace(-3.0, 3.0, 61) * transition_pa)
    return sorted(set(drops + [-d for d in drops]))


def test_signed_root_is_the_odd_regularised_root() -> None:
    for drop in _grid(PT):
        root, slope = signed_root_and_slope(drop, PT)
        assert root == signed_root(drop, PT)
        assert signed_root(-drop, PT) == -root
        assert slope > 0.0
        if abs(drop) >= PT:
            assert root == math.copysign(math.sqrt(abs(drop)), drop)
    assert signed_root(0.0, PT) == 0.0
    assert signed_root_and_slope(0.0, PT)[1] == pytest.approx(1.25 / math.sqrt(PT), rel=1e-15)
    # value and slope continuous at the transition
    for side in (1.0, -1.0):
        inside = signed_root_and_slope(side * math.nextafter(PT, 0.0), PT)
        outside = signed_root_and_slope(side * PT, PT)
        assert inside[0] == pytest.approx(outside[0], rel=1e-12)
        assert inside[1] == pytest.approx(outside[1], rel=1e-9)
    # the slope is the derivative of the root
    for drop in (0.0, 0.37 * PT, -0.8 * PT, 2.5 * PT):
        h = 1e-3
        numeric = (signed_root(drop + h, PT) - signed_root(drop - h, PT)) / (2 * h)
        assert signed_root_and_slope(drop, PT)[1] == pytest.approx(numeric, rel=1e-6)


def _assert_covers(drops: set[float], transition: float) -> None:
    """Both sides of the transition, the transition itself and 0 were seen."""
    assert {0.0, transition, -transition} <= drops
    assert any(0.0 < d < transition for d in drops) and any(-transition < d < 0 for d in drops)
    assert any(d > transition for d in drops) and any(d < -transition for d in drops)


class _Tracer:
    """``sys.settrace`` observer of one function's frames in a module (``on_return``: the
    function's return value; ``at_line``: the locals when that source line is reached)."""

    def __init__(self, code_name: str, filename: str, at_line: int | None = None) -> None:
        self.code_name, self.filename, self.at_line = code_name, filename, at_line
        self.records: list = []

    def __call__(self, frame, event, arg):
        code = frame.f_code
        if code.co_name == self.code_name and code.co_filename == self.filename:
            return self._local
        return None

    def _local(self, frame, event, arg):
        if self.at_line is None and event == 'return':
            self.records.append((frame.f_locals['drop'], arg))
        elif self.at_line is not None and event == 'line' and frame.f_lineno == self.at_line:
            self.records.append(dict(frame.f_locals))
        return self._local

    def __enter__(self):
        self._previous = sys.gettrace()
        sys.settrace(self)
        return self

    def __exit__(self, *exc) -> None:
        sys.settrace(self._previous)


def test_force_actuator_inline_root_equals_the_function() -> None:
    # A relief above supply lets a chamber start beyond ps: negative drops for the cubic.
    config = ForceActuatorConfig(relief_pressure_ratio=1.5, max_substep_s=1e-3)
    supply = config.params.supply_pressure_pa
    transition = config.laminar_transition_pa
    model = ForceActuatorModel(config)
    seen: list[tuple[float, float]] = []
    for current in (0.0, 0.3 * config.params.rated_current_a):
        for drop in _grid(transition):
            if not 0.0 <= supply - drop <= 1.5 * supply:
                continue
            model.reset(ForceActuatorOperatingPoint(current, supply - drop, 0.5 * supply))
            with _Tracer('root', force_actuator.__file__) as tracer:
                model.step(current, 1e-4)
            seen.extend(tracer.records)
    _assert_covers({drop for drop, _ in seen}, transition)
    mismatches = [(drop, root, signed_root(drop, transition)) for drop, root in seen
                  if root != signed_root(drop, transition)]
    assert not mismatches, mismatches[:5]


def _stewart_probe_line() -> int:
    """The first line of the sub-step loop after both inlined roots are computed."""
    lines, first = inspect.getsourcelines(StewartPlatformModel._substeps)
    for offset, text in enumerate(lines):
        if text.strip().startswith('flow_leak = '):
            return first + offset
    raise AssertionError('the probe line moved: update this test')


def test_stewart_inline_roots_and_slopes_equal_the_function() -> None:
    config = StewartPlatformConfig(max_substep_s=1e-3)
    actuator = config.actuator
    ps, pr, transition = (actuator.supply_pressure_pa, actuator.return_pressure_pa,
                          actuator.laminar_transition_pa)
    model = StewartPlatformModel(config)
    grid = _grid(transition)
    seen: list[dict] = []
    line = _stewart_probe_line()
    for sign in (1.0, -1.0):   # the spool's sign selects the drops (source's sign logic)
        for start in range(0, len(grid), 6):
            drops = (grid[start:start + 6] * 6)[:6]
            if sign > 0:   # drop1 = ps - p1, drop2 = p2 - pr
                cap = [ps - d for d in drops]
                rod = [pr + d for d in drops]
            else:          # drop1 = p1 - pr, drop2 = ps - p2
                cap = [pr + d for d in drops]
                rod = [ps - d for d in drops]
            model.reset(cap_pressure_pa=cap, rod_pressure_pa=rod)
            with _Tracer('_substeps', stewart_platform.__file__, at_line=line) as tracer:
                model.step([sign * 1e-3] * 6, 1e-3)
            seen.extend(tracer.records)
    assert len(seen) >= 2 * len(grid) // 6
    checked = set()
    for local in seen:
        for drop, root, slope in ((local['drop1'], local['root1'], local['slope1']),
                                  (local['drop2'], local['root2'], local['slope2'])):
            assert (root, slope) == signed_root_and_slope(drop, transition), drop
            checked.add(drop)
    _assert_covers(checked, transition)
