"""Machine floor: a bare Python loop sleeping to absolute 1 ms deadlines - no IPC, no work.

Whatever period error this loop shows comes from the machine (scheduler, virtualisation,
other load), not from ROS or our code: the figure every other loop is to be read against.

    python -m bench.sleep_floor --duration 60 --out floor.npz
"""

from __future__ import annotations

import time

from bench.loop_cli import loop_arguments

__all__ = ['main']


def main(argv: list[str] | None = None) -> int:
    from hydraulic_common.core.timing_log import StepTimingLog

    args = loop_arguments(__doc__, argv)
    period_s = 1.0 / args.rate
    log = StepTimingLog(args.out, period_s)
    if args.started_file:
        open(args.started_file, 'w').close()
    monotonic = time.monotonic
    start_s = log.start_s = monotonic()
    for sequence in range(int(round(args.duration / period_s))):
        remaining = start_s + sequence * period_s - monotonic()
        if remaining > 0.0:
            time.sleep(remaining)
        log.publish_s.append(monotonic())
        log.publish_sequence.append(sequence)
    log.save()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
