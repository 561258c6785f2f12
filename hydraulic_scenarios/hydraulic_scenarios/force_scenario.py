"""``force_scenario``: the Conrad & Jensen force-control experiments through the ROS graph.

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

``--strategy`` picks the strategies to run (default: all five, as ``make demo`` does); for the
strategies with a co-state, a further short run pushes the rod in at constant speed (a constant
load offset) and measures the static error. The table printed at the end puts each figure
beside the paper's and beside the continuous-time theory of the linear model.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from hydraulic_common.core.topics import PLANT_STATUS, node_topic, recorded
from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_common.core.cli import (ArgumentParser, finite_float, non_negative_float,
                                       output_directory, positive_int)
from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_scenarios.graph_probe import GraphProbe
from hydraulic_scenarios.node_spec import NodeSpec, add_layout_option, apply_layout_option
from hydraulic_scenarios.scenario_runner import RunHooks, ScenarioRun, ScenarioSpec, run_scenario
from hydraulic_recording.bag import reports_bag_errors
from hydraulic_scenarios.core.force_run_analysis import (COMMAND_TOPIC, PAPER_DISTURBANCE_PCT,
                                                         PAPER_SETTLING_S, STATE_TOPIC,
                                                         analyse_force_run, load_force_run, report)
from hydraulic_scenarios.processes import interruptible

__all__ = ['ForceScenario', 'ForceRun', 'node_parameters', 'run_force_scenario',
           'load_force_run', 'analyse_force_run', 'plot_force_run', 'static_offset_scenario',
           'static_offset_error_n', 'static_offset_error', 'main']

STATUS_TOPIC = node_topic('force_controller', 'status')
PLANT_STATUS_TOPIC = recorded(PLANT_STATUS)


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

    def with_strategy(self, strategy: str) -> 'ForceScenario':
        return replace(self, controller_parameters={**self.controller_parameters,
                                                    'strategy': strategy})


#: What one run left behind (the bag, one log per node, exit codes, wall time).
ForceRun = ScenarioRun


def node_parameters(scenario: ForceScenario) -> tuple[dict, dict]:
    """The parameters ``plant_sim`` and ``force_controller`` start with for ``scenario``
    (tests/conrad_jensen_reference_runs.py runs the same loop in-process from them)."""
    controller = {
        'reference_force_n': scenario.reference_force_n,
        'command_delay_s': scenario.lockstep_command_delay_s,
        'sample_rate_hz': scenario.sample_rate_hz, **scenario.controller_parameters}
    plant = {
        'model': 'force_actuator',
        'lockstep_command_delay_s': scenario.lockstep_command_delay_s,
        'sample_rate_hz': scenario.sample_rate_hz,
        'lockstep_wait_for_subscribers': 2,          # the recorder and the controller
        'disturbance_enabled': scenario.disturbance_periods > 0,
        'disturbance_amplitude_m': scenario.disturbance_amplitude_m,
        'disturbance_frequency_hz': scenario.disturbance_frequency_hz or 1.0,
        'disturbance_start_s': scenario.step_duration_s,
        **scenario.plant_parameters}
    return plant, controller


def run_force_scenario(scenario: ForceScenario, out_dir: Path, progress: bool = True,
                       during_run: Callable[[GraphProbe, float], None] | None = None,
                       connect_timeout_s: float = 60.0,
                       before_start: Callable[[GraphProbe], None] | None = None,
                       extra_nodes: Sequence[NodeSpec] = (), mode: str = 'lockstep',
                       composed: bool | None = None) -> ForceRun:
    """Run the scenario through the ROS graph (``mode``, ``composed``: see
    :class:`~hydraulic_scenarios.scenario_runner.ScenarioSpec`; in ``realtime`` the
    samples' stamps are wall-clock time, their simulated time is sequence / sample rate).

    ``before_start(probe)`` runs once everything is connected and before the plant's first
    step (e.g. to discover a service: that takes seconds of wall time, during which a running
    lockstep loop would simulate on); ``during_run(probe, sim_time_s)`` is polled while it runs.
    ``extra_nodes`` start after the controller (e.g. an ``identifier`` that pushes into it).
    """
    plant_parameters, controller_parameters = node_parameters(scenario)
    controller = NodeSpec('force_controller', 'hydraulic_controllers', 'force_controller',
                          controller_parameters)
    plant = NodeSpec('plant_sim', 'hydraulic_plant_sim', 'plant_sim', plant_parameters)
    spec = ScenarioSpec(plant, scenario.duration_s,
                        [STATE_TOPIC, COMMAND_TOPIC, STATUS_TOPIC, PLANT_STATUS_TOPIC],
                        [controller, *extra_nodes], mode=mode, composed=composed,
                        connect_timeout_s=connect_timeout_s)
    return run_scenario(spec, out_dir, RunHooks(before_start=before_start, during_run=during_run),
                        progress=progress)


def plot_force_run(run: dict[str, np.ndarray], metrics: dict, scenario: ForceScenario,
                   path: Path) -> None:
    plt = headless_pyplot()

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


def static_offset_scenario(scenario: ForceScenario,
                           ramp_velocity_m_s: float = 0.01) -> ForceScenario:
    """The run of :func:`static_offset_error`: the step settles for 0.3 s, then the rod moves
    at ``ramp_velocity_m_s`` for 0.5 s."""
    return replace(scenario, step_duration_s=0.8, disturbance_periods=0,
                   plant_parameters={**scenario.plant_parameters,
                                     'disturbance_enabled': True,
                                     'disturbance_amplitude_m': 0.0,
                                     'disturbance_ramp_velocity_m_s': ramp_velocity_m_s,
                                     'disturbance_start_s': 0.3})


def static_offset_error_n(run: dict[str, np.ndarray], scenario: ForceScenario) -> float:
    """The reference minus the mean force over the last 0.1 s of a
    :func:`static_offset_scenario` run."""
    tail = run['time_s'] >= 0.7
    return float(scenario.reference_force_n - np.mean(run['force_n'][tail]))


def static_offset_error(scenario: ForceScenario, out_dir: Path,
                        ramp_velocity_m_s: float = 0.01) -> float:
    """Static error [N] while the rod is pushed in at constant speed (a constant load offset):
    :func:`static_offset_scenario` through the graph, :func:`static_offset_error_n`."""
    offset = static_offset_scenario(scenario, ramp_velocity_m_s)
    run = run_force_scenario(offset, out_dir, progress=False)
    return static_offset_error_n(load_force_run(run.bag_path), offset)


def summary_table(results: dict, delay_s: float) -> str:
    lines = [f'Conrad & Jensen force control through the ROS graph (lockstep 1 kHz, command '
             f'delay {delay_s * 1e3:g} ms); disturbance 0.03 m at 1 Hz, force amplitude in % '
             f'of the set point',
             f'{"strategy":38s} {"graph":>7s} {"theory":>7s} {"paper":>7s}   '
             f'{"settling":>9s} {"paper":>6s} {"overshoot":>9s} {"final":>8s} '
             f'{"offset err":>10s}',
             f'{"":38s} {"[%]":>7s} {"[%]":>7s} {"[%]":>7s}   {"[ms]":>9s} {"[ms]":>6s} '
             f'{"[%]":>9s} {"[N]":>8s} {"[N]":>10s}']
    for strategy, result in results.items():
        metrics = result['metrics']
        step, disturbance = metrics['step'], metrics.get('disturbance', {})
        settling = step['settling_time_s']
        paper_settling = PAPER_SETTLING_S.get(strategy)
        paper = disturbance.get('paper_amplitude_pct_of_reference')
        paper_text = ('<=2' if strategy.endswith('integral_velocity_ff') else f'{paper:g}') \
            if paper is not None else '-'
        offset = result.get('static_offset_error_n')

        def number(value, scale=1.0, digits=1, width=9):
            return f'{"-":>{width}s}' if value is None else f'{value * scale:{width}.{digits}f}'

        lines.append(
            f'{strategy:38s} {number(disturbance.get("amplitude_pct_of_reference"), 1, 2, 7)} '
            f'{number(result["continuous_theory_pct"], 1, 2, 7)} {paper_text:>7s}   '
            f'{number(settling, 1e3)} {number(paper_settling, 1e3, 0, 6)} '
            f'{number(step["overshoot_pct"])} {number(step["final_value"], 1, 1, 8)} '
            f'{number(offset, 1, 3, 10)}')
    lines.append('graph: this run, analysed from the bag; theory: the paper\'s linear model with '
                 'an ideal continuous controller (frequency response); offset err: static error '
                 'with the rod pushed in at 0.01 m/s')
    return '\n'.join(lines)


def plot_comparison(results: dict, path: Path) -> None:
    plt = headless_pyplot()

    strategies = list(results)
    graph = [results[s]['metrics']['disturbance']['amplitude_pct_of_reference']
             for s in strategies]
    theory = [results[s]['continuous_theory_pct'] for s in strategies]
    paper = [PAPER_DISTURBANCE_PCT[s] for s in strategies]
    x = np.arange(len(strategies))
    figure, axis = plt.subplots(figsize=(9, 4.5))
    for offset, values, label in ((-0.27, graph, 'through the ROS graph (1 kHz, lockstep)'),
                                  (0.0, theory, 'linear model, continuous controller'),
                                  (0.27, paper, 'paper')):
        bars = axis.bar(x + offset, values, width=0.27, label=label)
        axis.bar_label(bars, fmt='%.1f', fontsize=7)
    axis.set_yscale('log')
    axis.set_xticks(x, [f'{i + 1}: {s}'.replace('_', ' ') for i, s in enumerate(strategies)],
                    rotation=15, fontsize=7, ha='right')
    axis.set_ylabel('disturbance-induced force amplitude [% of 500 N]')
    axis.set_title('Conrad & Jensen: force amplitude caused by v = 0.03 sin(2 pi t) m',
                   fontsize=10)
    axis.legend(fontsize=8)
    axis.grid(True, axis='y', alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


@interruptible('force_scenario')
@reports_bag_errors('force_scenario')
def main(argv: list[str] | None = None) -> int:
    from hydraulic_controllers.core.conrad_jensen_force import (STRATEGIES,
                                                                continuous_disturbance_amplitude_pct)

    parser = ArgumentParser(prog='force_scenario', description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=output_directory, default=Path('out/force_scenario'),
                        help='output directory (per strategy: bag, logs, force_run.png; '
                             'metrics.json, summary.png)')
    parser.add_argument('--strategy', action='append', choices=STRATEGIES,
                        help='strategy to run (repeatable; default: all five)')
    parser.add_argument('--reference', type=finite_float, default=500.0, help='force step [N]')
    parser.add_argument('--periods', type=positive_int, default=3, help='disturbance periods')
    parser.add_argument('--delay', type=non_negative_float, default=0.001,
                        help='lockstep command delay [s] (the controller designs for it)')
    parser.add_argument('--gain', type=finite_float, default=None,
                        help='proportional gain [A/N] (default: the controller default)')
    parser.add_argument('--feedforward-model', choices=('linear', 'linear_no_load', 'orifice'),
                        default=None,
                        help='velocity feed-forward model (default: the controller default, '
                             'the paper\'s linear a/kq, kq at the working point)')
    parser.add_argument('--no-delay-compensation', action='store_true',
                        help='design as if there were no command delay')
    parser.add_argument('--no-static-check', action='store_true',
                        help='skip the constant-load-offset runs')
    parser.add_argument('--no-progress', action='store_true')
    add_layout_option(parser)
    args = parser.parse_args(argv)
    apply_layout_option(args)
    controller = {} if args.gain is None else {'proportional_gain_a_per_n': args.gain}
    if args.feedforward_model:
        controller['feedforward_model'] = args.feedforward_model
    if args.no_delay_compensation:
        controller['delay_compensation'] = False
    try:
        base = ForceScenario(reference_force_n=args.reference, disturbance_periods=args.periods,
                             lockstep_command_delay_s=args.delay,
                             controller_parameters=controller)
    except ValueError as error:
        parser.error(str(error))
    results = {}
    for strategy in args.strategy or STRATEGIES:
        scenario = base.with_strategy(strategy)
        out = args.out / strategy
        if not args.no_progress:
            print(f'--- {strategy}', file=sys.stderr, flush=True)
        run = run_force_scenario(scenario, out, progress=not args.no_progress)
        data = load_force_run(run.bag_path)
        metrics = analyse_force_run(data, scenario)
        metrics['wall_time_s'] = run.wall_time_s
        plot_force_run(data, metrics, scenario, out / 'force_run.png')
        result = {'metrics': metrics, 'continuous_theory_pct':
                  continuous_disturbance_amplitude_pct(strategy,
                                                       proportional_gain_a_per_n=args.gain
                                                       or paper_gain_a_per_n())}
        if 'integral' in strategy and not args.no_static_check:
            result['static_offset_error_n'] = static_offset_error(scenario, out / 'static')
        results[strategy] = result
        print(report(metrics), flush=True)
    write_atomically(args.out / 'metrics.json', json.dumps(results, indent=2) + '\n')
    if len(results) > 1 and all('disturbance' in r['metrics'] for r in results.values()):
        plot_comparison(results, args.out / 'summary.png')
    print()
    print(summary_table(results, args.delay))
    print(f'wrote {args.out / "metrics.json"}, per-strategy plots {args.out}/<strategy>/'
          f'force_run.png' + (f', {args.out / "summary.png"}' if len(results) > 1 else ''))
    return 0


def paper_gain_a_per_n() -> float:
    from hydraulic_controllers.core.force_feedback import paper_gain_in_amperes
    return paper_gain_in_amperes()


if __name__ == '__main__':
    sys.exit(main())
