"""``force_identification``: excite, record, identify, push, and run the disturbance experiment.

    ros2 run hydraulic_scenarios force_identification --plants 5 --seed 1 [--out DIR]

For each of ``--plants`` force actuators whose constants differ from Conrad & Jensen's by a
seeded factor in [1 - spread, 1 + spread] each (T1, T2, flow gain coefficient, ct, beta, T3,
piston area, moving mass; ``--spread`` 0.3), through the ROS graph in lockstep:

1. **excite**: ``plant_sim`` (``force_actuator`` with those constants, the rod moved by
   0.5 mm at 2 Hz) + ``force_excitation`` + ``bag_recorder``;
2. **identify** the linear model from that bag
   (:mod:`hydraulic_identification.core.force_model`; the piston area and the supply pressure
   are given, as a user would measure them);
3. the paper's disturbance experiment of ``force_scenario`` (500 N step, then v = 0.03 sin(2 pi
   t) m) with strategy ``--strategy`` (default 4, ``state_feedback_integral``) designed three
   ways: from the paper's constants (the controller's defaults), from the plant's true
   constants (``model_*`` parameters at start), and **identified**: the controller starts on
   the paper's constants, an ``identifier`` node identifies the bag of step 1 on request and
   pushes the model into the running controller (``set_parameters_atomically``); the run
   starts only once the controller's latched ``~/design`` shows the pushed model.

Prints the progress and one table row per plant; writes ``metrics.json``, ``summary.png``
(the three figures per plant) and ``parameters.png`` (identified vs true), and per plant the
bags, logs and identification figures under ``--out``. The figure is the disturbance-induced
force amplitude in % of 500 N, from each bag by force_scenario's analysis.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, VALVE_COMMAND, recorded
from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_common.core.cli import (ArgumentParser, non_negative_int, output_directory,
                                       positive_int)
from hydraulic_recording.bag import reports_bag_errors
from hydraulic_identification.core.force_excitation import ForceExcitationConfig
from hydraulic_identification.core.force_model import (controller_parameters,
                                                       identify_force_model,
                                                       load_force_experiment)
from hydraulic_identification.core.fit_quality import IdentificationError
from hydraulic_identification.identify_force_bag import (DEFAULT_START_S,
                                                         plot_force_identification)
from hydraulic_models.conrad_jensen import DESIGN_MODEL_FIELDS, ConradJensenParameters
from hydraulic_scenarios.force_scenario import ForceScenario, run_force_scenario
from hydraulic_scenarios.core.force_run_analysis import analyse_force_run, load_force_run
from hydraulic_scenarios.graph_probe import GraphProbe
from hydraulic_scenarios.node_spec import NodeSpec
from hydraulic_scenarios.processes import LaunchError, interruptible
from hydraulic_scenarios.scenario_runner import ScenarioSpec, run_scenario

__all__ = ['VARIED_PARAMETERS', 'draw_plant', 'record_excitation', 'run_plant', 'main']

#: ConradJensenParameters fields varied per plant (also plant_sim parameters of that name).
VARIED_PARAMETERS = ('valve_time_constant_1_s', 'valve_time_constant_2_s',
                     'flow_gain_coefficient', 'total_leakage_m3_per_s_pa', 'bulk_modulus_pa',
                     'pressure_time_constant_s', 'piston_area_m2', 'moving_mass_kg')
#: The rod motion during the excitation (plant_sim disturbance): makes C identifiable.
EXCITATION_ROD_AMPLITUDE_M = 5e-4
EXCITATION_ROD_FREQUENCY_HZ = 2.0
#: Done-when thresholds of issue 20.
WITHIN_TRUE_REL = 0.20
DESIGNS = ('paper', 'true', 'identified')


def draw_plant(seed: int, index: int, spread: float) -> dict[str, float]:
    """Factor per varied parameter, uniform in [1 - spread, 1 + spread], from (seed, index)."""
    rng = np.random.default_rng([seed, index])
    return {name: float(rng.uniform(1.0 - spread, 1.0 + spread)) for name in VARIED_PARAMETERS}


def _plant_constants(factors: dict[str, float]) -> ConradJensenParameters:
    paper = ConradJensenParameters()
    return dataclasses.replace(paper, **{name: getattr(paper, name) * factor
                                         for name, factor in factors.items()})


def _true_controller_parameters(truth: ConradJensenParameters) -> dict[str, float]:
    return {name: float(getattr(truth, field))
            for name, field in DESIGN_MODEL_FIELDS.items()}


def record_excitation(truth_parameters: dict, out_dir: Path, excitation: ForceExcitationConfig,
                      progress: bool) -> Path:
    """Step 1: ``plant_sim`` (``truth_parameters``, rod moving) + ``force_excitation`` +
    ``bag_recorder`` in lockstep; returns the bag path."""
    node = NodeSpec('force_excitation', 'hydraulic_identification', 'force_excitation', {
        field.name: getattr(excitation, field.name)
        for field in dataclasses.fields(excitation)}, exits_by_itself=True)
    plant = NodeSpec('plant_sim', 'hydraulic_plant_sim', 'plant_sim', {
        'model': 'force_actuator', 'lockstep_command_delay_s': 0.001,
        'lockstep_wait_for_subscribers': 2,
        'disturbance_enabled': True, 'disturbance_amplitude_m': EXCITATION_ROD_AMPLITUDE_M,
        'disturbance_frequency_hz': EXCITATION_ROD_FREQUENCY_HZ,
        'disturbance_start_s': excitation.settle_s, **truth_parameters})
    spec = ScenarioSpec(plant, excitation.end_s + 0.005,
                        [recorded(t) for t in (ACTUATOR_STATE, VALVE_COMMAND, PLANT_STATUS)],
                        [node], label='excite', probe_name='force_identification_probe')
    return run_scenario(spec, out_dir, progress=progress).bag_path


def _push_through_identifier(bag: Path, area_m2: float, supply_pa: float, record: dict):
    """``before_start``: ask the identifier to identify ``bag`` and push into the controller;
    wait for the controller's ``~/design`` to show it. Fills ``record``."""
    def before_start(probe: GraphProbe) -> None:
        from hydraulic_common.qos import LATCHED_QOS
        from hydraulic_interfaces.msg import ForceControllerDesign
        from hydraulic_interfaces.srv import IdentifyForceModel

        designs = []
        probe.node.create_subscription(ForceControllerDesign, '/force_controller/design',
                                       designs.append, LATCHED_QOS)
        client = probe.node.create_client(IdentifyForceModel, '/identifier/identify_force')
        if not client.wait_for_service(timeout_sec=60.0):
            raise LaunchError('service /identifier/identify_force did not appear in 60 s')
        started = time.monotonic()
        future = client.call_async(IdentifyForceModel.Request(
            bag_path=str(Path(bag).resolve()), start_time=DEFAULT_START_S, piston_area=area_m2,
            supply_pressure=supply_pa, apply=True))
        probe.executor.spin_until_future_complete(future, timeout_sec=120.0)
        if not future.done() or future.result() is None:
            raise LaunchError('no answer from /identifier/identify_force in 120 s')
        answer = future.result()
        record['service_wall_time_s'] = time.monotonic() - started
        record['service_message'] = answer.message
        if not answer.success:
            raise LaunchError(f'identify_force with apply failed: {answer.message}')
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not (
                designs and designs[-1].model_source == 'parameters'):
            probe.spin_for(0.1)
        if not designs or designs[-1].model_source != 'parameters':
            raise LaunchError('the pushed model did not appear on /force_controller/design')
        design = designs[-1]
        record['design_topic'] = {
            'model_source': design.model_source,
            'model_valve_time_constants': list(design.model_valve_time_constants),
            'model_pressure_time_constant': design.model_pressure_time_constant,
            'model_total_leakage': design.model_total_leakage,
            'model_flow_gain': design.model_flow_gain,
            'costate_gain': design.costate_gain,
            'closed_loop_eigenvalue_magnitudes': list(design.closed_loop_eigenvalue_magnitudes)}
    return before_start


def run_plant(index: int, factors: dict[str, float], out_dir: Path, strategy: str,
              periods: int, excitation: ForceExcitationConfig, progress: bool = True) -> dict:
    """Steps 1-3 of the module notes for one plant; returns its record."""
    truth = _plant_constants(factors)
    truth_parameters = {name: float(getattr(truth, name)) for name in VARIED_PARAMETERS}
    record: dict = {'index': index, 'factors': factors, 'truth': truth_parameters}
    out_dir.mkdir(parents=True, exist_ok=True)
    bag = record_excitation(truth_parameters, out_dir / 'excitation', excitation, progress)
    started = time.perf_counter()
    data = load_force_experiment(bag, start_s=DEFAULT_START_S)
    fit = identify_force_model(data, truth.piston_area_m2, truth.supply_pressure_pa)
    record['identification_wall_time_s'] = time.perf_counter() - started
    plot_force_identification(fit, out_dir / 'excitation', f'plant {index}')
    record['fit'] = fit.as_dict()
    identified = {
        'valve_time_constant_1_s': fit.valve_time_constant_1_s,
        'valve_time_constant_2_s': fit.valve_time_constant_2_s,
        'pressure_time_constant_s': fit.pressure_time_constant_s,
        'total_leakage_m3_per_s_pa': fit.total_leakage_m3_per_s_pa,
        'flow_gain_coefficient': fit.flow_gain_coefficient,
        'capacitance_m3_per_pa': fit.capacitance_m3_per_pa}
    true_values = {name: getattr(truth, name) for name in identified if hasattr(truth, name)}
    true_values['capacitance_m3_per_pa'] = (truth.total_leakage_m3_per_s_pa
                                            * truth.pressure_time_constant_s)
    record['parameter_error_pct'] = {name: 100.0 * (identified[name] / true_values[name] - 1.0)
                                     for name in identified}
    record['pushed_parameters'] = controller_parameters(fit)
    plant_parameters = dict(truth_parameters)
    base = ForceScenario(disturbance_periods=periods, plant_parameters=plant_parameters,
                         controller_parameters={'strategy': strategy})
    figures = {}
    for design in DESIGNS:
        scenario = base
        before_start, extra = None, ()
        if design == 'true':
            scenario = dataclasses.replace(base, controller_parameters={
                **base.controller_parameters, **_true_controller_parameters(truth)})
        elif design == 'identified':
            before_start = _push_through_identifier(bag, truth.piston_area_m2,
                                                    truth.supply_pressure_pa, record)
            extra = (NodeSpec('identifier', 'hydraulic_identification', 'identifier', {
                'force_controller_node': '/force_controller', 'use_sim_time': False}),)
        if progress:
            print(f'  plant {index}: {design} design', file=sys.stderr, flush=True)
        try:
            run = run_force_scenario(scenario, out_dir / design, progress=progress,
                                     before_start=before_start, extra_nodes=extra)
            metrics = analyse_force_run(load_force_run(run.bag_path), scenario)
            figures[design] = metrics['disturbance']['amplitude_pct_of_reference']
            record.setdefault('step', {})[design] = {
                'settling_time_s': metrics['step']['settling_time_s'],
                'overshoot_pct': metrics['step']['overshoot_pct']}
            # A recorder that falls behind on a loaded machine drops samples: say so.
            record.setdefault('missing_samples', {})[design] = metrics['missing_samples']
        except LaunchError as error:
            figures[design] = math.nan
            record.setdefault('failures', {})[design] = ' '.join(str(error).split())[:400]
    record['disturbance_pct'] = figures
    true_figure, identified_figure, paper_figure = (figures['true'], figures['identified'],
                                                    figures['paper'])
    relative = abs(identified_figure - true_figure) / true_figure
    paper_degrades = not paper_figure <= true_figure * (1.0 + WITHIN_TRUE_REL)
    record['identified_vs_true_rel'] = relative
    record['paper_degrades'] = paper_degrades
    record['within_20_pct'] = bool(relative <= WITHIN_TRUE_REL)
    record['better_than_paper'] = bool(identified_figure < paper_figure) if paper_degrades \
        else None
    record['passes'] = bool(record['within_20_pct']
                            and (not paper_degrades or record['better_than_paper']))
    return record


def table(records: list[dict]) -> str:
    lines = [f'{"plant":>5s} {"T1":>6s} {"T2":>6s} {"T3":>6s} {"ct":>6s} {"coeff":>6s} '
             f'{"C":>6s}   {"paper":>7s} {"true":>7s} {"ident.":>7s} {"id/true":>8s}   '
             f'{"settling / overshoot":^30s}  verdict',
             f'{"":5s} {"identified - true [%]":^41s}   {"disturbance figure [%]":^31s}   '
             f'{"[ms] / [%]: paper, true, ident.":^30s}']

    def step(record: dict, design: str) -> str:
        values = record.get('step', {}).get(design)
        if not values:
            return f'{"-":>9s}'
        settling = values['settling_time_s']
        text = '  >win' if settling is None else f'{settling * 1e3:5.0f}'
        return f'{text}/{values["overshoot_pct"]:<3.1f}'

    for r in records:
        e = r['parameter_error_pct']
        d = r['disturbance_pct']
        lines.append(
            f'{r["index"]:5d} {e["valve_time_constant_1_s"]:+6.1f} '
            f'{e["valve_time_constant_2_s"]:+6.1f} {e["pressure_time_constant_s"]:+6.1f} '
            f'{e["total_leakage_m3_per_s_pa"]:+6.1f} {e["flow_gain_coefficient"]:+6.1f} '
            f'{e["capacitance_m3_per_pa"]:+6.1f}   {d["paper"]:7.2f} {d["true"]:7.2f} '
            f'{d["identified"]:7.2f} {100 * r["identified_vs_true_rel"]:+7.1f}%  '
            + ' '.join(step(r, design) for design in DESIGNS) + '  '
            + ('pass' if r['passes'] else 'FAIL')
            + ''.join(f' ({n} samples of {design} not recorded)'
                      for design, n in r.get('missing_samples', {}).items() if n)
            + (' (paper degrades)' if r['paper_degrades'] else ''))
    return '\n'.join(lines)


def plot_summary(records: list[dict], strategy: str, out_dir: Path) -> list[Path]:
    plt = headless_pyplot()

    paths = []
    x = np.arange(len(records))
    figure, axis = plt.subplots(figsize=(9, 4.5))
    for offset, design, label in ((-0.27, 'paper', 'paper constants'),
                                  (0.0, 'true', 'true model'),
                                  (0.27, 'identified', 'identified (pushed)')):
        values = [r['disturbance_pct'][design] for r in records]
        bars = axis.bar(x + offset, values, width=0.27, label=label)
        axis.bar_label(bars, fmt='%.2f', fontsize=7)
    axis.set_yscale('log')
    axis.set_xticks(x, [f'plant {r["index"]}' for r in records])
    axis.set_ylabel('disturbance-induced force amplitude [% of 500 N]')
    axis.set_title(f'{strategy}: design from the paper\'s constants, the true model and the '
                   f'identified model\n(plants within +-30 % of the paper per parameter; '
                   f'lockstep 1 kHz through the ROS graph)', fontsize=9)
    axis.legend(fontsize=8)
    axis.grid(True, axis='y', alpha=0.3)
    figure.tight_layout()
    paths.append(out_dir / 'summary.png')
    figure.savefig(paths[-1], dpi=110)
    plt.close(figure)

    names = list(records[0]['parameter_error_pct'])
    figure, axis = plt.subplots(figsize=(9, 4))
    for k, r in enumerate(records):
        axis.plot(np.arange(len(names)) + 0.08 * (k - len(records) / 2),
                  [r['parameter_error_pct'][n] for n in names], 'o', label=f'plant {r["index"]}')
    axis.axhline(0.0, color='k', lw=0.8)
    axis.set_xticks(np.arange(len(names)), [n.replace('_', ' ') for n in names], rotation=15,
                    fontsize=7, ha='right')
    axis.set_ylabel('identified - true [%]')
    axis.set_title('identified parameters against the plants\' truth', fontsize=10)
    axis.legend(fontsize=7, ncol=3)
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    paths.append(out_dir / 'parameters.png')
    figure.savefig(paths[-1], dpi=110)
    plt.close(figure)
    return paths


DOCS_PAGE = Path('docs/reproduction/force_identification.md')
DOCS_IMAGES = {'summary.png': Path('docs/images/force_identification_summary.png'),
               'parameters.png': Path('docs/images/force_identification_parameters.png')}
_BEGIN, _END = '<!-- force_identification results: begin -->', \
    '<!-- force_identification results: end -->'


def docs_section(summary: dict) -> str:
    """The generated part of the docs page: the command, the table, the verdict."""
    records = summary['records']
    passed = sum(r['passes'] for r in records)
    lines = [_BEGIN, '',
             f'Generated by `ros2 run hydraulic_scenarios force_identification --plants '
             f'{summary["plants"]} --seed {summary["seed"]} --docs` (strategy '
             f'`{summary["strategy"]}`, spread +-{100 * summary["spread"]:g} %, '
             f'{summary["wall_time_s"] / 60:.0f} min on the machine it ran on):', '',
             '    ' + table(records).replace('\n', '\n    '), '',
             f'**{passed} of {len(records)} plants pass** (identified design within '
             f'{100 * WITHIN_TRUE_REL:g} % of the true-model design, and below the '
             f'paper-constants design wherever that is more than {100 * WITHIN_TRUE_REL:g} % '
             f'above the true-model one). Identification of each excitation bag (reading the '
             f'bag and the fit) took at most {summary["max_identification_wall_time_s"]:.2f} s '
             f'of wall time, the fit alone '
             f'at most {max(r["fit"]["compute_time_s"] for r in records):.2f} s.', '',
             '![Disturbance figure per plant: paper constants, true model, identified]'
             '(../images/force_identification_summary.png)', '',
             '![Identified parameters against the truth]'
             '(../images/force_identification_parameters.png)', '', _END]
    return '\n'.join(lines)


def write_docs(summary: dict, out_dir: Path, page: Path = DOCS_PAGE) -> None:
    """Replace the generated section of ``page`` and copy the two figures into docs/images."""
    import shutil

    text = page.read_text()
    if _BEGIN not in text or _END not in text:
        raise LaunchError(f'{page} lacks the markers {_BEGIN} ... {_END}')
    head, rest = text.split(_BEGIN, 1)
    _old, tail = rest.split(_END, 1)
    write_atomically(page, head + docs_section(summary) + tail)
    for name, target in DOCS_IMAGES.items():
        shutil.copyfile(out_dir / name, target)


@interruptible('force_identification')
@reports_bag_errors('force_identification', IdentificationError, LaunchError)
def main(argv: list[str] | None = None) -> int:
    from hydraulic_controllers.core.conrad_jensen_force import STRATEGIES

    parser = ArgumentParser(prog='force_identification', description=__doc__.split('\n\n')[0])
    parser.add_argument('--plants', type=positive_int, default=5, help='plants to draw')
    parser.add_argument('--seed', type=non_negative_int, default=1)
    parser.add_argument('--spread', type=float, default=0.3,
                        help='largest relative deviation per parameter (0 .. 0.5)')
    parser.add_argument('--strategy', choices=STRATEGIES, default='state_feedback_integral')
    parser.add_argument('--periods', type=positive_int, default=3, help='disturbance periods')
    parser.add_argument('--excitation-s', type=float, default=4.0,
                        help='excitation duration [s]')
    parser.add_argument('--out', type=output_directory, default=Path('out/force_identification'))
    parser.add_argument('--no-progress', action='store_true')
    parser.add_argument('--docs', action='store_true',
                        help=f'also rewrite the results section of {DOCS_PAGE} and its figures '
                             f'(run from the repository root)')
    parser.add_argument('--docs-from', type=Path, default=None, metavar='METRICS_JSON',
                        help='only rewrite the docs from an earlier run\'s metrics.json (its '
                             'figures beside it)')
    args = parser.parse_args(argv)
    if args.docs_from is not None:
        if not args.docs_from.is_file():
            parser.error(f'--docs-from: no such file {args.docs_from}')
        write_docs(json.loads(args.docs_from.read_text()), args.docs_from.parent)
        print(f'wrote {DOCS_PAGE} and {", ".join(str(p) for p in DOCS_IMAGES.values())}')
        return 0
    if not 0.0 <= args.spread <= 0.5:
        parser.error(f'--spread must be within [0, 0.5], got {args.spread:g}')
    if not 0.5 <= args.excitation_s <= 60.0:
        parser.error(f'--excitation-s must be within [0.5, 60], got {args.excitation_s:g}')
    excitation = ForceExcitationConfig(duration_s=args.excitation_s)
    progress = not args.no_progress
    records = []
    started = time.monotonic()
    for index in range(1, args.plants + 1):
        factors = draw_plant(args.seed, index, args.spread)
        print(f'--- plant {index}/{args.plants}: ' + ', '.join(
            f'{name} x{factor:.2f}' for name, factor in factors.items()), flush=True)
        record = run_plant(index, factors, args.out / f'plant_{index}', args.strategy,
                           args.periods, excitation, progress)
        records.append(record)
        print(table([record]).splitlines()[-1], flush=True)
    summary = {'seed': args.seed, 'plants': args.plants, 'spread': args.spread,
               'strategy': args.strategy, 'records': records,
               'all_pass': all(r['passes'] for r in records),
               'max_identification_wall_time_s': max(r['identification_wall_time_s']
                                                     for r in records),
               'wall_time_s': time.monotonic() - started}
    write_atomically(args.out / 'metrics.json', json.dumps(summary, indent=2) + '\n')
    paths = plot_summary(records, args.strategy, args.out)
    print()
    print(table(records))
    print(f'{"all plants pass" if summary["all_pass"] else "NOT all plants pass"}; '
          f'identification took at most {summary["max_identification_wall_time_s"]:.2f} s; '
          f'wrote {args.out / "metrics.json"}, ' + ', '.join(str(p) for p in paths))
    if args.docs:
        write_docs(summary, args.out)
        print(f'wrote {DOCS_PAGE} and {", ".join(str(p) for p in DOCS_IMAGES.values())}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
