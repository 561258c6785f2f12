"""``salvage_bag``: make a complete bag out of a recording that was never closed.

    ros2 run hydraulic_recording salvage_bag BAG [--out NEW_BAG]

A recorder that was killed (SIGKILL, OOM killer, a power cut) leaves its bag directory without
``metadata.yaml`` and its MCAP file without the summary, so no reader opens it. This copies
every complete chunk of the MCAP file whose CRC holds (every committed message of a sqlite3
file) into a new MCAP bag (default ``BAG_salvaged``) that ``ros2 bag``, ``rosbags`` and the
analyses read. The recording itself is left as it is. Prints per topic the messages recovered,
each damaged chunk left out (its topics and time range) and where reading stopped; a bag that
cannot be salvaged gives one line on stderr and exit code 2. Needs no ROS.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hydraulic_common.core.cli import ArgumentParser
from hydraulic_recording.bag.errors import reports_bag_errors
from hydraulic_recording.bag.salvage import salvage_bag

__all__ = ['main']


@reports_bag_errors('salvage_bag', OSError)
def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog='salvage_bag', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', type=Path, help='bag directory (or its .mcap / .db3 file)')
    parser.add_argument('--out', type=Path, default=None,
                        help='new bag directory (default: BAG_salvaged beside BAG)')
    args = parser.parse_args(argv)
    report = salvage_bag(args.bag, args.out)
    for topic, count in sorted(report.messages.items()):
        print(f'  {topic}: {count} messages')
    for chunk in report.damaged:
        print(f'  left out: {chunk.describe(report.origin_ns)}')
    print(f'salvaged {report.total} messages into {report.target} (reading stopped: '
          f'{report.stopped})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
