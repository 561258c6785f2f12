"""The plant-watchdog read-off the process tests share (tests/process/test_faults.py: a killed
controller, tests/process/test_across_hosts.py: a cut link).

A recorded run of one valve's ``/actuator_state`` samples becomes arrays (:func:`plant_run`,
which also asserts that no sample is missing), and :meth:`PlantRun.check_release` asserts what
must follow an event that stopped the commands: the valve at 0 A with the watchdog active
within the command timeout (simulated time from the last command taken, see
``hydraulic_scenarios.core.watchdog_analysis``) and kept there, the plant publishing all
along, until the given time (the restart, the link back).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hydraulic_recording.bag import stamp_s
from hydraulic_scenarios.core.watchdog_analysis import ValveRelease, valve_release

__all__ = ['PlantRun', 'plant_run']


@dataclass(frozen=True)
class PlantRun:
    """One valve's recorded samples, and per sample its stamp, applied current and flag."""

    samples: list
    stamps_s: np.ndarray
    current_a: np.ndarray
    timed_out: np.ndarray

    def commanded(self, mask: np.ndarray) -> bool:
        """Whether a command was applied (watchdog not active, valve open) in ``mask``."""
        return bool(np.any(mask & ~self.timed_out & (self.current_a != 0.0)))

    def check_release(self, event_s: float, until_s: float, period_s: float,
                      command_timeout_s: float, event: str, after: str,
                      min_released: float, stall_message: str) -> ValveRelease:
        """Assert the release after ``event_s`` still in place at ``until_s`` (a command in
        flight at the event may open the valve once more, within its stamp window and the
        timeout), within ``command_timeout_s`` (+ one period) of the last command taken, and
        more than ``min_released`` released samples published before ``until_s``. Prints
        ``{event} -> 0 A: ... wall clock after {after}``."""
        release = valve_release(self.current_a, self.timed_out, self.stamps_s, event_s,
                                period_s, until_s=until_s)
        print(f'{event} -> 0 A: {release.latency_s * 1e3:.1f} ms simulated after the last '
              f'command taken, {release.wall_latency_s * 1e3:.1f} ms wall clock after {after}')
        assert release.latency_s <= command_timeout_s + period_s + 1e-9
        # From then on the valve stays at 0 until ``until_s``, and the plant keeps publishing
        # meanwhile.
        released = (np.arange(len(self.samples)) >= release.zero_index) \
            & (self.stamps_s < until_s)
        assert np.all(self.current_a[released] == 0.0) and np.all(self.timed_out[released])
        assert released.sum() > min_released, stall_message
        return release


def plant_run(samples) -> PlantRun:
    """The arrays of ``/actuator_state`` samples; asserts their sequence numbers have no gap
    (the plant kept publishing and the recorder kept recording: no sample missing at all)."""
    samples = list(samples)
    sequences = np.array([m.sequence for m in samples])
    stamps_s = np.array([stamp_s(m.header.stamp) for m in samples])
    current_a = np.array([m.valve_current for m in samples])
    timed_out = np.array([m.command_timed_out for m in samples])
    assert np.array_equal(sequences, np.arange(sequences[0], sequences[0] + len(sequences)))
    return PlantRun(samples, stamps_s, current_a, timed_out)
