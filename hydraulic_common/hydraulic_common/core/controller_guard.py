"""What every controller checks before it acts: fresh, finite input in, a safe command out.

ROS-free (the node glue is :mod:`hydraulic_common.guarded_controller`), so the decisions are
tested directly and at volume. Times are seconds on two clocks the caller reads:

* ``now_s``: the node's clock - simulated time under ``use_sim_time`` (a lockstep plant's
  ``/clock``), else system time. Sample and reference stamps are judged against it.
* ``wall_s``: a monotonic wall clock. Under ``use_sim_time`` a plant that stops also stops
  ``/clock``, so simulated time alone would never let its samples expire; ``wall_timeout_s``
  on the wall clock catches that.

Rules (documented in ``ControllerStatus.msg`` and the README):

* a sample stamped later than ``now_s + stamp_tolerance_s`` (``future``) or earlier than
  ``now_s - sensor_timeout_s`` (``too_old``: stale on arrival) or with a non-finite stamp is
  rejected: not acted on, not answered, it does not count as fresh;
* until the first fresh sample the state is ``waiting_for_sensor`` and nothing is commanded;
* no fresh sample for ``sensor_timeout_s`` on the node clock or ``wall_timeout_s`` on the wall
  clock -> ``stale_sensor``: the node sends one zero command and then nothing;
* the first fresh sample after that *restarts* the controller as at start-up (its state from
  the current measurement), so it resumes without a jump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

__all__ = ['InputRejected', 'GuardConfig', 'SensorWatchdog', 'ReferenceAge', 'RejectionCounts',
           'check_stamp', 'safe_command', 'WAITING_FOR_SENSOR', 'RUNNING', 'STALE_SENSOR',
           'STALE_REFERENCE', 'require_finite', 'require_positive']

WAITING_FOR_SENSOR = 'waiting_for_sensor'
RUNNING = 'running'
STALE_SENSOR = 'stale_sensor'
STALE_REFERENCE = 'stale_reference'


@dataclass(frozen=True)
class InputRejected(Exception):
    """Why an input message was not used; ``kind`` is a short key for the counters."""

    kind: str
    reason: str

    def __str__(self) -> str:
        return self.reason


def check_stamp(stamp_s: float, now_s: float, max_age_s: float, tolerance_s: float) -> None:
    """Raise :class:`InputRejected` unless
    ``now_s - max_age_s <= stamp_s <= now_s + tolerance_s``."""
    if not math.isfinite(stamp_s):
        raise InputRejected('non_finite', f'non-finite stamp {stamp_s}')
    if stamp_s > now_s + tolerance_s:
        raise InputRejected('future', f'stamped {stamp_s - now_s:.6f} s in the future '
                                      f'(tolerance {tolerance_s:g} s)')
    if stamp_s < now_s - max_age_s:
        raise InputRejected('too_old', f'stamped {now_s - stamp_s:.6f} s ago '
                                       f'(limit {max_age_s:g} s)')


def safe_command(values: Iterable[float], limit: float) -> tuple[tuple[float, ...], bool]:
    """The command a controller may send: every entry clamped to +-``limit``; if any entry is
    non-finite, all entries 0 (a partly valid command is not a command). Returns (command,
    whether it was zeroed)."""
    if not (math.isfinite(limit) and limit > 0.0):
        raise ValueError(f'limit must be finite and > 0, got {limit}')
    out = tuple(float(value) for value in values)
    if not all(math.isfinite(value) for value in out):
        return (0.0,) * len(out), True
    return tuple(min(limit, max(-limit, value)) for value in out), False


@dataclass(frozen=True)
class GuardConfig:
    """Freshness limits of one controller's inputs [s]."""

    sensor_timeout_s: float = 0.1
    wall_timeout_s: float = 5.0
    stamp_tolerance_s: float = 0.005

    def __post_init__(self) -> None:
        for name in ('sensor_timeout_s', 'wall_timeout_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')
        if not (math.isfinite(self.stamp_tolerance_s) and self.stamp_tolerance_s >= 0.0):
            raise ValueError(f'stamp_tolerance_s must be finite and >= 0, '
                             f'got {self.stamp_tolerance_s}')


class SensorWatchdog:
    """The sensor-freshness state machine of one controller (see the module docstring)."""

    def __init__(self, config: GuardConfig) -> None:
        self.config = config
        self.state = WAITING_FOR_SENSOR
        self._last_now_s: float | None = None   # node clock at the latest fresh sample
        self._last_wall_s: float | None = None
        self.stale_events = 0

    def admit(self, stamp_s: float, now_s: float, wall_s: float) -> bool:
        """Judge one sample; raise :class:`InputRejected` if it must not be used.

        Returns True if the controller must (re)start from this sample: the first fresh
        sample, or the first after ``stale_sensor``.
        """
        check_stamp(stamp_s, now_s, self.config.sensor_timeout_s, self.config.stamp_tolerance_s)
        restart = self.state != RUNNING
        self.state = RUNNING
        self._last_now_s, self._last_wall_s = now_s, wall_s
        return restart

    def poll(self, now_s: float, wall_s: float) -> bool:
        """Called periodically (a timer: no callback fires when samples stop). True exactly
        once per outage, when the state becomes ``stale_sensor``."""
        if self.state != RUNNING:
            return False
        # The node clock may jump back (a restarted lockstep plant resets /clock): a negative
        # age never expires on that clock, the wall clock still does.
        age_s = now_s - self._last_now_s
        if age_s > self.config.sensor_timeout_s \
                or wall_s - self._last_wall_s > self.config.wall_timeout_s:
            self.state = STALE_SENSOR
            self.stale_events += 1
            return True
        return False


class ReferenceAge:
    """Age of a streamed reference, counted on the sample clock (the stamp of the latest
    sample when it arrived vs that of the sample being answered), the time every cycle runs on.

    A reference stamped in the future of the node clock, or already older than the timeout,
    is rejected on arrival; a zero stamp means "not stamped" (``ros2 topic pub``): it is fresh
    when it arrives.
    """

    def __init__(self) -> None:
        self._received_sample_s: float | None = None
        self.present = False

    def admit(self, stamp_s: float, now_s: float, timeout_s: float, tolerance_s: float,
              latest_sample_s: float | None) -> None:
        if stamp_s != 0.0:
            check_stamp(stamp_s, now_s, timeout_s, tolerance_s)
        self._received_sample_s = latest_sample_s
        self.present = True

    def clear(self) -> None:
        self._received_sample_s = None
        self.present = False

    def stale(self, sample_s: float, timeout_s: float) -> bool:
        """Whether the reference is older than ``timeout_s`` at the sample ``sample_s``."""
        if not self.present:
            return False
        if self._received_sample_s is None or sample_s < self._received_sample_s:
            # Arrived before any sample (or the sample clock went back): fresh from now.
            self._received_sample_s = sample_s
        return sample_s - self._received_sample_s > timeout_s


class RejectionCounts:
    """Rejected inputs per ``kind`` (``future``, ``too_old``, ``non_finite``, ``size`` ...)."""

    def __init__(self) -> None:
        self.by_kind: dict[str, int] = {}

    def add(self, kind: str) -> None:
        self.by_kind[kind] = self.by_kind.get(kind, 0) + 1

    @property
    def total(self) -> int:
        return sum(self.by_kind.values())

    def summary(self) -> str:
        return ', '.join(f'{kind} {count}' for kind, count in sorted(self.by_kind.items())) \
            or 'none'


def require_finite(name: str, values: Sequence[float], size: int | None = None) -> None:
    """Raise :class:`InputRejected` if ``values`` has the wrong size or a non-finite entry."""
    if size is not None and len(values) != size:
        raise InputRejected('size', f'{name}: expected {size} value(s), got {len(values)}')
    for value in values:
        if not math.isfinite(value):
            raise InputRejected('non_finite', f'{name}: non-finite value {value}')


def require_positive(name: str, values: Sequence[float]) -> None:
    """Raise :class:`InputRejected` (kind ``out_of_range``) unless every entry is > 0 (e.g. a
    leg length: at zero the platform's kinematics is undefined)."""
    for value in values:
        if not value > 0.0:
            raise InputRejected('out_of_range', f'{name}: {value:g} is not positive')
