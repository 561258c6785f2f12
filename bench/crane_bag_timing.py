"""Time reading a crane bag and identifying from it: the fast reader vs read_bag.

    python -m bench.crane_bag_timing BAG [--repeats 3]

Prints, per phase, the median wall and CPU time (``time.process_time``: on a machine shared
with other work the wall time also counts the waiting) of ``repeats`` runs: ``load`` is
``load_crane_experiment`` (read_bag_columns: CRCs, decoding of the needed fields),
``read_bag`` the object reader it replaced (CRCs + rosbags deserialisation of every message),
``minimal`` ``identify_minimal_model``, ``both`` ``identify_crane_model`` (minimal and
extended fit, choice).
"""

from __future__ import annotations

import argparse
import statistics
import time

from hydraulic_common.core.topics import CRANE_JOINT_MEASUREMENT, VALVE_COMMAND, recorded
from hydraulic_recording.bag import read_bag
from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_identification.core.extended_model import identify_crane_model
from hydraulic_identification.core.minimal_model import identify_minimal_model

TOPICS = {recorded(VALVE_COMMAND): 'hydraulic_interfaces/msg/ValveCommand',
          recorded(CRANE_JOINT_MEASUREMENT): 'hydraulic_interfaces/msg/CraneJointMeasurement'}


def _timed(function):
    wall, cpu = time.perf_counter(), time.process_time()
    result = function()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='crane_bag_timing', description=__doc__.split('\n')[0])
    parser.add_argument('bag')
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args(argv)
    times: dict[str, list[tuple[float, float]]] = {}
    for _ in range(args.repeats):
        data, *load = _timed(lambda: load_crane_experiment(args.bag))
        _, *old = _timed(lambda: read_bag(args.bag, TOPICS))
        _, *minimal = _timed(lambda: identify_minimal_model(data))
        _, *both = _timed(lambda: identify_crane_model(data))
        for name, value in (('load', load), ('read_bag', old), ('minimal', minimal),
                            ('both', both)):
            times.setdefault(name, []).append(value)
    print(f'{args.bag}: {data.duration_s:.1f} s of data, {len(data.command)} inputs, '
          f'{len(data.stroke_m)} encoder samples; median of {args.repeats}')
    for name, values in times.items():
        print(f'  {name:<9} wall {statistics.median(v[0] for v in values):6.3f} s   '
              f'cpu {statistics.median(v[1] for v in values):6.3f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
