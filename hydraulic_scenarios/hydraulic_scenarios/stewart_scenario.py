"""``stewart_scenario``: the thesis' Stewart platform runs through the ROS graph, analysed offline.

Starts ``bag_recorder``, ``pose_observer`` (observer + Newton-Raphson), ``stewart_controller``
and ``plant_sim`` (model ``stewart_platform``, lockstep, 1 kHz) as separate processes, as
``ros2 run`` would. Two experiments (``--experiment``):

* ``tracking`` - Table 4.2 tracking from q(0) = [0, 0, 0.55, 0, 0, 0] with the observers
  started 0.1 m off in x and z (thesis section 4.3, Figs. 4.5, 4.6);
* ``pitch`` - up 0.1 m, then a 0.0873 rad, 2 rad/s pitch oscillation: observer vs
  Newton-Raphson (section 4.4.1, Fig. 4.8), with LVDT and force noise by default.

Plant (``--plant``): ``mismatch`` (default, the headline) differs from the model the observer
and the controller use by the amounts of :data:`PLANT_MISMATCH` (mass +20 %, inertia +20 %,
valve gain -10 %, joint positions moved by 2.5-5.3 mm), with noise on every sensor (LVDT 10 um,
force 10 N, pressures 10 kPa); ``matched`` is the model itself (the labelled variant).
Gains (``--gains``): ``oil_column`` (default) by the stated rule of
:func:`hydraulic_controllers.core.stewart_backstepping.oil_column_gains` at the Table 4.2
working posture (force loop at the slowest oil-column mode, posture loop a factor 3 below, a
triple pole with integral action); ``thesis_law`` the same rule without integral action (the
thesis' (4.14), gravity by the model's ``G`` alone); ``default`` the controller's defaults.

The figures are computed from the bag alone (:mod:`.core.stewart_run_analysis`); output under
``--out``: ``metrics.json``, ``tracking_errors.png``, ``estimation_errors.png``,
``leg_force.png``, ``observer_vs_newton_raphson.png``, the bag and one log per node.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_common.core.cli import (ArgumentParser, non_negative_float, output_directory,
                                       positive_float)
from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_controllers.core.stewart_backstepping import (default_integral_limit,
                                                             oil_column_gains)
from hydraulic_models.stewart.geometry import StewartGeometry
from hydraulic_models.stewart.hydraulics import StewartActuatorParameters
from stewart_observer.core.observer import ObserverConfig
from hydraulic_scenarios.graph_probe import GraphProbe
from hydraulic_scenarios.node_spec import NodeSpec, add_layout_option, apply_layout_option
from hydraulic_scenarios.processes import ProcessGroup, WaitTimeout, interruptible
from hydraulic_scenarios.scenario_runner import RunHooks, ScenarioRun, ScenarioSpec, run_scenario
from hydraulic_recording.bag import reports_bag_errors
from hydraulic_scenarios.core.stewart_run_analysis import (AXES, TOPICS, analyse_stewart_run,
                                                           load_stewart_run, report,
                                                           time_estimators)

__all__ = ['GAINS', 'PLANTS', 'PLANT_MISMATCH', 'HEADLINE_NOISE', 'rule_gains',
           'StewartScenario', 'run_stewart_scenario', 'plot_stewart_run', 'main']

EXPERIMENTS = ('tracking', 'pitch')
PLANTS = ('mismatch', 'matched')
GAINS = ('oil_column', 'thesis_law', 'default')

_MODEL = StewartGeometry()
_MODEL_ACTUATOR = StewartActuatorParameters()
#: The headline plant's departures from the observer's and controller's model, as plant_sim
#: parameters. Mass and inertia +20 % (an unknown payload); every valve's gain ka -10 % (an
#: amplifier / spool tolerance); platform joint circle +1 % (+2.5 mm; the base radius follows
#: so that the legs stay l0 long at home, +3.6 mm) and the base joints of a pair 0.5 deg
#: further apart: each base joint moved 5.3 mm, each platform joint 2.5 mm (a calibration
#: error of a few mm).
PLANT_MISMATCH = {
    'stewart_platform_mass_kg': 1.2 * _MODEL.mass_kg,
    'stewart_platform_inertia_kg_m2': [1.2 * value for value in _MODEL.inertia_kg_m2],
    'stewart_servo_gain_m_per_a': 0.9 * _MODEL_ACTUATOR.servo_gain_m_per_a,
    'stewart_platform_radius_m': 1.01 * _MODEL.platform_radius_m,
    'stewart_base_half_angle_rad': _MODEL.base_half_angle_rad + math.radians(0.5),
}
#: Sensor noise (standard deviations) of the headline runs: LVDT, force, chamber pressures.
HEADLINE_NOISE = {'leg_length_noise_m': 1e-5, 'force_noise_n': 10.0, 'pressure_noise_pa': 1e4}
#: The posture the gain rule is evaluated at: Table 4.2's centre (the slowest oil column of
#: both experiments, legs longest).
GAIN_RULE_POSTURE = (0.0, 0.0, 0.85, 0.0, 0.0, 0.0)
GAIN_RULE_RATIO = 3.0


def rule_gains(integral: bool = True) -> tuple[dict, dict]:
    """stewart_controller parameters of the stated gain rule, and what it was computed from."""
    gains = oil_column_gains(_MODEL, _MODEL_ACTUATOR, GAIN_RULE_POSTURE, GAIN_RULE_RATIO,
                             integral=integral)
    parameters = {'kp': list(gains.kp), 'kd': list(gains.kd), 'lam': list(gains.lam),
                  'ki': list(gains.ki), 'k_tau': gains.k_tau,
                  'integral_limit': list(default_integral_limit(_MODEL))}
    return parameters, {'posture': list(GAIN_RULE_POSTURE), 'ratio': GAIN_RULE_RATIO,
                        'oil_column_rad_s': gains.oil_column_rad_s,
                        'omega_rad_s': gains.omega_rad_s, 'integral': integral}


@dataclass(frozen=True)
class StewartScenario:
    experiment: str = 'tracking'
    duration_s: float = 4.0
    initial_estimate_error: tuple = (0.1, 0.0, 0.1, 0.0, 0.0, 0.0)   # x y z roll pitch yaw
    leg_length_noise_m: float = 0.0
    force_noise_n: float = 0.0
    pressure_noise_pa: float = 0.0
    lockstep_command_delay_s: float = 0.001
    controller_parameters: dict = field(default_factory=dict)
    plant_parameters: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.experiment not in EXPERIMENTS:
            raise ValueError(f'experiment must be one of {EXPERIMENTS}, got {self.experiment!r}')
        if not self.duration_s > 0.0:
            raise ValueError('duration_s must be > 0')
        if len(self.initial_estimate_error) != 6:
            raise ValueError('initial_estimate_error needs 6 values')

    @property
    def initial_estimate(self) -> list[float]:
        return [h + e for h, e in zip((0.0, 0.0, 0.55, 0.0, 0.0, 0.0),
                                      self.initial_estimate_error)]


#: What one run left behind (the bag, one log per node, exit codes, wall time).
StewartRun = ScenarioRun


def run_stewart_scenario(scenario: StewartScenario, out_dir: Path, progress: bool = True,
                         connect_timeout_s: float = 60.0) -> StewartRun:
    reference = 'table_4_2' if scenario.experiment == 'tracking' else 'pitch_oscillation'
    latest = {'sequence': -1, 'received': 0}
    followed = []

    def follow_newton_raphson(probe: GraphProbe) -> None:
        from hydraulic_common.qos import STREAM_SUBSCRIBER_QOS
        from hydraulic_interfaces.msg import PlatformPoseEstimate
        from rclpy.qos import DurabilityPolicy, QoSProfile

        def on_newton_raphson(message) -> None:
            latest['sequence'] = max(latest['sequence'], int(message.sensor_sequence))
            latest['received'] += 1

        # Transient local: the observer's writer keeps its history, so the answers it sent
        # before this reader was matched (a late discovery) still arrive. Volatile, they
        # would be lost, and the wait below would time out although the observer answered
        # every sample (twice in about 90 runs on 2026-12-17; the cause is unconfirmed).
        qos = QoSProfile(history=STREAM_SUBSCRIBER_QOS.history,
                         depth=STREAM_SUBSCRIBER_QOS.depth,
                         reliability=STREAM_SUBSCRIBER_QOS.reliability,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        followed.append(probe.node.create_subscription(
            PlatformPoseEstimate, TOPICS['newton_raphson'], on_newton_raphson, qos))

    def wait_for_observer(probe: GraphProbe, group: ProcessGroup) -> None:
        # pose_observer is not what the lockstep plant waits for: let it catch up (its
        # queue is deep enough to hold the whole run) before stopping everything.
        last_sample = round(scenario.duration_s * 1000.0)
        try:
            probe.wait_until(lambda: latest['sequence'] >= last_sample,
                             60.0 + 10.0 * scenario.duration_s,
                             'pose_observer to answer the last sample', group)
        except WaitTimeout as error:
            # What the probe saw tells a slow observer from a link that never formed.
            raise WaitTimeout(
                f'{error} ({latest["received"]} answers seen, the latest to sample '
                f'{latest["sequence"]} of {last_sample}; the probe matched '
                f'{followed[0].get_publisher_count()} publisher(s) of '
                f'{TOPICS["newton_raphson"]})') from None

    nodes = [
        NodeSpec('pose_observer', 'stewart_observer', 'pose_observer', {
            'initial_posture': scenario.initial_estimate, 'publish_newton_raphson': True,
            'sensor_queue_depth': 100000}),
        NodeSpec('stewart_controller', 'hydraulic_controllers', 'stewart_controller', {
            'reference_source': reference,
            'observer_initial_posture': scenario.initial_estimate,
            **scenario.controller_parameters})]
    plant = NodeSpec('plant_sim', 'hydraulic_plant_sim', 'plant_sim', {
        'model': 'stewart_platform',
        'lockstep_command_delay_s': scenario.lockstep_command_delay_s,
        'lockstep_wait_for_subscribers': 3,
        'stewart_leg_length_noise_m': scenario.leg_length_noise_m,
        'stewart_force_noise_n': scenario.force_noise_n,
        'stewart_pressure_noise_pa': scenario.pressure_noise_pa,
        **scenario.plant_parameters})
    spec = ScenarioSpec(plant, scenario.duration_s, list(TOPICS.values()) + ['/plant_status'],
                        nodes, connect_timeout_s=connect_timeout_s,
                        run_timeout_s=100.0 * scenario.duration_s + 60.0)
    return run_scenario(spec, out_dir, RunHooks(on_probe=follow_newton_raphson,
                                                after_plant=wait_for_observer),
                        progress=progress)


def plot_stewart_run(run: dict, metrics: dict, out_dir: Path) -> list[Path]:
    plt = headless_pyplot()

    t = run['time_s']
    paths = []
    figure, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    error = run['posture_true'] - run['reference']
    limits = metrics.get('tracking', {}).get('thesis_limit', {})
    for i, axis in enumerate(AXES):
        ax = axes[i % 3, i // 3]
        scale, unit = (1e3, 'mm') if i < 3 else (1.0, 'rad')
        ax.plot(t, error[:, i] * scale, lw=0.8)
        limit = limits.get(axis)
        if limit:
            ax.axhline(limit * scale, color='r', ls='--', lw=0.7)
            ax.axhline(-limit * scale, color='r', ls='--', lw=0.7, label='thesis band')
            ax.legend(fontsize=7, loc='upper right')
        ax.set_ylabel(f'{axis} error [{unit}]')
        ax.grid(True, alpha=0.3)
    axes[2, 0].set_xlabel('simulated time [s]')
    axes[2, 1].set_xlabel('simulated time [s]')
    figure.suptitle('Tracking error (true posture - reference), cf. thesis Fig. 4.5', fontsize=10)
    figure.tight_layout()
    paths.append(out_dir / 'tracking_errors.png')
    figure.savefig(paths[-1], dpi=100)
    plt.close(figure)

    figure, ax = plt.subplots(figsize=(9, 4))
    estimate_error = run['posture_estimate'] - run['posture_true']
    ax.plot(t, estimate_error[:, 0], label='x')
    ax.plot(t, estimate_error[:, 2], label='z')
    ax.axhline(1e-3, color='k', ls=':', lw=0.7)
    ax.axhline(-1e-3, color='k', ls=':', lw=0.7, label='+-1 mm')
    ax.set_xlim(0, min(0.5, t[-1]))
    ax.set_xlabel('simulated time [s]')
    ax.set_ylabel('estimation error [m]')
    settle = metrics['estimation']['below_1mm_xz_from_s']
    settle_text = 'never' if settle is None else f'{settle:.3f} s'
    ax.set_title(f'Observer estimation error, cf. thesis Fig. 4.6: below 1 mm from '
                 f'{settle_text}', fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    figure.tight_layout()
    paths.append(out_dir / 'estimation_errors.png')
    figure.savefig(paths[-1], dpi=100)
    plt.close(figure)

    figure, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, run['desired_force_n'][:, 0], label='desired tau_d (4.14)')
    ax.plot(t, run['actuator_force_n'][:, 0], label='actual F_L1', lw=0.8)
    ax.set_xlabel('simulated time [s]')
    ax.set_ylabel('leg 1 force [N]')
    ax.set_title('Desired vs actual force of actuator 1, cf. thesis Fig. 4.9(c)', fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    figure.tight_layout()
    paths.append(out_dir / 'leg_force.png')
    figure.savefig(paths[-1], dpi=100)
    plt.close(figure)

    if 'posture_newton_raphson' in run:
        figure, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        axes[0].plot(t, run['posture_true'][:, 4], 'k', lw=1.2, label='truth')
        axes[0].plot(t, run['posture_observer'][:, 4], ':', label='observer')
        nr = np.where(run['newton_raphson_valid'], run['posture_newton_raphson'][:, 4], np.nan)
        axes[0].plot(t, nr, '--', lw=0.8, label='Newton-Raphson')
        axes[0].set_ylabel('pitch [rad]')
        axes[0].legend(fontsize=8)
        axes[1].plot(t, run['posture_observer'][:, 4] - nr, label='observer - NR')
        axes[1].plot(t, run['posture_observer'][:, 4] - run['posture_true'][:, 4], lw=0.8,
                     label='observer - truth')
        axes[1].set_ylabel('pitch difference [rad]')
        axes[1].set_xlabel('simulated time [s]')
        axes[1].legend(fontsize=8)
        for ax in axes:
            ax.grid(True, alpha=0.3)
        axes[0].set_title('Observer vs Newton-Raphson forward kinematics, cf. thesis Fig. 4.8',
                          fontsize=10)
        figure.tight_layout()
        paths.append(out_dir / 'observer_vs_newton_raphson.png')
        figure.savefig(paths[-1], dpi=100)
        plt.close(figure)
    return paths


@interruptible('stewart_scenario')
@reports_bag_errors('stewart_scenario')
def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog='stewart_scenario', description=__doc__.split('\n\n')[0])
    parser.add_argument('--experiment', choices=EXPERIMENTS, default='tracking')
    parser.add_argument('--out', type=output_directory, default=None,
                        help='output directory (default out/stewart_<experiment>)')
    parser.add_argument('--duration', type=positive_float, default=None,
                        help='simulated time [s] (default 4 for tracking, 6 for pitch)')
    parser.add_argument('--plant', choices=PLANTS, default='mismatch',
                        help='mismatch: the plant differs from the model (PLANT_MISMATCH); '
                             'matched: the plant is the model (default mismatch)')
    parser.add_argument('--plant-mass', type=positive_float, default=None,
                        help='override the plant\'s mass [kg] (model: 150)')
    parser.add_argument('--plant-servo-gain', type=positive_float, default=None,
                        help='override the plant\'s valve gain ka [m/A] (model: 0.1)')
    parser.add_argument('--gains', choices=GAINS, default='oil_column',
                        help='oil_column: the stated rule with integral action; thesis_law: '
                             'the rule without it; default: the controller\'s defaults')
    parser.add_argument('--leg-noise', type=non_negative_float, default=None,
                        help='LVDT noise std [m] (default 1e-5)')
    parser.add_argument('--force-noise', type=non_negative_float, default=None,
                        help='force noise std [N] (default 10)')
    parser.add_argument('--pressure-noise', type=non_negative_float, default=None,
                        help='chamber-pressure noise std [Pa] (default 1e4)')
    parser.add_argument('--thesis-start', action='store_true',
                        help='control from the first sample on the unconverged estimate, '
                             'reference applied as a jump (start_when_converged:=false, '
                             'blend_s:=0), as the thesis\' simulation')
    parser.add_argument('--no-progress', action='store_true')
    add_layout_option(parser)
    args = parser.parse_args(argv)
    apply_layout_option(args)
    pitch = args.experiment == 'pitch'
    plant_parameters = dict(PLANT_MISMATCH) if args.plant == 'mismatch' else {}
    if args.plant_mass is not None:
        plant_parameters['stewart_platform_mass_kg'] = args.plant_mass
    if args.plant_servo_gain is not None:
        plant_parameters['stewart_servo_gain_m_per_a'] = args.plant_servo_gain
    controller_parameters, gain_rule = ({}, None) if args.gains == 'default' else rule_gains(
        integral=args.gains == 'oil_column')
    if args.thesis_start:
        controller_parameters.update({'start_when_converged': False, 'blend_s': 0.0})

    def noise(value, key):
        return value if value is not None else HEADLINE_NOISE[key]

    scenario = StewartScenario(
        experiment=args.experiment,
        duration_s=args.duration or (6.0 if pitch else 4.0),
        initial_estimate_error=(0.0,) * 6 if pitch else (0.1, 0.0, 0.1, 0.0, 0.0, 0.0),
        leg_length_noise_m=noise(args.leg_noise, 'leg_length_noise_m'),
        force_noise_n=noise(args.force_noise, 'force_noise_n'),
        pressure_noise_pa=noise(args.pressure_noise, 'pressure_noise_pa'),
        controller_parameters=controller_parameters, plant_parameters=plant_parameters)
    out = args.out or Path(f'out/stewart_{args.experiment}')
    run_info = run_stewart_scenario(scenario, out, progress=not args.no_progress)
    data = load_stewart_run(run_info.bag_path)
    metrics = analyse_stewart_run(data, transient_s=2.0 if not pitch else 1.0)
    metrics['timing'] = time_estimators(data)
    metrics['scenario'] = asdict(scenario)
    metrics['conditions'] = {'plant': args.plant, 'gains': args.gains, 'gain_rule': gain_rule,
                             'model': {'mass_kg': _MODEL.mass_kg,
                                       'inertia_kg_m2': list(_MODEL.inertia_kg_m2),
                                       'servo_gain_m_per_a': _MODEL_ACTUATOR.servo_gain_m_per_a,
                                       'platform_radius_m': _MODEL.platform_radius_m,
                                       'base_half_angle_rad': _MODEL.base_half_angle_rad,
                                       'gravity_m_s2': _MODEL.gravity_m_s2},
                             'observer_eigenvalues_per_s': list(
                                 ObserverConfig().eigenvalues_per_s)}
    metrics['wall_time_s'] = run_info.wall_time_s
    write_atomically(out / 'metrics.json', json.dumps(metrics, indent=2) + '\n')
    paths = plot_stewart_run(data, metrics, out)
    print(report(metrics))
    print(f'wrote {out / "metrics.json"}, {", ".join(p.name for p in paths)}, bag '
          f'{run_info.bag_path} ({run_info.wall_time_s:.1f} s wall time)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
