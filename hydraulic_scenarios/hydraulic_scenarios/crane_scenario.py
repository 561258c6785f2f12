"""``crane_scenario``: the loader-crane paper's experiments through the ROS graph, in lockstep.

Subcommands (each writes bags, logs, figures and ``metrics.json`` under ``--out``):

* ``identify --frequency 0.2``: ``plant_sim`` (model ``crane_joint``) + ``crane_excitation`` +
  ``bag_recorder``; the plant runs the excitation's duration, then the bag is identified
  offline (paper Figs. 3-5 and a Table I row).
* ``table1``: ``identify`` at 0.2 Hz and at 0.1 Hz, Table I with the paper's columns, and the
  cross-validation: the model identified at each frequency predicts the other's record
  (prediction RMS, against the noise floor); everything in ``metrics.json``.
* ``ramp``: the paper's Fig. 7, an open-loop input ramp from rest (``crane_excitation
  waveform:=ramp``): at which input the joint starts to move, against the true W/2; once on
  the ``--plant`` plant, and with ``--beside-default`` once more on the default plant.
* ``track --trajectory A``: ``plant_sim`` + ``crane_controller`` + ``bag_recorder``; with
  ``--compare`` once with feedback only and once with feed-forward + feedback, and the peak
  tracking error of each (paper Fig. 8: about 50 % less with the feed-forward).
* ``autotune``: the whole loop - a running ``crane_controller`` (disabled, wrong model) and
  ``identifier``; excite and record; call ``/identifier/identify`` on the bag, which pushes
  K, Td, W into the controller; enable it; track trajectory A.

Every run is lockstep (deterministic: same command line, same numbers). The figures are
computed from the bags alone.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hydraulic_common.core.cli import (ArgumentParser, fail, output_directory, positive_float,
                                       positive_int)
from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_recording.bag import BagError
from hydraulic_identification.core.cross_validation import cross_validate
from hydraulic_identification.core.fit_quality import IdentificationError
from hydraulic_models.crane import PAPER_TABLE_I

from hydraulic_scenarios.crane_autotune import run_autotune
from hydraulic_scenarios.crane_runs import (IdentificationRun, RampRun, TrackingRun,
                                            identify_recording, run_identification, run_ramp,
                                            run_tracking)
from hydraulic_identification.crane_identify_bag import table_row
from hydraulic_scenarios.launch_free import LaunchError, add_layout_option, apply_layout_option
from hydraulic_scenarios.processes import interruptible

__all__ = ['format_table_one', 'main']


def _plant_parameters(pairs: list[str]) -> dict:
    out = {}
    for pair in pairs:
        name, _, value = pair.partition(':=')
        if not _:
            fail('crane_scenario', f'--plant expects name:=value, got {pair!r}')
        try:
            out[name] = json.loads(value)
        except json.JSONDecodeError:
            out[name] = value
    return out


@interruptible('crane_scenario')
def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog='crane_scenario', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    identify = sub.add_parser('identify', help='excite, record, identify')
    identify.add_argument('--frequency', type=positive_float, default=0.2)
    table = sub.add_parser('table1', help='identify at 0.2 and 0.1 Hz: Table I')
    track = sub.add_parser('track', help='track trajectory A or B')
    track.add_argument('--trajectory', choices=('A', 'B'), default='A')
    track.add_argument('--feedback-only', action='store_true')
    track.add_argument('--compare', action='store_true', help='FB only, then FF + FB')
    track.add_argument('--periods', type=positive_float, default=1.5)
    autotune = sub.add_parser('autotune', help='excite, identify, push, track A')
    autotune.add_argument('--periods', type=positive_float, default=1.5)
    ramp = sub.add_parser('ramp', help='input ramp from rest: onset of motion (Fig. 7)')
    ramp.add_argument('--amplitude', type=positive_float, default=0.5,
                      help='input at the end of the ramp (default 0.5)')
    ramp.add_argument('--duration', type=positive_float, default=20.0,
                      help='ramp time [s] (default 20: 0.025 per second)')
    ramp.add_argument('--beside-default', action='store_true',
                      help='run the default plant too, for comparison')
    for command in (identify, table, autotune):
        command.add_argument('--amplitude', type=positive_float, default=0.8)
        command.add_argument('--excitation-periods', type=positive_int, default=5)
    for command in (identify, table, track, autotune, ramp):
        command.add_argument('--out', type=output_directory, default=None)
        command.add_argument('--plant', action='append', default=[],
                             help='plant_sim parameter name:=value (repeatable)')
        command.add_argument('--no-progress', action='store_true')
        add_layout_option(command)
    args = parser.parse_args(argv)
    apply_layout_option(args)
    out = args.out or Path('out/crane') / args.command
    plant = _plant_parameters(args.plant)
    progress = not args.no_progress
    try:
        if args.command == 'identify':
            run_identification(IdentificationRun(args.frequency, args.amplitude,
                                                 args.excitation_periods,
                                                 plant_parameters=plant), out, progress)
        elif args.command == 'table1':
            run_table_one(out, args.amplitude, args.excitation_periods, plant, progress)
        elif args.command == 'ramp':
            if args.amplitude > 1.0:
                fail('crane_scenario', f'--amplitude must be <= 1 (the valve range), got '
                                       f'{args.amplitude:g}')
            runs = {'plant': RampRun(args.amplitude, args.duration, plant_parameters=plant)}
            if args.beside_default:
                runs['default'] = RampRun(args.amplitude, args.duration)
            run_ramp(runs, out, progress)
        elif args.command == 'track':
            runs = [TrackingRun(args.trajectory, False, args.periods, plant_parameters=plant),
                    TrackingRun(args.trajectory, True, args.periods, plant_parameters=plant)]
            if not args.compare:
                runs = [runs[0] if args.feedback_only else runs[1]]
            run_tracking(runs, out, progress)
        else:
            run_autotune(out, IdentificationRun(0.2, args.amplitude, args.excitation_periods,
                                                plant_parameters=plant),
                         TrackingRun('A', True, args.periods, plant_parameters=plant), progress)
    except (BagError, IdentificationError, LaunchError) as error:
        fail('crane_scenario', str(error))
    return 0


def run_table_one(out: Path, amplitude: float, periods: int, plant: dict,
                  progress: bool = True) -> dict:
    """Identify at 0.2 and 0.1 Hz; Table I and the cross-validation into ``metrics.json``."""
    records = {}
    for frequency in (0.2, 0.1):
        data, fit, metrics = identify_recording(
            IdentificationRun(frequency, amplitude, periods, plant_parameters=plant),
            out / f'{frequency:g}hz', progress)
        print(table_row(fit, f'{frequency:g} Hz'))
        records[frequency] = (data, fit, metrics)
    results = {frequency: record[1].as_dict() for frequency, record in records.items()}
    print(format_table_one(results))
    crossing = {}
    for source, target in ((0.2, 0.1), (0.1, 0.2)):
        check = cross_validate(records[source][1], records[target][0], records[target][1])
        crossing[f'{source:g}->{target:g}'] = check
        print(f'model of {source:g} Hz predicts the {target:g} Hz record: RMS '
              f'{check["prediction_rms_m"] * 1e3:.2f} mm = '
              f'{check["prediction_to_noise_ratio"]:.1f} x its noise floor '
              f'({check["own_residual_rms_m"] * 1e3:.2f} mm its own fit)')
    summary = {'plant': plant, 'amplitude': amplitude, 'periods': periods,
               'fits': {f'{f:g}': r for f, r in results.items()},
               'paper': {f'{f:g}': v for f, v in PAPER_TABLE_I.items()},
               'cross_validation': crossing,
               'runs': {f'{f:g}': r[2] for f, r in records.items()}}
    write_atomically(out / 'metrics.json', json.dumps(summary, indent=2) + '\n')
    write_atomically(out / 'table1.json', json.dumps(summary['fits'], indent=2) + '\n')
    return summary


def format_table_one(results: dict[float, dict]) -> str:
    """Table I: identified vs paper, per frequency."""
    lines = ['Table I            0.2 Hz: sim   paper     0.1 Hz: sim   paper']
    for key, label, digits in (('gain', 'K [m/s]', 4), ('dead_time_s', 'Td [s]', 3),
                               ('dead_zone_width', 'W [1]', 3)):
        cells = []
        for frequency in (0.2, 0.1):
            cells.append(f'{results[frequency][key]:>12.{digits}f} '
                         f'{PAPER_TABLE_I[frequency][key]:>7.{digits}f}')
        lines.append(f'{label:<18}' + '    '.join(cells))
    return '\n'.join(lines)


if __name__ == '__main__':
    sys.exit(main())
