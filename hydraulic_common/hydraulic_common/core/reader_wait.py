"""When a realtime controller may send its first command: once its readers are listening.

In realtime the 1 kHz streams are best effort and volatile (:mod:`hydraulic_common.qos`): DDS
delivers a sample only to the readers matched when it is written, and never later. A
controller started (or restarted) beside a running ``bag_recorder`` would otherwise send its
first few commands before the recorder has matched its writers, and the bag would lack them
(8 commands and 8 statuses at a restart in the 30-min soak of 2026-12-24). A controller
therefore holds its first answer until every output is matched - by every compatible reader the
ROS graph lists for it, and ``valve_command`` by at least ``command_readers_min`` - or until
``timeout_s`` of wall time has passed since its first sample (then it starts anyway and says
what was missing). Until then it answers no sample: the plant, seeing no fresh command, holds
its valves at 0, as it does while no controller runs. The wait happens once per process; a
controller that has started never holds again.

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
    ones the graph lists); ``timeout_s``: longest hold [s, wall], 0 never holds."""

    command_readers_min: int = 0
    timeout_s: float = 2.0

    def __post_init__(self) -> None:
        if isinstance(self.command_readers_min, bool) or not (
                isinstance(self.command_readers_min, int) and self.command_readers_min >= 0):
            raise ValueError(f'command_readers_min must be an integer >= 0, '
                             f'got {self.command_readers_min!r}')
        if not (math.isfinite(self.timeout_s) and self.timeout_s >= 0.0):
            raise ValueError(f'reader_wait_timeout_s must be finite and >= 0, '
                             f'got {self.timeout_s}')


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
        self.waited_s = 0.0              # [s, wall] from the first sample to the opening
        self.missing_at_timeout: tuple[str, ...] = ()

    def admit(self, wall_s: float, missing: Callable[[], Sequence[str]]) -> bool:
        """Whether the sample that arrived at ``wall_s`` may be answered.

        ``missing()`` lists the outputs whose readers are not all matched yet (empty: none);
        it is called only while the latch is closed.
        """
        if self.is_open:
            return True
        if self.first_sample_s is None:
            self.first_sample_s = wall_s
        waited_s = wall_s - self.first_sample_s
        short = tuple(missing())
        if short and waited_s < self.config.timeout_s:
            self.held += 1
            return False
        self.is_open, self.waited_s, self.missing_at_timeout = True, waited_s, short
        return True
