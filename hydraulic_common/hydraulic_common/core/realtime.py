"""Opt-in real-time scheduling for a process (ROS-free; also used by the bench's baselines).

``HYDRAULIC_REALTIME_PRIORITY=<1..99>`` in a node's environment puts the process under
``SCHED_FIFO`` at that priority, the way ros2_control runs its control loop: the Python threads
and the DDS threads it starts later inherit it, except Fast DDS's two service threads - the
sender of resends and late joiners' history, and the timed events - which run at SCHED_FIFO
``P - 10``, through a copy of the profile
(:func:`hydraulic_common.core.dds_transport.realtime_profile`). Under SCHED_FIFO the process's
GIL switch interval also drops from CPython's 5 ms to :data:`LOOP_SWITCH_INTERVAL_S`.

Why both, measured in kill storms (``bench.kill_storm``, 30 kills, side by side, docs/safety.md):
at normal priority a service thread preempted while it held a writer's lock made the loop's
``publish()`` wait (plant max 8.08 ms, 19 calls over 2 ms); below the loop that went (3.59 ms,
3 calls), and what was left were waits for the GIL, which a thread that wants it gets only once
the holder drops it, after up to one switch interval (the controller's status hand-over took
5.68 ms); with the shorter interval the plant's slowest ``publish()`` was 1.77 ms and the
controller's 1.44 ms. The service threads once had to stay at normal priority: while the 1 kHz
streams were reliable, their resends at real-time priority starved the recorder in a 30-min
soak (853443 of 1.8 million samples lost). Best-effort streams have no resends.

``HYDRAULIC_CPU_AFFINITY=<cpus>`` (a list as ``taskset -c`` takes it: ``1``, ``0-1``, ``0,2``)
pins the process, and every thread it starts later, to those CPUs. With the plant and the
controller on CPUs of their own, a message's wake-up of the other process's threads no longer
moves them between CPUs: in paired ``bench.hop_breakdown`` runs the round trip p50 was 463 / 461
us pinned against 533 / 550 us not; but a 30-min soak pinned had 33 watchdog trips against 5
unpinned (docs/performance.md), so nothing is pinned unless asked. It is independent of the
priority.

``HYDRAULIC_DDS_SERVICE_THREADS=normal`` keeps the service threads at normal priority,
``HYDRAULIC_GIL_SWITCH_INTERVAL_S=<s>`` sets the switch interval (in any process). Call this
before ``rclpy.init``, which reads the profile. Unset, empty or 0: normal scheduling (the
default: a lockstep test suite has no use for it, and a 2-core machine shared with other work
should not be taken over by it). Without the right (root or ``CAP_SYS_NICE`` / ``ulimit -r``)
the request is refused by the kernel and the node runs on, normally, saying why.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

from hydraulic_common.core.dds_transport import (PROFILE_VARIABLE, loopback_configured,
                                                 realtime_profile, service_thread_priority)

__all__ = ['AFFINITY_VARIABLE', 'LOOP_SWITCH_INTERVAL_S', 'PRIORITY_VARIABLE',
           'SERVICE_THREADS_VARIABLE', 'SWITCH_INTERVAL_VARIABLE', 'apply_realtime_priority',
           'parse_cpu_list']

PRIORITY_VARIABLE = 'HYDRAULIC_REALTIME_PRIORITY'
#: CPUs the process is pinned to (``taskset -c`` syntax); unset or empty: wherever the kernel says.
AFFINITY_VARIABLE = 'HYDRAULIC_CPU_AFFINITY'
#: ``normal``: Fast DDS's service threads at normal priority (default under SCHED_FIFO: P - 10).
SERVICE_THREADS_VARIABLE = 'HYDRAULIC_DDS_SERVICE_THREADS'
#: [s] CPython's GIL switch interval for the process (``sys.setswitchinterval``; 0.005 by
#: default): how long a thread that wants the GIL waits before it asks the holder to drop it.
SWITCH_INTERVAL_VARIABLE = 'HYDRAULIC_GIL_SWITCH_INTERVAL_S'
#: [s] The switch interval of a process under SCHED_FIFO unless the variable says otherwise.
LOOP_SWITCH_INTERVAL_S = 0.0005


def _apply_switch_interval(environ, realtime: bool) -> str:
    text = environ.get(SWITCH_INTERVAL_VARIABLE, '').strip()
    if not text:
        if not realtime:
            return ''
        text = repr(LOOP_SWITCH_INTERVAL_S)
    try:
        interval_s = float(text)
    except ValueError:
        interval_s = math.nan
    if not (math.isfinite(interval_s) and 0.0 < interval_s <= 1.0):
        return (f'{SWITCH_INTERVAL_VARIABLE}={text!r} is not a number of seconds in (0, 1]: '
                f'left at {sys.getswitchinterval():g} s')
    sys.setswitchinterval(interval_s)
    return f'GIL switch interval {interval_s:g} s'


def parse_cpu_list(text: str) -> set[int]:
    """The CPUs of a list as ``taskset -c`` takes it (``'1'``, ``'0-1'``, ``'0,2-3'``).

    Raises
    ------
    ValueError
        If ``text`` is not such a list (empty, a reversed range, a negative or non-integer
        entry).
    """
    cpus: set[int] = set()
    for part in text.split(','):
        first, _dash, last = part.strip().partition('-')
        if not first.isdigit() or (_dash and not last.isdigit()):
            raise ValueError(f'{text!r} is not a CPU list such as 1, 0-1 or 0,2')
        low, high = int(first), int(last) if _dash else int(first)
        if high < low:
            raise ValueError(f'{text!r}: the range {part.strip()} is reversed')
        cpus.update(range(low, high + 1))
    return cpus


def _apply_affinity(environ) -> str:
    text = environ.get(AFFINITY_VARIABLE, '').strip()
    if not text:
        return ''
    try:
        cpus = parse_cpu_list(text)
        os.sched_setaffinity(0, cpus)
    except ValueError as error:
        return f'{AFFINITY_VARIABLE}: {error}: not pinned'
    except OSError as error:
        return f'{AFFINITY_VARIABLE}={text!r} refused ({error.strerror}): not pinned'
    return 'CPU ' + ','.join(str(cpu) for cpu in sorted(os.sched_getaffinity(0)))


def apply_realtime_priority(environ=os.environ) -> str:
    """Apply the priority, GIL switch interval and CPU affinity ``environ`` asks for; return
    what was done ('' if nothing asked)."""
    done = _apply_priority(environ)
    switch = _apply_switch_interval(environ, done.startswith('SCHED_FIFO priority'))
    return '; '.join(part for part in (done, switch, _apply_affinity(environ)) if part)


def _apply_priority(environ) -> str:
    text = environ.get(PRIORITY_VARIABLE, '').strip()
    if text in ('', '0'):
        return ''
    try:
        priority = int(text)
    except ValueError:
        return f'{PRIORITY_VARIABLE}={text!r} is not an integer: normal scheduling'
    low, high = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if not low <= priority <= high:
        return f'{PRIORITY_VARIABLE}={priority} outside {low}..{high}: normal scheduling'
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as error:
        return f'SCHED_FIFO {priority} refused ({error.strerror}): normal scheduling'
    done = f'SCHED_FIFO priority {priority}'
    if environ.get(SERVICE_THREADS_VARIABLE, '') == 'normal' or not loopback_configured(environ):
        return done
    try:
        environ[PROFILE_VARIABLE] = str(realtime_profile(
            priority, source=Path(environ[PROFILE_VARIABLE])))
    except (OSError, ValueError) as error:
        return (f'{done}; Fast DDS service threads left at normal priority (no profile for '
                f'them: {error})')
    return f'{done}, Fast DDS service threads {service_thread_priority(priority)}'
