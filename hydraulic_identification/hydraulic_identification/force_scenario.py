"""``force_scenario``: a Conrad & Jensen force-control experiment through the ROS graph.

Starts ``bag_recorder``, ``force_controller`` and ``plant_sim`` (model ``force_actuator``,
lockstep) as separate processes, as ``ros2 run`` would; the plant holds its first step until
the recorder and the controller are subscribed. The run is the paper's experiment: a step of
the force reference at t = 0 (the rod at rest), then from ``step_duration_s`` on the rod
position disturbance v(t) = amplitude sin(2 pi f t). When the plant has simulated the whole
duration it exits; the controller and recorder are stopped with SIGINT and must exit with 0.

The figures are then computed offline from the bag alone: step overshoot and settling time,
and the amplitude of the force the disturbance causes, in % of the set point - the paper's
Table (strategy 1, force feedback: about 130 %). Output: ``metrics.json``, ``force_run.png``,
the bag and one log per node, all under ``--out``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from hydraulic_common.launch_free import GraphProbe, ProcessGroup, ProgressBar, ros_args
from hydraulic_identification.core.force_run_analysis import (COMMAND_TOPIC, STATE_TOPIC,
                                                               analyse_force_run,
                                                               load_force_run, report)

__all__ = ['ForceScenario', 'ForceRun', 'run_force_scenario', 'load_force_run',
           'analyse_force_run', 'plot_force_run', 'main']

STATUS_TOPIC = '/force_controller/status'
PLANT_STATUS_TOPIC = '/plant_status'


@dataclass(frozen=True)
class ForceScenario:
    reference_force_n: float = 500.0         # force step at t = 0 [N]
    step_duration_s: float = 1.0             # step response window before the disturbance [s]
    disturbance_periods: int = 3             # periods of disturbance simulated [1]
    disturbance_amplitude_m: float = 0.03    # [m]
    disturbance_frequency_hz: float = 1.0    # [Hz]
    lockstep_command_delay_s: float = 0.001  # controller answer delay in lockstep [s]
    sample_rate_hz: float = 1000.0           # plant sample rate [Hz]
    controller_parameters: dict = field(default_factory=dict)  # extra force_controller params
    plant_parameters: dict = field(default_factory=dict)       # extra plant_sim params

    def __post_init__(self) -> None:
        if self.disturbance_periods < 0 or self.step_duration_s <= 0.0:
            raise ValueError('step_duration_s must be > 0 and disturbance_periods >= 0')
        if self.disturbance_periods and not self.disturbance_frequency_hz > 0.0:
            raise ValueError('disturbance_frequency_hz must be > 0 with a disturbance')

    @property
    def duration_s(self) -> float:
        if not self.disturbance_periods:
            return self.step_duration_s
        return self.step_duration_s + self.disturbance_periods / self.disturbance_frequency_hz

    @property
    def strategy(self) -> str:
        return str(self.controller_parameters.get('strategy', 'force_feedback'))


@dataclass
class ForceRun:
    """What one run left behind."""

    out_dir: Path
    bag_path: Path
    exit_codes: dict[str, int]
    wall_time_s: float


def run_force_scenario(scenario: ForceScenario, out_dir: Path, progress: bool = True,
                       during_run: Callable[[GraphProbe, float], None] | None = None,
                       connect_timeout_s: float = 60.0) -> ForceRun:
    """Run the scenario through the ROS graph; ``during_run(probe, sim_time_s)`` is polled."""
    out_dir = Path(out_dir)
    bag_path = out_dir / 'bag'
    if bag_path.exists():
        shutil.rmtree(bag_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    probe = GraphProbe()
    try:
        with ProcessGroup(out_dir / 'logs') as group:
            group.start('bag_recorder', 'hydraulic_identification', 'bag_recorder', ros_args({
                'topics': [STATE_TOPIC, COMMAND_TOPIC, STATUS_TOPIC, PLANT_STATUS_TOPIC],
                'output_path': str(bag_path), 'use_sim_time': True}))
            group.start('force_controller', 'hydraulic_controllers', 'force_controller',
                        ros_args({'reference_force_n': scenario.reference_force_n,
                                  'use_sim_time': True, **scenario.controller_parameters}))
            plant = group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim', ros_args({
                'model': 'force_actuator', 'mode': 'lockstep',
                'duration_s': scenario.duration_s,
                'lockstep_command_delay_s': scenario.lockstep_command_delay_s,
                'sample_rate_hz': scenario.sample_rate_hz,
                'lockstep_wait_for_subscribers': 2,
                'start_paused': True,
                'disturbance_enabled': scenario.disturbance_periods > 0,
                'disturbance_amplitude_m': scenario.disturbance_amplitude_m,
                'disturbance_frequency_hz': scenario.disturbance_frequency_hz or 1.0,
                'disturbance_start_s': scenario.step_duration_s,
                **scenario.plant_parameters}))
            # The plant holds before its first step until the recorder is subscribed to, and
            # matched on, every topic; then nothing of the run can be missed.
            probe.wait_until(probe.latched_flag('/bag_recorder/ready'), connect_timeout_s,
                             'the recorder to be ready', group)
            probe.call_trigger('/plant_sim/start', connect_timeout_s)
            bar = ProgressBar(scenario.duration_s, 'simulating') if progress else None

            def poll() -> None:
                probe.spin_for(0.05)
                if bar is not None:
                    bar.show(probe.clock_s)
                if during_run is not None:
                    during_run(probe, probe.clock_s)

            # Lockstep runs at whatever speed the loop manages; allow a slow machine 60x.
            group.wait(plant, 60.0 * scenario.duration_s + 60.0, poll)
            if bar is not None:
                bar.show(scenario.duration_s)
                bar.close()
            exit_codes = group.stop_all()
    finally:
        probe.close()
    bad = {name: code for name, code in exit_codes.items() if code != 0}
    if bad:
        raise RuntimeError(f'nodes exited with errors {bad}; logs in {out_dir / "logs"}')
    return ForceRun(out_dir, bag_path, exit_codes, time.monotonic() - started)


def plot_force_run(run: dict[str, np.ndarray], metrics: dict, scenario: ForceScenario,
                   path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t = run['time_s']
    figure, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    axes[0].plot(t, run['force_n'], label='measured force F')
    axes[0].axhline(scenario.reference_force_n, color='k', ls='--', lw=0.8, label='reference')
    axes[0].set_ylabel('force [N]')
    title = f'Conrad & Jensen, strategy "{scenario.strategy}" (lockstep 1 kHz, ' \
            f'delay {scenario.lockstep_command_delay_s * 1e3:g} ms)'
    disturbance = metrics.get('disturbance')
    if disturbance:
        paper = disturbance['paper_amplitude_pct_of_reference']
        title += f'\ndisturbance-induced amplitude {disturbance["amplitude_pct_of_reference"]:.1f}'\
                 f' % of {scenario.reference_force_n:g} N' + \
                 (f' (paper: about {paper:g} %)' if paper else '')
    axes[0].set_title(title, fontsize=10)
    axes[0].legend(loc='lower right', fontsize=8)
    axes[1].plot(t, run['valve_current_a'] * 1e3, color='tab:orange')
    axes[1].set_ylabel('valve current [mA]')
    axes[2].plot(t, run['position_m'] * 1e3, color='tab:green')
    axes[2].set_ylabel('rod position v [mm]')
    axes[2].set_xlabel('simulated time [s]')
    for axis in axes:
        axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, default=Path('out/force_scenario'),
                        help='output directory (bag, logs, metrics.json, force_run.png)')
    parser.add_argument('--reference', type=float, default=500.0, help='force step [N]')
    parser.add_argument('--periods', type=int, default=3, help='disturbance periods')
    parser.add_argument('--delay', type=float, default=0.001,
                        help='lockstep command delay [s]')
    parser.add_argument('--gain', type=float, default=None,
                        help='proportional gain [A/N] (default: the controller default)')
    parser.add_argument('--no-progress', action='store_true')
    args = parser.parse_args(argv)
    controller = {} if args.gain is None else {'proportional_gain_a_per_n': args.gain}
    try:
        scenario = ForceScenario(reference_force_n=args.reference,
                                 disturbance_periods=args.periods,
                                 lockstep_command_delay_s=args.delay,
                                 controller_parameters=controller)
    except ValueError as error:
        parser.error(str(error))
    run = run_force_scenario(scenario, args.out, progress=not args.no_progress)
    data = load_force_run(run.bag_path)
    metrics = analyse_force_run(data, scenario)
    metrics['wall_time_s'] = run.wall_time_s
    (args.out / 'metrics.json').write_text(json.dumps(metrics, indent=2) + '\n')
    plot_force_run(data, metrics, scenario, args.out / 'force_run.png')
    print(report(metrics))
    print(f'wrote {args.out / "metrics.json"}, {args.out / "force_run.png"}, bag {run.bag_path} '
          f'({run.wall_time_s:.1f} s wall time)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
