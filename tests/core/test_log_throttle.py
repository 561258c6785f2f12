"""LogThrottle: a warning at most once per period, decided before anything is formatted."""

from hydraulic_common.core.log_throttle import LogThrottle


def test_due_at_most_once_per_period():
    now = [100.0]
    throttle = LogThrottle(1.0, clock=lambda: now[0])
    seen = []
    for step in range(2500):                 # 2.5 s of a 1 kHz condition
        now[0] = 100.0 + step * 1e-3
        if throttle.due():
            seen.append(round(now[0], 3))
    assert seen == [100.0, 101.0, 102.0]


def test_throttles_are_independent():
    now = [0.0]
    first, second = LogThrottle(1.0, clock=lambda: now[0]), LogThrottle(1.0, clock=lambda: now[0])
    assert first.due() and not first.due()
    assert second.due()                      # its own period, as rclpy's per call site
