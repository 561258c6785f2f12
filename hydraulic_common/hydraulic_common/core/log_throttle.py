"""Throttled log messages that cost nothing while they are throttled.

rclpy's ``logger.warn(..., throttle_duration_sec=1.0)`` identifies its caller (``inspect`` and
file-system look-ups) on every call, before it decides to drop the message: 0.2-0.7 ms a call
on a 2-core VM (``LogThrottle.due()``: 0.1 us), a large part of a 1 kHz step for as long as a
condition persists (a saturated valve, a stream of rejected commands). A :class:`LogThrottle`
per call site looks at the clock first, and the message is only formatted when it is logged::

    if self._limits_log.due():
        self.get_logger().warn(f'physical limits active: ...')
"""

from __future__ import annotations

import math
import time
from typing import Callable

__all__ = ['LogThrottle']


class LogThrottle:
    """``due()`` is True at most once per ``period_s`` (on ``clock``, monotonic seconds)."""

    def __init__(self, period_s: float = 1.0, clock: Callable[[], float] = time.monotonic):
        self._period_s = period_s
        self._clock = clock
        self._next_s = -math.inf

    def due(self) -> bool:
        now_s = self._clock()
        if now_s < self._next_s:
            return False
        self._next_s = now_s + self._period_s
        return True
