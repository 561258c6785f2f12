"""Offline analysis of a recorded Stewart platform run (thesis ch. 4); ROS-free.

From the bag alone: the true posture (``/stewart_ground_truth``), the sensors
(``/stewart_sensors``), the controller's in-process observer estimate and status, its desired
leg forces, and the ``pose_observer`` outputs (observer and Newton-Raphson). Samples are
matched by their stamp (lockstep: exact). Figures computed:

* estimation error of the controller's observer against the truth, and the time after which
  ``|x error|`` and ``|z error|`` stay below 1 mm (the thesis: 0.1 m -> about 0 in about
  0.1 s, Fig. 4.6);
* tracking error (truth - reference) per axis after the transient, against the thesis'
  4 mm (x), 5 mm (y), 0.03 rad (roll, pitch), 0.01 rad (yaw), z -> 0 (Fig. 4.5);
* observer vs Newton-Raphson: error of each against the truth, their difference, the count
  of NR failures (``valid = false``) and of invalid observer estimates;
* compute time per step of the observer and of Newton-Raphson, *re-measured here* on the
  recorded sensor stream with the same cores (a node's own timing would include DDS and the
  load of whatever else runs on the machine).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from hydraulic_common.core.topics import STEWART_SENSORS, VALVE_COMMAND, node_topic, recorded
from hydraulic_recording.bag import BagError, read_messages, require_finite

__all__ = ['AXES', 'THESIS_TRACKING_LIMITS', 'analyse_stewart_run', 'load_stewart_run',
           'time_estimators', 'TOPICS', 'TOPIC_TYPES']

AXES = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
#: Fig. 4.5 steady tracking errors (z: "converges to zero"; no band printed) [m, rad].
THESIS_TRACKING_LIMITS = {'x': 0.004, 'y': 0.005, 'z': None, 'roll': 0.03, 'pitch': 0.03,
                          'yaw': 0.01}

TOPICS = {
    'sensors': recorded(STEWART_SENSORS),
    'truth': '/stewart_ground_truth',
    'command': recorded(VALVE_COMMAND),
    'status': node_topic('stewart_controller', 'status'),
    'estimate': node_topic('stewart_controller', 'estimate'),
    'desired_force': node_topic('stewart_controller', 'desired_force'),
    'observer': '/platform_pose_estimate',
    'newton_raphson': '/platform_pose_newton_raphson',
}
_POSE = 'hydraulic_interfaces/msg/PlatformPoseEstimate'
TOPIC_TYPES = {
    'sensors': 'hydraulic_interfaces/msg/StewartSensors', 'truth': _POSE,
    'command': 'hydraulic_interfaces/msg/ValveCommand',
    'status': 'hydraulic_interfaces/msg/ControllerStatus', 'estimate': _POSE,
    'desired_force': 'hydraulic_interfaces/msg/Reference', 'observer': _POSE,
    'newton_raphson': _POSE,
}


def _stamp_ns(message) -> int:
    return message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec


_NOT_A_CYCLE = ('waiting_for_sensor', 'stale_sensor')


def _by_stamp(messages) -> dict[int, object]:
    out = {}
    for _t, message in messages:
        out.setdefault(_stamp_ns(message), message)   # sample 0 may be repeated at start-up
    return out


def load_stewart_run(bag_path: Path, with_pose_observer: bool = True) -> dict[str, np.ndarray]:
    """Arrays per sample (aligned on the sensor stamps); NaN where a topic has no sample."""
    wanted = ['sensors', 'truth', 'command', 'status', 'estimate', 'desired_force']
    if with_pose_observer:
        wanted += ['observer', 'newton_raphson']
    raw = read_messages(bag_path, {TOPICS[key]: TOPIC_TYPES[key] for key in wanted})
    # A controller's status without a cycle (waiting_for_sensor, stale_sensor) answers no
    # sample, even where its stamp equals one.
    raw[TOPICS['status']] = [(t, m) for t, m in raw[TOPICS['status']]
                             if m.state not in _NOT_A_CYCLE]
    indexed = {key: _by_stamp(raw[TOPICS[key]]) for key in wanted}
    stamps = sorted(indexed['sensors'])
    sensors = [indexed['sensors'][s] for s in stamps]
    commands = {}
    for _t, command in raw[TOPICS['command']]:
        commands.setdefault(command.sensor_sequence, command)

    def column(key, attribute, width=6):
        rows = []
        for stamp in stamps:
            message = indexed[key].get(stamp)
            value = getattr(message, attribute, None) if message is not None else None
            rows.append(np.array(value, float) if value is not None and len(value) == width
                        else np.full(width, np.nan))
        return np.array(rows)

    def flag(key, attribute):
        return np.array([bool(getattr(indexed[key][s], attribute)) if s in indexed[key]
                         else False for s in stamps])

    def scalar(key, attribute):
        return np.array([float(getattr(indexed[key][s], attribute)) if s in indexed[key]
                         else np.nan for s in stamps])

    def legs(attribute):
        rows = [getattr(s, attribute) for s in sensors]
        if any(len(row) != 6 for row in rows):
            raise BagError(f'{bag_path}: a {TOPICS["sensors"]} message has a {attribute} of '
                           f'other than 6 entries')
        return require_finite(bag_path, f'{TOPICS["sensors"]}.{attribute}', rows)

    run = {
        'time_s': np.array(stamps, dtype=float) * 1e-9,
        'sequence': np.array([s.sequence for s in sensors], dtype=np.int64),
        'leg_length_m': legs('leg_length'),
        'actuator_force_n': legs('actuator_force'),
        'valve_current_a': legs('valve_current'),
        'posture_true': column('truth', 'posture'),
        'posture_estimate': column('estimate', 'posture'),
        'estimate_valid': flag('estimate', 'valid'),
        'reference': column('status', 'reference'),
        'desired_force_n': column('desired_force', 'value'),
        'state': np.array([indexed['status'][s].state if s in indexed['status'] else ''
                           for s in stamps]),
        'answered': np.array([s.sequence in commands for s in sensors]),
    }
    if with_pose_observer:
        run.update({
            'posture_observer': column('observer', 'posture'),
            'observer_valid': flag('observer', 'valid'),
            'posture_newton_raphson': column('newton_raphson', 'posture'),
            'newton_raphson_valid': flag('newton_raphson', 'valid'),
            'newton_raphson_present': np.array([s in indexed['newton_raphson'] for s in stamps]),
            'observer_present': np.array([s in indexed['observer'] for s in stamps]),
            'newton_raphson_iterations': scalar('newton_raphson', 'iterations'),
        })
    return run


def _settle_time(t: np.ndarray, error: np.ndarray, threshold: float) -> float | None:
    """First time after which ``|error|`` stays below ``threshold`` (None: never)."""
    above = np.nonzero(~(np.abs(error) < threshold))[0]
    if not above.size:
        return float(t[0])
    if above[-1] + 1 >= len(t):
        return None
    return float(t[above[-1] + 1])


def analyse_stewart_run(run: dict[str, np.ndarray], transient_s: float = 2.0) -> dict:
    """The figures listed in the module docstring; ``transient_s``: tracking window start."""
    t = run['time_s']
    truth = run['posture_true']
    estimate_error = run['posture_estimate'] - truth
    result: dict = {
        'samples': int(len(t)),
        'missing_samples': int(run['sequence'][-1] + 1 - len(t)) if len(t) else 0,
        'unanswered_samples': int(np.count_nonzero(~run['answered'][:-1])),
        'duration_s': float(t[-1] - t[0]) if len(t) else 0.0,
    }
    initial = np.abs(estimate_error[0]).tolist()
    settle = {axis: _settle_time(t, estimate_error[:, i], 1e-3) for i, axis in
              enumerate(AXES[:3])}
    running = np.nonzero(run['state'] == 'running')[0]
    result['estimation'] = {
        'initial_error': dict(zip(AXES, initial)),
        'below_1mm_from_s': settle,
        'below_1mm_xz_from_s': (max(settle['x'], settle['z'])
                                if settle['x'] is not None and settle['z'] is not None
                                else None),
        'max_abs_error_after_0_2_s': dict(zip(AXES, np.nanmax(
            np.abs(estimate_error[t >= 0.2]), axis=0).tolist())) if np.any(t >= 0.2) else {},
        'control_started_at_s': float(t[running[0]]) if running.size else None,
    }
    tracking = truth - run['reference']
    window = t >= transient_s
    if np.any(window) and np.all(np.isfinite(tracking[window])):
        worst = np.max(np.abs(tracking[window]), axis=0)
        mean = np.mean(tracking[window], axis=0)
        result['tracking'] = {
            'window_s': [float(transient_s), float(t[-1])],
            'max_abs_error': dict(zip(AXES, worst.tolist())),
            'mean_error': dict(zip(AXES, mean.tolist())),
            'thesis_limit': THESIS_TRACKING_LIMITS,
            'within_thesis': {axis: (bool(worst[i] <= THESIS_TRACKING_LIMITS[axis])
                                     if THESIS_TRACKING_LIMITS[axis] is not None else None)
                              for i, axis in enumerate(AXES)},
        }
        leg = 0
        force_error = run['actuator_force_n'][window, leg] - run['desired_force_n'][window, leg]
        result['force_tracking_leg_1'] = {
            'rms_error_n': float(np.sqrt(np.mean(force_error ** 2))),
            'max_abs_error_n': float(np.max(np.abs(force_error))),
            'desired_range_n': [float(np.min(run['desired_force_n'][window, leg])),
                                float(np.max(run['desired_force_n'][window, leg]))],
        }
    if 'posture_newton_raphson' in run:
        nr_valid = run['newton_raphson_valid']
        observer_valid = run['observer_valid']
        nr_error = run['posture_newton_raphson'] - truth
        observer_error = run['posture_observer'] - truth
        settled = t >= 0.2
        both = settled & nr_valid
        present = run['newton_raphson_present'] & run['observer_present']
        result['observer_vs_newton_raphson'] = {
            'samples_missing': int(np.count_nonzero(~present)),
            'newton_raphson_failures': int(np.count_nonzero(~nr_valid & present)),
            'newton_raphson_mean_iterations': float(np.nanmean(
                run['newton_raphson_iterations'])),
            'observer_invalid_samples': int(np.count_nonzero(~observer_valid & present)),
            'observer_invalid_after_0_2_s': int(np.count_nonzero(
                (~observer_valid & present)[settled])),
            'observer_max_abs_error_after_0_2_s': dict(zip(AXES, np.nanmax(
                np.abs(observer_error[settled]), axis=0).tolist())),
            'newton_raphson_max_abs_error': dict(zip(AXES, np.nanmax(
                np.abs(nr_error[nr_valid]), axis=0).tolist())) if nr_valid.any() else {},
            'max_abs_difference_after_0_2_s': dict(zip(AXES, np.nanmax(np.abs(
                run['posture_observer'][both] - run['posture_newton_raphson'][both]),
                axis=0).tolist())) if both.any() else {},
        }
    return result


def time_estimators(run: dict[str, np.ndarray], samples: int = 500) -> dict:
    """Compute time per step [us] of the observer (Heun) and of Newton-Raphson (warm start),
    re-run on the first ``samples`` recorded sensor samples; the best of three passes (the
    least disturbed by whatever else runs on the machine)."""
    from hydraulic_models.stewart.geometry import StewartGeometry
    from hydraulic_models.stewart.kinematics import forward_kinematics
    from stewart_observer.core.observer import ObserverConfig, PoseObserver

    geometry = StewartGeometry()
    lengths = run['leg_length_m'][:samples]
    forces = run['actuator_force_n'][:samples]
    dt = float(np.median(np.diff(run['time_s'][:samples + 1])))
    observer_runs, nr_runs, iterations = [], [], []
    for _ in range(3):
        observer = PoseObserver(ObserverConfig(), geometry.home_posture)
        started = time.perf_counter()
        for y, tau in zip(lengths, forces):
            observer.step(y, tau, dt)
        observer_runs.append((time.perf_counter() - started) / len(lengths))
        guess = geometry.home_posture
        started = time.perf_counter()
        for y in lengths:
            result = forward_kinematics(geometry, y, guess, tolerance_m=1e-10,
                                        max_iterations=10)
            iterations.append(result.iterations)
            if result.success:
                guess = result.posture
        nr_runs.append((time.perf_counter() - started) / len(lengths))
    return {'observer_us_per_step': float(np.min(observer_runs) * 1e6),
            'newton_raphson_us_per_step': float(np.min(nr_runs) * 1e6),
            'newton_raphson_mean_iterations': float(np.mean(iterations)),
            'samples_timed': int(len(lengths))}


def report(metrics: dict) -> str:
    lines = [f'{metrics["samples"]} samples, {metrics["missing_samples"]} missing, '
             f'{metrics["unanswered_samples"]} unanswered']
    estimation = metrics['estimation']
    settle = estimation['below_1mm_xz_from_s']
    started = estimation['control_started_at_s']
    lines.append(f'  estimation: initial |x|, |z| error {estimation["initial_error"]["x"]:.3f}, '
                 f'{estimation["initial_error"]["z"]:.3f} m; below 1 mm (x and z) from '
                 + ('never' if settle is None else f'{settle:.3f} s') + ' (thesis: about 0.1 s);'
                 ' control started at '
                 + ('never' if started is None else f'{started:.3f} s'))
    if 'tracking' in metrics:
        tracking = metrics['tracking']
        parts = []
        for axis in AXES:
            limit = THESIS_TRACKING_LIMITS[axis]
            unit = 'mm' if axis in ('x', 'y', 'z') else 'mrad'
            value = tracking['max_abs_error'][axis] * 1e3
            parts.append(f'{axis} {value:.2f} {unit}' + (
                f' (thesis {limit * 1e3:g})' if limit is not None else ' (thesis -> 0)'))
        lines.append(f'  tracking max |error| from {tracking["window_s"][0]:g} s: '
                     + ', '.join(parts))
    if 'force_tracking_leg_1' in metrics:
        force = metrics['force_tracking_leg_1']
        lines.append(f'  leg 1 force: rms error {force["rms_error_n"]:.1f} N over desired range '
                     f'{force["desired_range_n"][0]:.0f}..{force["desired_range_n"][1]:.0f} N')
    if 'observer_vs_newton_raphson' in metrics:
        comparison = metrics['observer_vs_newton_raphson']
        lines.append(
            f'  observer vs Newton-Raphson ({comparison["samples_missing"]} samples missing): '
            f'NR failures {comparison["newton_raphson_failures"]}'
            f', NR mean iterations {comparison["newton_raphson_mean_iterations"]:.2f}, observer'
            f' invalid after 0.2 s {comparison["observer_invalid_after_0_2_s"]}; max |pitch| '
            f'error observer {comparison["observer_max_abs_error_after_0_2_s"]["pitch"]:.2e}, '
            f'NR {comparison["newton_raphson_max_abs_error"].get("pitch", float("nan")):.2e} '
            f'rad; max |difference| pitch '
            f'{comparison["max_abs_difference_after_0_2_s"].get("pitch", float("nan")):.2e} rad')
    if 'timing' in metrics:
        timing = metrics['timing']
        lines.append(f'  compute time per step: observer {timing["observer_us_per_step"]:.0f} us'
                     f', Newton-Raphson {timing["newton_raphson_us_per_step"]:.0f} us '
                     f'({timing["newton_raphson_mean_iterations"]:.2f} iterations)')
    return '\n'.join(lines)
