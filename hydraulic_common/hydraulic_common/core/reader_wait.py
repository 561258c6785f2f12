"""When a realtime controller may send its first command: once its readers are listening.

In realtime the 1 kHz streams are best effort and volatile (:mod:`hydraulic_common.qos`): DDS
delivers a sample only to the readers matched when it is written, and never later. A
controller started (or restarted) beside a running ``bag_recorder`` would otherwise send its
first few commands before the recorder has matched its writers, and the bag would lack them
(the soak counts them: ``bench.soak``; CHANGELOG.md has the figures). A controller
therefore holds its first answer until every output is matched - by every compatible reader the
ROS graph lists for it, and ``valve_command`` by at least ``command_readers_min`` - or until
``timeout_s`` of wall time has passed since its first sample (then it starts anyway and says
what was missing).

Each side of a DDS match is made by its own participant: the controller's writer can have
matched a reader whose participant has not yet matched the writer, and that reader drops what
arrives meanwhile. So the latch also waits until nothing has been missing for
``settle_s``, counted from the moment the match was first seen - by :meth:`ReaderWait.observe`
between samples, or at a sample: a loop whose readers matched before its first sample (a
composed process, a controller started before the plant) is not held by it, nor is a
controller that no reader listens to (there is no match to settle).

Until the latch opens the controller answers no sample: the plant, seeing no fresh command,
holds its valves at 0, as it does while no controller runs. The wait happens once per process;
a controller that has started never holds again.

:class:`ReaderWait` is the decision, ROS-free; :mod:`hydraulic_common.output_readers` counts
the readers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

__all__ = ['ReaderWait', 'ReaderWaitConfig']


@dataclass(frozen=True)
class ReaderWaitConfig:
    """``command_readers_min``: matched readers ``valve_command`` needs at least (0: only the
    ones the graph lists); ``timeout_s``: longest hold [s, wall], 0 never holds; ``settle_s``:
    how long nothing must have been missing [s, wall], for the readers' side of the match."""

    command_readers_min: int = 0
    timeout_s: float = 2.0
    settle_s: float = 0.1

    def __post_init__(self) -> None:
        if isinstance(self.command_readers_min, bool) or not (
                isinstance(self.command_readers_min, int) and self.command_readers_min >= 0):
            raise ValueError(f'command_readers_min must be an integer >= 0, '
                             f'got {self.command_readers_min!r}')
        if not (math.isfinite(self.timeout_s) and self.timeout_s >= 0.0):
            raise ValueError(f'reader_wait_timeout_s must be finite and >= 0, '
                             f'got {self.timeout_s}')
        if not (math.isfinite(self.settle_s) and self.settle_s >= 0.0):
            raise ValueError(f'reader_settle_s must be finite and >= 0, got {self.settle_s}')


class ReaderWait:
    """A latch: closed until nothing is missing or the timeout has run out, then open for good.

    ``enabled`` False (lockstep: reliable, transient-local streams, nothing to wait for) or a
    zero timeout: open from the start.
    """

    def __init__(self, config: ReaderWaitConfig, enabled: bool = True) -> None:
        self.config = config
        self.is_open = not enabled or config.timeout_s == 0.0
        self.held = 0                    # samples not answered while closed
        self.first_sample_s: float | None = None   # [s, wall] first sample offered
        self.matched_s: float | None = None    # [s, wall] since when nothing is missing
        self.waited_s = 0.0              # [s, wall] from the first sample to the opening
        self.missing_at_timeout: tuple[str, ...] = ()

    def observe(self, wall_s: float, missing: Callable[[], Sequence[str]]) -> None:
        """Between samples (a timer): note whether anything is missing at ``wall_s``, so that
        the settle counts from the match, not from the next sample."""
        if not self.is_open:
            self._note(wall_s, tuple(missing()))

    def _note(self, wall_s: float, short: tuple[str, ...]) -> tuple[str, ...]:
        if short:
            self.matched_s = None
        elif self.matched_s is None:
            self.matched_s = wall_s
        return short

    def admit(self, wall_s: float, missing: Callable[[], Sequence[str]],
              matched: Callable[[], int] | None = None) -> bool:
        """Whether the sample that arrived at ``wall_s`` may be answered.

        ``missing()`` lists the outputs whose readers are not all matched yet (empty: none);
        it is called only while the latch is closed. ``matched()``, asked once nothing is
        missing, counts the matched readers of all outputs (None: some). The sample is held
        while something is missing or a match is younger than ``settle_s``, unless
        ``timeout_s`` has run out.
        """
        if self.is_open:
            return True
        if self.first_sample_s is None:
            self.first_sample_s = wall_s
        waited_s = wall_s - self.first_sample_s
        short = self._note(wall_s, tuple(missing()))
        settled = not short and (wall_s - self.matched_s >= self.config.settle_s
                                 or (matched is not None and matched() == 0))
        if not settled and waited_s < self.config.timeout_s:
            self.held += 1
            return False
        self.is_open, self.waited_s, self.missing_at_timeout = True, waited_s, short
        return True
