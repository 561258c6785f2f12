"""``crane_study``: the crane identification on randomly drawn realistic plants.

For each of ``--plants`` plants drawn (seeded by ``--seed``) from the ranges of
:data:`hydraulic_scenarios.core.crane_study.PLANT_RANGES` around the ``loader_crane`` preset:
``plant_sim`` (model ``crane_joint``) + ``crane_excitation`` + ``bag_recorder`` in lockstep, then
the identification of the recorded bag (the one every crane run uses,
:data:`hydraulic_scenarios.crane_runs.identify`), compared with the plant's truth. One line per
plant as it finishes; ``metrics.json`` (rewritten after every plant: per plant the drawn
parameters, truth, estimate, errors, verdict, residual against the noise floor; the summary) and
``study.png`` (parameter errors per plant, verdict counts) under ``--out``.

The excitation is shorter than the paper's 5 periods (default 3 periods at 0.2 Hz, 15 s): 20
plants then take about 20 min on a loaded 2-core machine, and 3 periods give ~1700 encoder
samples, which the fit quality's whiteness test needs at least 4 x 10 blocks of 0.25 s of.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_common.core.cli import (ArgumentParser, fail, non_negative_int, output_directory,
                                       positive_float, positive_int)
from hydraulic_recording.bag import BagError
from hydraulic_identification.core.fit_quality import IdentificationError

from hydraulic_scenarios.core.crane_study import (PLANT_RANGES, compare, draw_plants,
                                                  plant_parameters, plot_study, summarise, truth)
from hydraulic_scenarios.crane_runs import IdentificationRun, identify_recording
from hydraulic_scenarios.launch_free import LaunchError
from hydraulic_scenarios.processes import interruptible

__all__ = ['main', 'run_study']


def run_study(count: int, seed: int, out: Path, frequency_hz: float = 0.2,
              amplitude: float = 0.8, periods: int = 3, progress: bool = False,
              keep_bags: bool = False) -> dict:
    out = Path(out)
    started = time.monotonic()
    plants = []
    report = {}
    for index, fields in enumerate(draw_plants(count, seed)):
        plant_started = time.monotonic()
        entry = {'index': index, 'drawn': fields, 'truth': truth(fields, frequency_hz)}
        plants.append(entry)
        run = IdentificationRun(frequency_hz, amplitude, periods,
                                plant_parameters=plant_parameters(fields))
        directory = out / f'plant_{index:02d}'
        try:
            _data, fit, metrics = identify_recording(run, directory, progress, plots=False,
                                                     write_metrics=False)
        except (BagError, IdentificationError, LaunchError) as error:
            entry['error'] = str(error)
            line = f'failed: {error}'
        else:
            entry['estimate'] = fit.as_dict()
            entry['comparison'] = compare(entry['truth'], entry['estimate'])
            entry['stroke_range_m'] = metrics['stroke_range_m']
            c = entry['comparison']
            e = c['errors']
            line = (f'K {100 * e["gain_rel"]:+5.1f} %  Td {1e3 * e["dead_time_s"]:+5.0f} ms  '
                    f'W {100 * e["dead_zone_width_rel"]:+5.1f} %  {c["model"]}: {c["verdict"]} '
                    f'(residual {c["residual_to_noise_ratio"]:.1f} x floor)')
            if not keep_bags:
                _remove_bag(directory / 'bag')
        entry['wall_time_s'] = time.monotonic() - plant_started
        print(f'plant {index + 1:2d}/{count}: {line}  [{entry["wall_time_s"]:.0f} s]',
              flush=True)
        report = {'seed': seed, 'frequency_hz': frequency_hz, 'amplitude': amplitude,
                  'periods': periods, 'duration_s': run.duration_s,
                  'ranges': [{'field': name, 'low': low, 'high': high, 'why': why}
                             for name, low, high, why in PLANT_RANGES],
                  'summary': summarise(plants), 'plants': plants,
                  'wall_time_s': time.monotonic() - started}
        write_atomically(out / 'metrics.json', json.dumps(report, indent=2) + '\n')
    summary = report['summary']
    if summary['identified']:
        plot_study(plants, summary, out / 'study.png',
                   f'{count} plants around loader_crane (seed {seed}), {periods} periods at '
                   f'{frequency_hz:g} Hz')
    counts = ', '.join(f'{n} {k}' for k, n in summary['verdict_counts'].items())
    print(f'{summary["identified"]} of {count} plants identified: {counts}; '
          f'{time.monotonic() - started:.0f} s')
    return report


def _remove_bag(path: Path) -> None:
    import shutil
    shutil.rmtree(path, ignore_errors=True)


@interruptible('crane_study')
def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog='crane_study', description=__doc__.split('\n\n')[0])
    parser.add_argument('--plants', type=positive_int, default=20)
    parser.add_argument('--seed', type=non_negative_int, default=1)
    parser.add_argument('--frequency', type=positive_float, default=0.2)
    parser.add_argument('--amplitude', type=positive_float, default=0.8)
    parser.add_argument('--excitation-periods', type=positive_int, default=3)
    parser.add_argument('--out', type=output_directory, default=Path('out/crane/study'))
    parser.add_argument('--keep-bags', action='store_true')
    parser.add_argument('--progress', action='store_true', help='a progress bar per plant')
    args = parser.parse_args(argv)
    if args.amplitude > 1.0:
        fail('crane_study', f'--amplitude must be <= 1 (the valve range), got {args.amplitude:g}')
    run_study(args.plants, args.seed, args.out, args.frequency, args.amplitude,
              args.excitation_periods, args.progress, args.keep_bags)
    return 0


if __name__ == '__main__':
    sys.exit(main())
