"""The loader-crane paper's experiments as runs through the ROS graph, in lockstep.

:class:`IdentificationRun` (``plant_sim`` model ``crane_joint`` + ``crane_excitation`` +
``bag_recorder``, identified offline) and :class:`TrackingRun` (``plant_sim`` +
``crane_controller`` + ``bag_recorder``), with the analyses and plots of their bags. The
command line is :mod:`hydraulic_scenarios.crane_scenario`; the auto-tune loop
:mod:`hydraulic_scenarios.crane_autotune`.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hydraulic_common.core.topics import (CRANE_JOINT_MEASUREMENT, PLANT_STATUS, VALVE_COMMAND,
                                          node_topic, recorded)
from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_scenarios.node_spec import NodeSpec
from hydraulic_scenarios.scenario_runner import ScenarioSpec, run_scenario
from hydraulic_recording.bag import BagError, read_bag, stamp_s
from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_identification.core.extended_model import identify_crane_model
from hydraulic_identification.core.minimal_model import IdentificationData, identify_minimal_model
from hydraulic_identification.crane_identify_bag import plot_identification, table_row
from hydraulic_models.crane import PAPER_PEAK_ERROR_REDUCTION_PCT, PAPER_TABLE_I

__all__ = ['IdentificationRun', 'RampRun', 'TrackingRun', 'analyse_ramp', 'analyse_tracking',
           'identify', 'identify_recording', 'load_tracking', 'plot_tracking',
           'record_identification', 'record_tracking', 'run_identification', 'run_ramp',
           'run_tracking']

MEASUREMENT_TOPIC = recorded(CRANE_JOINT_MEASUREMENT)
COMMAND_TOPIC = recorded(VALVE_COMMAND)
TRUTH_TOPIC = '/crane_joint_truth'
CONTROLLER_STATUS_TOPIC = node_topic('crane_controller', 'status')
PLANT_STATUS_TOPIC = recorded(PLANT_STATUS)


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
    spec = ScenarioSpec(plant, run.duration_s, topics, nodes, label=label,
                        probe_name='crane_scenario_probe')
    return run_scenario(spec, out_dir, progress=progress).bag_path


def record_identification(run: IdentificationRun, out_dir: Path, progress: bool = True) -> Path:
    """Excite the plant open loop and record; returns the bag path."""
    excitation = NodeSpec('crane_excitation', 'hydraulic_identification', 'crane_excitation', {
        'amplitude': run.amplitude, 'frequency_hz': run.frequency_hz,
        'duration_s': run.duration_s}, exits_by_itself=True)
    # Only what identification needs: every 1 kHz topic more is load on the recorder, which
    # drops messages when it falls more than the publishers' history behind.
    return _record(run, out_dir, [MEASUREMENT_TOPIC, COMMAND_TOPIC, PLANT_STATUS_TOPIC],
                   [excitation], 'excite', subscribers=2, progress=progress)


#: The identification every crane run uses: bag data in, a result object out (its
#: ``as_dict()``, ``verdict`` and ``residual_rms_m`` are what the runs report).
identify = identify_minimal_model


def identify_recording(run: IdentificationRun, out_dir: Path, progress: bool = True,
                       plots: bool = True, write_metrics: bool = True):
    """Excite, record, identify: ``(data, fit, metrics)``; ``metrics.json`` and Figs. 3-5
    in ``out_dir`` (unless ``write_metrics`` / ``plots`` is false)."""
    started = time.monotonic()
    bag_path = record_identification(run, out_dir, progress)
    data: IdentificationData = load_crane_experiment(bag_path)
    selection = identify_crane_model(data)
    fit = selection.minimal
    if plots:
        title = f'excitation {run.frequency_hz:g} Hz, amplitude {run.amplitude:g}'
        plot_identification(fit, Path(out_dir), title)
    # 'fit': the minimal model (Table I); 'selection': the extended model and the choice.
    metrics = {'run': run.__dict__ | {'duration_s': run.duration_s}, 'fit': fit.as_dict(),
               'selection': selection.as_dict(),
               'paper': PAPER_TABLE_I.get(run.frequency_hz), 'bag': str(bag_path),
               'stroke_range_m': [float(data.stroke_m.min()), float(data.stroke_m.max())],
               'wall_time_s': time.monotonic() - started}
    if write_metrics:
        write_atomically(Path(out_dir) / 'metrics.json', json.dumps(metrics, indent=2) + '\n')
    return data, fit, metrics


def run_identification(run: IdentificationRun, out_dir: Path, progress: bool = True) -> dict:
    _data, fit, metrics = identify_recording(run, out_dir, progress)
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
    plt = headless_pyplot()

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


def _plant_label(parameters: dict) -> str:
    return ', '.join(f'{k}:={v}' for k, v in parameters.items()) or 'defaults'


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
    summary = {'plant': runs[0].plant_parameters, 'runs': [m for _r, _d, m in results]}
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
                  f'trajectory {runs[0].trajectory} (lockstep, crane_joint '
                  f'{_plant_label(runs[0].plant_parameters)})')
    write_atomically(out_dir / 'metrics.json', json.dumps(summary, indent=2) + '\n')
    return summary


# --- the ramp test (paper Fig. 7) ---------------------------------------------------------
@dataclass(frozen=True)
class RampRun:
    """Open-loop input ramp ``u = amplitude t / duration_s`` from rest (paper Fig. 7)."""

    amplitude: float = 0.5
    duration_s: float = 20.0
    onset_threshold_m: float = 1e-4      # true stroke: motion counts from this on
    encoder_threshold_m: float = 1e-3    # encoder: at least this (noise + vibration ~0.4 mm)
    lockstep_command_delay_s: float = 0.001
    plant_parameters: dict = field(default_factory=dict)

    @property
    def rate_per_s(self) -> float:
        return self.amplitude / self.duration_s


def record_ramp(run: RampRun, out_dir: Path, progress: bool = True) -> Path:
    excitation = NodeSpec('crane_excitation', 'hydraulic_identification', 'crane_excitation', {
        'waveform': 'ramp', 'amplitude': run.amplitude, 'duration_s': run.duration_s},
        exits_by_itself=True)
    return _record(run, out_dir, [MEASUREMENT_TOPIC, COMMAND_TOPIC, TRUTH_TOPIC,
                                  PLANT_STATUS_TOPIC], [excitation], 'ramp', subscribers=2,
                   progress=progress)


def load_ramp(bag_path: Path) -> dict[str, np.ndarray]:
    """Per command: time, input, true stroke; per encoder update: time, value (from the bag)."""
    messages = read_bag(bag_path, {
        COMMAND_TOPIC: 'hydraulic_interfaces/msg/ValveCommand',
        MEASUREMENT_TOPIC: 'hydraulic_interfaces/msg/CraneJointMeasurement',
        TRUTH_TOPIC: 'hydraulic_interfaces/msg/ActuatorState'}).messages
    commands = {}
    for message in messages[COMMAND_TOPIC]:
        commands.setdefault(message.sensor_sequence, (stamp_s(message.header.stamp),
                                                      float(message.current[0])))
    truth = {}
    for message in messages[TRUTH_TOPIC]:
        truth.setdefault(round(stamp_s(message.header.stamp) * 1e3), message.position)
    encoder = {}
    for message in messages[MEASUREMENT_TOPIC]:
        encoder.setdefault(message.stroke_update_count, (stamp_s(message.stroke_stamp),
                                                         float(message.stroke)))
    if not commands or not truth:
        raise BagError(f'{bag_path}: no commands or no truth recorded')
    command_time, command = (np.array(v) for v in zip(*sorted(commands.values())))
    encoder_time, encoder_value = (np.array(v) for v in zip(*sorted(encoder.values())))
    return {'time_s': command_time, 'input': command,
            'true_stroke_m': np.array([truth.get(round(t * 1e3), np.nan) for t in command_time]),
            'encoder_time_s': encoder_time, 'encoder_m': encoder_value}


def analyse_ramp(data: dict[str, np.ndarray], run: RampRun) -> dict:
    """Input at the onset of motion (true stroke; encoder) against the true W/2."""
    from hydraulic_plant_sim.plants.crane_joint import PARAMETERS, build_config

    values = {spec.name: spec.default for spec in PARAMETERS} | dict(run.plant_parameters)
    config = build_config(values)
    t0 = data['time_s'][0]
    true = data['true_stroke_m']
    moved = np.flatnonzero(np.abs(true - true[0]) > run.onset_threshold_m)
    onset_true = None if len(moved) == 0 else int(moved[0])
    # The encoder: its value against the mean of its first second (noise 0.2 mm + 0.3 mm
    # vibration: the threshold is 3 x that noise or the true-stroke threshold, the larger).
    et, ev = data['encoder_time_s'], data['encoder_m']
    rest = ev[et < et[0] + 1.0]
    threshold = max(run.encoder_threshold_m, 3.0 * float(np.std(rest)))
    moved_encoder = np.flatnonzero(np.abs(ev - rest.mean()) > threshold)
    onset_encoder_s = None if len(moved_encoder) == 0 else float(et[moved_encoder[0]])

    def input_at(time_s: float) -> float:
        return float(data['input'][max(np.searchsorted(data['time_s'], time_s, 'right') - 1, 0)])

    half_width = 0.5 * config.dead_zone_width
    lag_s = config.aggregated_lag_s(0.0) + run.lockstep_command_delay_s
    result = {
        'ramp_rate_per_s': run.rate_per_s, 'amplitude': run.amplitude,
        'duration_s': run.duration_s, 'onset_threshold_m': run.onset_threshold_m,
        'true_half_dead_zone': half_width,
        # The input the valve sees lags the command: at the ramp's rate that is rate x lag.
        'lag_s': lag_s, 'lag_input': run.rate_per_s * lag_s,
        # A minimal-model joint (the dead zone alone, true K, W, lag) moves the threshold
        # after the band's edge when K r t^2 / 2 = threshold: u = W/2 + r lag + sqrt(2 r thr / K).
        'minimal_model_onset_input': half_width + run.rate_per_s * lag_s + math.sqrt(
            2.0 * run.rate_per_s * run.onset_threshold_m / config.gain_m_per_s),
        'breakaway_force_n': config.breakaway_force_n,
        'paper_half_dead_zone': 0.5 * PAPER_TABLE_I[0.2]['dead_zone_width'],
        'final_stroke_change_m': float(true[-1] - true[0]),
    }
    if onset_true is not None:
        result['onset_time_true_s'] = float(data['time_s'][onset_true] - t0)
        result['onset_input_true'] = float(data['input'][onset_true])
        result['onset_excess_true'] = result['onset_input_true'] - half_width
        result['onset_beyond_minimal_model'] = (result['onset_input_true']
                                                - result['minimal_model_onset_input'])
    if onset_encoder_s is not None:
        result['onset_time_encoder_s'] = onset_encoder_s - t0
        result['onset_input_encoder'] = input_at(onset_encoder_s)
        result['onset_excess_encoder'] = result['onset_input_encoder'] - half_width
        result['encoder_threshold_m'] = threshold
    return result


def plot_ramp(runs: list[tuple[str, dict, dict]], path: Path) -> None:
    """Stroke change and input against time (the paper's Fig. 7 shows both, opposite)."""
    plt = headless_pyplot()

    figure, axis = plt.subplots(figsize=(9, 4.5))
    for index, (label, data, metrics) in enumerate(runs):
        colour = f'C{index}'
        t = data['time_s'] - data['time_s'][0]
        axis.plot(data['encoder_time_s'] - data['time_s'][0],
                  (data['encoder_m'] - data['encoder_m'][0]) * 1e3, color=colour, lw=0.5,
                  alpha=0.5)
        axis.plot(t, (data['true_stroke_m'] - data['true_stroke_m'][0]) * 1e3, color=colour,
                  lw=1.2, label=f'{label}: stroke change (true; thin: encoder)')
        if 'onset_time_true_s' in metrics:
            axis.axvline(metrics['onset_time_true_s'], color=colour, ls=':', lw=1.0)
    axis.set_xlabel('time [s]')
    axis.set_ylabel('stroke change [mm]')
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8, loc='upper left')
    data = runs[0][1]
    right = axis.twinx()
    right.plot(data['time_s'] - data['time_s'][0], data['input'], 'k--', lw=1.0)
    right.axhline(runs[0][2]['true_half_dead_zone'], color='0.5', lw=0.8, ls='-.')
    right.set_ylabel('input u (dashed); true W/2 (dash-dot)')
    right.set_ylim(0.0, 1.05 * float(np.max(data['input'])))
    axis.set_title('ramp input from rest (paper Fig. 7); dotted: onset of motion', fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def run_ramp(runs: dict[str, RampRun], out_dir: Path, progress: bool = True) -> dict:
    """Each named ramp run, its onset analysis, one plot and ``metrics.json``."""
    out_dir = Path(out_dir)
    results, plotted = {}, []
    for name, run in runs.items():
        bag = record_ramp(run, out_dir / name, progress)
        data = load_ramp(bag)
        metrics = analyse_ramp(data, run) | {'bag': str(bag), 'plant': run.plant_parameters}
        results[name] = metrics
        plotted.append((f'crane_joint {_plant_label(run.plant_parameters)}', data, metrics))
        onset = metrics.get('onset_input_true')
        print(f'ramp {name}: motion (> {run.onset_threshold_m * 1e3:g} mm) from u = '
              + (f'{onset:.3f}' if onset is not None else 'never')
              + f' (true W/2 = {metrics["true_half_dead_zone"]:.3f}; a minimal-model joint: '
                f'{metrics["minimal_model_onset_input"]:.3f})')
    plot_ramp(plotted, out_dir / 'ramp.png')
    write_atomically(out_dir / 'metrics.json', json.dumps({'runs': results}, indent=2) + '\n')
    return results
