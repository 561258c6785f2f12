"""The loader-crane paper's experiments as runs through the ROS graph, in lockstep.

:class:`IdentificationRun` (``plant_sim`` model ``crane_joint`` + ``excitation`` +
``bag_recorder``, identified offline) and :class:`TrackingRun` (``plant_sim`` +
``crane_controller`` + ``bag_recorder``), with the analyses and plots of their bags. The
command line is :mod:`hydraulic_scenarios.crane_scenario`; the auto-tune loop
:mod:`hydraulic_scenarios.crane_autotune`.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hydraulic_common.atomic_file import write_atomically
from hydraulic_scenarios.launch_free import NodeSpec, run_lockstep_scenario
from hydraulic_identification.core.bag_io import BagError, read_bag, stamp_s
from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_identification.core.extended_model import identify_crane_model
from hydraulic_identification.identify_bag import plot_identification, table_row
from hydraulic_models.crane import PAPER_PEAK_ERROR_REDUCTION_PCT, PAPER_TABLE_I

__all__ = ['IdentificationRun', 'TrackingRun', 'analyse_tracking', 'load_tracking',
           'plot_tracking', 'record_identification', 'record_tracking', 'run_identification',
           'run_tracking']

MEASUREMENT_TOPIC = '/crane_joint_measurement'
COMMAND_TOPIC = '/valve_command'
TRUTH_TOPIC = '/crane_joint_truth'
CONTROLLER_STATUS_TOPIC = '/crane_controller/status'
PLANT_STATUS_TOPIC = '/plant_status'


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
    selection = identify_crane_model(data)
    fit = selection.minimal
    title = f'excitation {run.frequency_hz:g} Hz, amplitude {run.amplitude:g}'
    plot_identification(fit, Path(out_dir), title)
    # 'fit': the minimal model (Table I); 'selection': the extended model and the choice.
    metrics = {'run': run.__dict__ | {'duration_s': run.duration_s}, 'fit': fit.as_dict(),
               'selection': selection.as_dict(),
               'paper': PAPER_TABLE_I.get(run.frequency_hz), 'bag': str(bag_path),
               'wall_time_s': time.monotonic() - started}
    write_atomically(Path(out_dir) / 'metrics.json', json.dumps(metrics, indent=2) + '\n')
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
    write_atomically(out_dir / 'metrics.json', json.dumps(summary, indent=2) + '\n')
    return summary
