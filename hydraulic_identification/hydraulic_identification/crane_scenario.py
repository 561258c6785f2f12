"""``crane_scenario``: the loader-crane paper's experiments through the ROS graph, in lockstep.

Subcommands (each writes bags, logs, figures and ``metrics.json`` under ``--out``):

* ``identify --frequency 0.2``: ``plant_sim`` (model ``crane_joint``) + ``excitation`` +
  ``bag_recorder``; the plant runs the excitation's duration, then the bag is identified
  offline (paper Figs. 3-5 and a Table I row).
* ``table1``: ``identify`` at 0.2 Hz and at 0.1 Hz, and Table I with the paper's columns.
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

import argparse
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hydraulic_common.launch_free import LaunchError, NodeSpec, run_lockstep_scenario
from hydraulic_identification.core.bag_io import BagError, read_bag, stamp_s
from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_identification.core.minimal_model import IdentificationError, identify_minimal_model
from hydraulic_identification.identify_bag import PAPER_TABLE_I, plot_identification, table_row

__all__ = ['IdentificationRun', 'TrackingRun', 'run_identification', 'run_tracking',
           'load_tracking', 'analyse_tracking', 'main']

MEASUREMENT_TOPIC = '/crane_joint_measurement'
COMMAND_TOPIC = '/valve_command'
TRUTH_TOPIC = '/crane_joint_truth'
CONTROLLER_STATUS_TOPIC = '/crane_controller/status'
PLANT_STATUS_TOPIC = '/plant_status'
# Paper §V: FF+FB gives "about 50 % peak error reduction" against FB alone on trajectory A.
PAPER_PEAK_ERROR_REDUCTION_PCT = 50.0


@dataclass(frozen=True)
class IdentificationRun:
    frequency_hz: float = 0.2
    amplitude: float = 0.8
    periods: int = 5
    lockstep_command_delay_s: float = 0.001
    plant_parameters: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return self.periods / self.frequency_hz


@dataclass(frozen=True)
class TrackingRun:
    trajectory: str = 'A'
    feedforward_enabled: bool = True
    periods: float = 1.5
    lockstep_command_delay_s: float = 0.001
    controller_parameters: dict = field(default_factory=dict)
    plant_parameters: dict = field(default_factory=dict)
    analysis_start_s: float | None = None   # peak errors from here (None: a quarter period)

    @property
    def analysis_from_s(self) -> float:
        if self.analysis_start_s is not None:
            return self.analysis_start_s
        return 0.25 / self.frequency_hz

    @property
    def frequency_hz(self) -> float:
        from hydraulic_controllers.core.crane_feedforward import TRAJECTORIES
        return TRAJECTORIES[self.trajectory].frequency_hz

    @property
    def duration_s(self) -> float:
        return self.periods / self.frequency_hz


def _record(run: IdentificationRun | TrackingRun, out_dir: Path, topics: list[str],
            nodes: list[NodeSpec], label: str, subscribers: int, progress: bool) -> Path:
    """One lockstep run of the crane joint, recorded; the plant starts once ``subscribers``
    read its measurement. Returns the bag path."""
    plant = NodeSpec(f'plant_sim_{label}', 'hydraulic_plant_sim', 'plant_sim', {
        'model': 'crane_joint', 'lockstep_command_delay_s': run.lockstep_command_delay_s,
        'lockstep_wait_for_subscribers': subscribers, **run.plant_parameters})
    return run_lockstep_scenario(out_dir, plant, run.duration_s, topics, nodes,
                                 progress=progress, label=label,
                                 probe_name='crane_scenario_probe').bag_path


def record_identification(run: IdentificationRun, out_dir: Path, progress: bool = True) -> Path:
    """Excite the plant open loop and record; returns the bag path."""
    excitation = NodeSpec('excitation', 'hydraulic_identification', 'excitation', {
        'amplitude': run.amplitude, 'frequency_hz': run.frequency_hz,
        'duration_s': run.duration_s}, exits_by_itself=True)
    # Only what identification needs: every 1 kHz topic more is load on the recorder, which
    # drops messages when it falls more than the publishers' history behind.
    return _record(run, out_dir, [MEASUREMENT_TOPIC, COMMAND_TOPIC, PLANT_STATUS_TOPIC],
                   [excitation], 'excite', subscribers=2, progress=progress)


def run_identification(run: IdentificationRun, out_dir: Path, progress: bool = True) -> dict:
    started = time.monotonic()
    bag_path = record_identification(run, out_dir, progress)
    data = load_crane_experiment(bag_path)
    fit = identify_minimal_model(data)
    title = f'excitation {run.frequency_hz:g} Hz, amplitude {run.amplitude:g}'
    plot_identification(fit, Path(out_dir), title)
    metrics = {'run': run.__dict__ | {'duration_s': run.duration_s}, 'fit': fit.as_dict(),
               'paper': PAPER_TABLE_I.get(run.frequency_hz), 'bag': str(bag_path),
               'wall_time_s': time.monotonic() - started}
    (Path(out_dir) / 'metrics.json').write_text(json.dumps(metrics, indent=2) + '\n')
    print(table_row(fit, f'{run.frequency_hz:g} Hz'))
    return metrics


# --- tracking -----------------------------------------------------------------------------
def record_tracking(run: TrackingRun, out_dir: Path, progress: bool = True,
                    start_controller: bool = True) -> Path:
    """Track ``run.trajectory`` and record; ``start_controller=False``: one runs already."""
    controller = NodeSpec('crane_controller', 'hydraulic_controllers', 'crane_controller', {
        'trajectory': run.trajectory, 'feedforward_enabled': run.feedforward_enabled,
        **run.controller_parameters})
    # The controller's status carries reference, measured stroke and command.
    return _record(run, out_dir, [CONTROLLER_STATUS_TOPIC, TRUTH_TOPIC, PLANT_STATUS_TOPIC],
                   [controller] if start_controller else [], 'track', subscribers=1,
                   progress=progress)


def load_tracking(bag_path: Path) -> dict[str, np.ndarray]:
    """Per sample: time, reference, measured stroke, true stroke, command (from the bag)."""
    messages = read_bag(bag_path, {
        CONTROLLER_STATUS_TOPIC: 'hydraulic_interfaces/msg/ControllerStatus',
        TRUTH_TOPIC: 'hydraulic_interfaces/msg/ActuatorState'}).messages
    status = {}
    for message in messages[CONTROLLER_STATUS_TOPIC]:
        if message.state == 'running':
            status.setdefault(message.sensor_sequence, message)
    truth = {}
    for message in messages[TRUTH_TOPIC]:
        key = round(stamp_s(message.header.stamp) * 1e3)
        truth.setdefault(key, message.position)
    keys = sorted(status)
    if not keys:
        raise BagError(f'{bag_path}: the controller never ran (no "running" status)')
    time_s = np.array([stamp_s(status[k].header.stamp) for k in keys])
    return {
        'time_s': time_s,
        'reference_m': np.array([status[k].reference[0] for k in keys]),
        'measured_m': np.array([status[k].measured[0] for k in keys]),
        'command': np.array([status[k].command[0] for k in keys]),
        'true_stroke_m': np.array([truth.get(round(t * 1e3), np.nan) for t in time_s]),
    }


def analyse_tracking(data: dict[str, np.ndarray], run: TrackingRun) -> dict:
    """Peak tracking errors from ``run.analysis_from_s`` (skipping the start-up transient)."""
    t = data['time_s'] - data['time_s'][0]
    keep = t >= run.analysis_from_s
    if not np.any(keep):
        raise BagError(f'the run ({t[-1]:g} s) ends before the analysis window starts '
                       f'({run.analysis_from_s:g} s)')
    measured_error = data['reference_m'] - data['measured_m']
    true_error = data['reference_m'] - data['true_stroke_m']
    return {
        'trajectory': run.trajectory, 'feedforward_enabled': run.feedforward_enabled,
        'samples': int(len(t)), 'window_s': [run.analysis_from_s, float(t[-1])],
        'peak_error_measured_m': float(np.nanmax(np.abs(measured_error[keep]))),
        'peak_error_true_m': float(np.nanmax(np.abs(true_error[keep]))),
        'rms_error_true_m': float(np.sqrt(np.nanmean(true_error[keep] ** 2))),
        'peak_command': float(np.max(np.abs(data['command']))),
    }


def plot_tracking(runs: list[tuple[TrackingRun, dict]], path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for run, data in runs:
        t = data['time_s'] - data['time_s'][0]
        label = 'FF + FB' if run.feedforward_enabled else 'FB only'
        axes[0].plot(t, (data['reference_m'] - data['true_stroke_m']) * 1e3, lw=1.0,
                     label=f'{label} (true stroke)')
        axes[0].plot(t, (data['reference_m'] - data['measured_m']) * 1e3, lw=0.4, alpha=0.5,
                     label=f'{label} (encoder)')
    run, data = runs[-1]
    t = data['time_s'] - data['time_s'][0]
    axes[1].plot(t, data['reference_m'] * 1e3, 'k--', lw=1.0, label='reference')
    axes[1].plot(t, data['measured_m'] * 1e3, lw=0.8,
                 label='measured ' + ('FF + FB' if run.feedforward_enabled else 'FB only'))
    axes[0].set_ylabel('control error [mm]')
    axes[1].set_ylabel('stroke [mm]')
    axes[1].set_xlabel('time [s]')
    axes[0].set_title(title, fontsize=10)
    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def run_tracking(runs: list[TrackingRun], out_dir: Path, progress: bool = True) -> dict:
    out_dir = Path(out_dir)
    results = []
    for run in runs:
        name = f'{run.trajectory}_{"ff_fb" if run.feedforward_enabled else "fb"}'
        bag = record_tracking(run, out_dir / name, progress)
        data = load_tracking(bag)
        metrics = analyse_tracking(data, run)
        metrics['bag'] = str(bag)
        results.append((run, data, metrics))
        print(f'trajectory {run.trajectory} {"FF+FB" if run.feedforward_enabled else "FB   "}: '
              f'peak error {metrics["peak_error_true_m"] * 1e3:.2f} mm (true stroke), '
              f'{metrics["peak_error_measured_m"] * 1e3:.2f} mm (encoder), peak |u| '
              f'{metrics["peak_command"]:.2f}')
    summary = {'runs': [m for _r, _d, m in results]}
    by_ff = {r.feedforward_enabled: m for r, _d, m in results}
    if set(by_ff) == {True, False}:
        for which in ('true', 'measured'):
            fb, ff = by_ff[False][f'peak_error_{which}_m'], by_ff[True][f'peak_error_{which}_m']
            summary[f'peak_error_reduction_{which}_pct'] = 100.0 * (1.0 - ff / fb)
        summary['paper_peak_error_reduction_pct'] = PAPER_PEAK_ERROR_REDUCTION_PCT
        print(f'FF+FB cuts the peak error by {summary["peak_error_reduction_true_pct"]:.0f} % '
              f'(true stroke), {summary["peak_error_reduction_measured_pct"]:.0f} % (encoder)'
              f'   (paper: about {PAPER_PEAK_ERROR_REDUCTION_PCT:g} %)')
    plot_tracking([(r, d) for r, d, _m in results], out_dir / 'tracking.png',
                  f'trajectory {runs[0].trajectory} (lockstep, crane_joint defaults)')
    (out_dir / 'metrics.json').write_text(json.dumps(summary, indent=2) + '\n')
    return summary


# --- command line -------------------------------------------------------------------------
def _plant_parameters(pairs: list[str]) -> dict:
    out = {}
    for pair in pairs:
        name, _, value = pair.partition(':=')
        if not _:
            raise SystemExit(f'--plant expects name:=value, got {pair!r}')
        try:
            out[name] = json.loads(value)
        except json.JSONDecodeError:
            out[name] = value
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    identify = sub.add_parser('identify', help='excite, record, identify')
    identify.add_argument('--frequency', type=float, default=0.2)
    table = sub.add_parser('table1', help='identify at 0.2 and 0.1 Hz: Table I')
    track = sub.add_parser('track', help='track trajectory A or B')
    track.add_argument('--trajectory', choices=('A', 'B'), default='A')
    track.add_argument('--feedback-only', action='store_true')
    track.add_argument('--compare', action='store_true', help='FB only, then FF + FB')
    track.add_argument('--periods', type=float, default=1.5)
    autotune = sub.add_parser('autotune', help='excite, identify, push, track A')
    autotune.add_argument('--periods', type=float, default=1.5)
    for command in (identify, table, autotune):
        command.add_argument('--amplitude', type=float, default=0.8)
        command.add_argument('--excitation-periods', type=int, default=5)
    for command in (identify, table, track, autotune):
        command.add_argument('--out', type=Path, default=None)
        command.add_argument('--plant', action='append', default=[],
                             help='plant_sim parameter name:=value (repeatable)')
        command.add_argument('--no-progress', action='store_true')
    args = parser.parse_args(argv)
    out = args.out or Path('out/crane') / args.command
    plant = _plant_parameters(args.plant)
    progress = not args.no_progress
    try:
        if args.command == 'identify':
            run_identification(IdentificationRun(args.frequency, args.amplitude,
                                                 args.excitation_periods,
                                                 plant_parameters=plant), out, progress)
        elif args.command == 'table1':
            results = {}
            for frequency in (0.2, 0.1):
                results[frequency] = run_identification(
                    IdentificationRun(frequency, args.amplitude, args.excitation_periods,
                                      plant_parameters=plant),
                    out / f'{frequency:g}hz', progress)['fit']
            print(format_table_one(results))
            (out / 'table1.json').write_text(json.dumps(
                {f'{f:g}': r for f, r in results.items()}, indent=2) + '\n')
        elif args.command == 'track':
            runs = [TrackingRun(args.trajectory, False, args.periods, plant_parameters=plant),
                    TrackingRun(args.trajectory, True, args.periods, plant_parameters=plant)]
            if not args.compare:
                runs = [runs[0] if args.feedback_only else runs[1]]
            run_tracking(runs, out, progress)
        else:
            from hydraulic_identification.crane_autotune import run_autotune
            run_autotune(out, IdentificationRun(0.2, args.amplitude, args.excitation_periods,
                                                plant_parameters=plant),
                         TrackingRun('A', True, args.periods, plant_parameters=plant), progress)
    except (BagError, IdentificationError, LaunchError) as error:
        print(f'crane_scenario: {error}', file=sys.stderr)
        return 2
    return 0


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
