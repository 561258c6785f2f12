"""Per-step timing of a loop, kept in preallocated-growth arrays and written once at the end.

A node that is benchmarked (``plant_sim`` with ``timing_log_path``) records, on the monotonic
clock (``time.monotonic()``, the same clock in every process of the machine):

* ``publish_s`` / ``publish_sequence``: when each sample was handed to its publisher;
* ``step_s`` / ``step_index`` / ``step_watchdog``: when the step k -> k+1 took its commands
  (the moment after which a command can no longer act on that step), and whether the
  watchdog held the valves at 0 for it;
* ``command_s`` / ``command_sequence``: when each valve command reached the node's callback and
  which sample it answered.

Appending to an ``array.array`` costs well under a microsecond and allocates only when the
buffer doubles, so recording does not perturb what it measures. Nothing is written until
:meth:`save`, after the loop has ended. The arrays are analysed by ``bench``.
"""

from __future__ import annotations

import array
import os
from pathlib import Path

__all__ = ['StepTimingLog']


class StepTimingLog:
    """Timestamps of one loop run (see the module docstring for the fields)."""

    def __init__(self, path: str | os.PathLike, period_s: float) -> None:
        self.path = Path(path)
        self.period_s = period_s
        self.start_s = float('nan')     # monotonic time of the schedule's t = 0
        self.publish_s = array.array('d')
        self.publish_sequence = array.array('q')
        self.step_s = array.array('d')
        self.step_index = array.array('q')
        self.step_watchdog = array.array('b')
        self.command_s = array.array('d')
        self.command_sequence = array.array('q')

    def save(self, **extra: float) -> Path:
        """Write everything as one ``.npz`` (``extra``: further scalars, e.g. counters)."""
        import numpy as np

        self.path.parent.mkdir(parents=True, exist_ok=True)
        fields = {name: np.frombuffer(getattr(self, name), dtype=code)
                  for name, code in (('publish_s', 'f8'), ('publish_sequence', 'i8'),
                                     ('step_s', 'f8'), ('step_index', 'i8'),
                                     ('step_watchdog', 'i1'), ('command_s', 'f8'),
                                     ('command_sequence', 'i8'))}
        scalars = {name: np.float64(value) for name, value in extra.items()}
        temporary = self.path.with_name(self.path.name + '.partial.npz')
        np.savez(temporary, period_s=np.float64(self.period_s),
                 start_s=np.float64(self.start_s), **fields, **scalars)
        os.replace(temporary, self.path)
        return self.path
