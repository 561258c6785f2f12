"""The transport delay line both delayed plants use (:mod:`hydraulic_plant_sim.core.delay_line`)."""

from __future__ import annotations

from hydraulic_plant_sim.core.crane_joint import CraneJointConfig, CraneJointModel
from hydraulic_plant_sim.core.delay_line import DelayLine
from hydraulic_plant_sim.core.force_actuator import ForceActuatorConfig, ForceActuatorModel


def _outlet(line: DelayLine, inputs: list[float], step_s: float) -> list[tuple[float, float]]:
    """Drive the line as a model does: push at each step's start, advance at each arrival
    inside the step and at its end; the outlet after each advance."""
    seen, time_s = [], 0.0
    for value in inputs:
        line.push(time_s, value)
        end_s = time_s + step_s
        for arrival_s in line.arrivals_before(end_s):
            line.advance(arrival_s)
            seen.append((arrival_s, line.output))
        line.advance(end_s)
        seen.append((end_s, line.output))
        time_s = end_s
    return seen


def test_a_change_reaches_the_outlet_delay_s_later() -> None:
    line = DelayLine(2.5e-3, output=0.0)
    seen = _outlet(line, [1.0, 1.0, 1.0, 1.0, -2.0, -2.0, -2.0, -2.0], 1e-3)
    assert [value for _time, value in seen if _time < 2.5e-3 - 1e-12] == [0.0, 0.0]
    assert (2.5e-3, 1.0) in seen
    assert [time for time, value in seen if value == -2.0][0] == 4e-3 + 2.5e-3
    assert seen[-1][1] == -2.0


def test_no_delay_passes_the_input_through_and_repeats_are_not_queued() -> None:
    line = DelayLine(0.0, output=3.0)
    line.push(0.0, 5.0)
    assert line.output == 5.0 and line.arrivals_before(1.0) == []
    line = DelayLine(1e-3, output=3.0)
    line.push(0.0, 3.0)                   # the outlet's own value: no change in flight
    assert line.arrivals_before(1.0) == []
    line.push(0.0, 4.0)
    line.push(1e-4, 4.0)                  # the last value in flight: no change either
    assert line.arrivals_before(1.0) == [1e-3]


def test_arrivals_within_the_tolerance_count_as_now() -> None:
    line = DelayLine(1e-3, output=0.0, tolerance_s=1e-9)
    line.push(0.0, 1.0)
    assert line.arrivals_before(1e-3 + 5e-10) == []     # at the end of the step, not inside
    line.advance(1e-3 - 5e-10)
    assert line.output == 1.0


def test_a_new_delay_keeps_the_changes_in_flight_and_reset_empties_the_line() -> None:
    line = DelayLine(1e-3)
    line.push(0.0, 1.0)
    line.delay_s = 5e-3
    line.push(1e-3, 2.0)
    assert line.arrivals_before(1.0) == [1e-3, 6e-3]
    line.reset(7.0)
    assert line.output == 7.0 and line.arrivals_before(1.0) == []



def test_both_delayed_plants_see_the_input_after_their_delay() -> None:
    force = ForceActuatorModel(ForceActuatorConfig())           # 0.3 ms
    crane = CraneJointModel(CraneJointConfig(residual_dynamics=False))   # 45 ms, spool = input
    for _ in range(2):
        force.step(0.01, 1e-4)
    assert force.measurement().valve_current_a == 0.0
    force.step(0.01, 1e-4)
    assert force.measurement().valve_current_a == 0.01
    for _ in range(45):      # the change arrives at the end of the 45th step
        crane.step(0.8, 1e-3)
    assert crane.measurement().spool_position == 0.0
    crane.step(0.8, 1e-3)
    assert crane.measurement().spool_position == 0.8
