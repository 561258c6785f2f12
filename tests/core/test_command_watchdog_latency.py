"""Stale valve commands -> 0 A within command_timeout_s + 1 ms, over 1000 lockstep trials.

The plant's command path without ROS, exactly as plant_sim runs it in lockstep: each command
passes the :class:`CommandGate`, is received at the time of the latest sample and acts from
t_k + delay (:class:`CommandSchedule`); the loop integrates one sample interval at a time and
publishes the state at each sample. In lockstep all of this is simulated time, so the figures
are exact and independent of machine load. A trial drives the valve for a random number of
samples with random timeout and delay, then the commands stop - silence, or only commands the
gate must refuse (NaN, stale stamps, old samples), which must not re-arm the watchdog - and
measures from the reception of the last valid command to

* the instant the valve current becomes 0 (segment boundary): must equal the timeout;
* the first published sample that shows it (what a recorder sees): <= timeout + 1 sample.
"""

from __future__ import annotations

import math

import numpy as np

from hydraulic_common.core.valve_command import CommandGate, CommandRejected
from hydraulic_plant_sim.core.command_schedule import CommandSchedule

PERIOD_S = 1e-3
RATED_A = 0.02
TRIALS = 1000


def _trial(rng: np.random.Generator) -> tuple[float, float, float]:
    timeout_s = float(rng.uniform(0.001, 0.05))
    delay_s = float(rng.choice([0.0, 0.0005, 0.001, 0.002]))
    answered = int(rng.integers(1, 120))
    garbage_after = bool(rng.integers(0, 2))
    gate = CommandGate(1, RATED_A)
    schedule = CommandSchedule(1, timeout_s)
    last_received_s = None
    switch_s = sampled_s = None
    step = 0
    while sampled_s is None:
        t_s = step * PERIOD_S
        if step < answered:
            current = float(rng.choice([-1.0, 1.0]) * rng.uniform(1e-3, RATED_A))
            currents, _ = gate.admit([current], 0, step, t_s, t_s, step, timeout_s, 0.005)
            schedule.submit(tuple(currents), t_s, t_s + delay_s)
            last_received_s = t_s
        elif garbage_after:
            for current, sequence, stamp_s in (([math.nan], step, t_s),
                                              ([0.01], step, t_s - timeout_s - 1e-3),
                                              ([0.01], answered - 2, t_s),
                                              ([0.01], step + 1, t_s)):
                try:
                    gate.admit(current, 0, sequence, stamp_s, t_s, step, timeout_s, 0.005)
                except CommandRejected:
                    continue
                raise AssertionError(f'gate accepted {current} {sequence} {stamp_s}')
        for segment in schedule.segments(t_s, t_s + PERIOD_S):
            if switch_s is None and step >= answered - 1 and segment.watchdog \
                    and segment.current_a == (0.0,):
                switch_s = segment.start_s
        step += 1
        # The sample published at step * period shows the current of the interval before it.
        if switch_s is not None:
            sampled_s = step * PERIOD_S
    return timeout_s, switch_s - last_received_s, sampled_s - last_received_s


def test_stale_commands_give_zero_current_within_timeout_plus_one_sample() -> None:
    rng = np.random.default_rng(8)
    excess_switch = []
    excess_sampled = []
    for _ in range(TRIALS):
        timeout_s, switch_latency_s, sampled_latency_s = _trial(rng)
        excess_switch.append(switch_latency_s - timeout_s)
        excess_sampled.append(sampled_latency_s - timeout_s)
    # The switch is exact: at reception + timeout, never later (float rounding aside).
    assert max(abs(e) for e in excess_switch) < 1e-12
    # The first sample showing it: at most one sample period later (1 ms + 1 ms).
    assert max(excess_sampled) <= PERIOD_S + 1e-12
    print(f'watchdog: {TRIALS} lockstep trials, worst latency beyond command_timeout_s: '
          f'{max(excess_switch) * 1e3:.6f} ms at the switch, '
          f'{max(excess_sampled) * 1e3:.3f} ms to the first sample showing 0 A')
