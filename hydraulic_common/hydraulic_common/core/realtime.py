"""Opt-in real-time scheduling for a process (ROS-free; also used by the bench's baselines).

``HYDRAULIC_REALTIME_PRIORITY=<1..99>`` in a node's environment puts the process under
``SCHED_FIFO`` at that priority, the way ros2_control runs its control loop: the Python threads
and the DDS threads it starts later inherit it, except Fast DDS's two service threads - the
sender of resends and late joiners' history, and the timed events - which the project's
profile keeps at normal priority: at the loop's own priority a resend storm to a reader that
fell behind took the CPU for minutes (docs/safety.md).

``HYDRAULIC_DDS_SERVICE_THREADS=below_loop`` runs them at SCHED_FIFO ``P - 10`` instead, through
a copy of the profile (:func:`hydraulic_common.core.dds_transport.realtime_profile`): in kill
storms the loop's ``publish()`` then no longer waits for one of them preempted while holding a
writer's lock (13 calls over 5 ms in 100 kills against 202), but in a 30-min soak the resends
at real-time priority starved the recorder (853443 of 1.8 million samples lost), the load
climbed and the plant's watchdog tripped 53 times for 5 kills (docs/safety.md): a trade, not
the default. Call this before
``rclpy.init``, which reads the profile. Unset, empty or 0: normal scheduling (the default: a
lockstep test suite has no use for it, and a 2-core machine shared with other work should not
be taken over by it). Without the right (root or ``CAP_SYS_NICE`` / ``ulimit -r``) the request
is refused by the kernel and the node runs on, normally, saying why.
"""

from __future__ import annotations

import os
from pathlib import Path

from hydraulic_common.core.dds_transport import (PROFILE_VARIABLE, loopback_configured,
                                                 realtime_profile, service_thread_priority)

__all__ = ['PRIORITY_VARIABLE', 'SERVICE_THREADS_VARIABLE', 'apply_realtime_priority']

PRIORITY_VARIABLE = 'HYDRAULIC_REALTIME_PRIORITY'
#: ``below_loop``: Fast DDS's service threads at SCHED_FIFO P - 10 (see the module docstring).
SERVICE_THREADS_VARIABLE = 'HYDRAULIC_DDS_SERVICE_THREADS'


def apply_realtime_priority(environ=os.environ) -> str:
    """Apply the priority ``environ`` asks for; return what was done ('' if nothing asked)."""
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
    if environ.get(SERVICE_THREADS_VARIABLE, '') != 'below_loop' or not loopback_configured(
            environ):
        return done
    try:
        environ[PROFILE_VARIABLE] = str(realtime_profile(
            priority, source=Path(environ[PROFILE_VARIABLE])))
    except (OSError, ValueError) as error:
        return (f'{done}; Fast DDS service threads left at normal priority (no profile for '
                f'them: {error})')
    return f'{done}, Fast DDS service threads {service_thread_priority(priority)}'
