"""``pwm_scenario``: the Yaman (2024) PWM force-sensor experiments through the ROS graph.

Each run starts ``bag_recorder``, ``pwm_force_controller`` and ``plant_sim`` (model
``pwm_force_sensor``, lockstep, paused until the recorder is ready) as separate processes, as
``ros2 run`` would, records ``force_sensor_state`` and ``valve_command`` to a bag, and the
figures are computed from the bags alone (:mod:`hydraulic_scenarios.core.pwm_run_analysis`).

Studies (``--study``):

* ``pulse`` - force step to ``--reference`` N at t = 0 for each pulse frequency (10, 50, 100,
  200 Hz): settled band of the measured deflection (um and N) and time to settle, beside
  Fig. 14's 120 / 80 / 50 um;
* ``disturbance`` - at 200 Hz, the disturbance piston moves 0.5 mm sinusoidally at 1-20 Hz:
  deflection amplitude / disturbance amplitude and the breakdown frequency (ratio 1);
* ``step`` - the servovalve-piston subsystem (spring removed, Table 1's K3 = 0, piston position
  fed back) stepped by 14.04 mm at Kp = 20: 63 % time constant and position band (Fig. 11/12);
* ``all`` - the three.

``--variants`` adds the controllers beyond the paper on the pulse and disturbance studies:
``pi`` (PI with anti-windup), ``p_feedforward`` (P plus disturbance feed-forward) and
``three_level_pwm`` (the paper's P with a three-level PWM drive); and the sensitivity
``pulse_amplitude_1ma`` (the paper's P with a 1 mA instead of 13.25 mA pulse amplitude).
Outputs under ``--out``: ``<study>.json``, plots, and per run the bag and node logs.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path


from hydraulic_common.core.topics import PLANT_STATUS, recorded
from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_common.core.cli import (ArgumentParser, finite_float, output_directory,
                                       positive_float, positive_float_list)
from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_models.yaman import KGF_N, YamanParameters
from hydraulic_scenarios.node_spec import NodeSpec, add_layout_option, apply_layout_option
from hydraulic_scenarios.scenario_runner import ScenarioSpec, run_scenario
from hydraulic_recording.bag import reports_bag_errors
from hydraulic_scenarios.core.pwm_run_analysis import (COMMAND_TOPIC, PAPER_BAND_UM,
                                                       PAPER_PISTON_BAND_MM,
                                                       PAPER_REJECTION_BREAKDOWN_HZ,
                                                       PAPER_TIME_CONSTANT_S, STATE_TOPIC,
                                                       answered_fraction, breakdown_frequency,
                                                       load_pwm_run, rejection_ratio, settled_band,
                                                       time_constant)
from hydraulic_scenarios.processes import interruptible

__all__ = ['PwmRunSpec', 'VARIANTS', 'run_pwm_graph', 'load_run', 'pulse_study',
           'disturbance_study',
           'step_study', 'main']

Y = YamanParameters()
PLANT_STATUS_TOPIC = recorded(PLANT_STATUS)

#: Controllers compared on the same scenarios: (controller parameters, plant parameters).
VARIANTS: dict[str, tuple[dict, dict]] = {
    'paper_p': ({}, {}),
    'pi': ({'strategy': 'pi', 'integral_time_s': 0.1}, {}),
    'p_feedforward': ({'disturbance_feedforward': True}, {}),
    'three_level_pwm': ({}, {'pwm_mode': 'three_level'}),
    # A sensitivity, not a controller: the paper's P with a 1 mA pulse amplitude instead of
    # the rated 13.25 mA (how far the carrier amplitude alone moves the band).
    'pulse_amplitude_1ma': ({}, {'pwm_amplitude_a': 1.0e-3}),
}


@dataclass(frozen=True)
class PwmRunSpec:
    """One run through the graph."""

    name: str
    duration_s: float
    controller_parameters: dict = field(default_factory=dict)
    plant_parameters: dict = field(default_factory=dict)
    lockstep_command_delay_s: float = 0.001
    #: Simulated past ``duration_s`` and cut off before the analysis. The recorder can lag a
    #: few hundred samples behind a lockstep loop, and what it has not received when the
    #: plant process exits is lost with the plant's DDS writer; the tail absorbs that lag.
    tail_s: float = 0.5

    def __post_init__(self) -> None:
        if not self.duration_s > 0.0:
            raise ValueError(f'duration_s must be > 0, got {self.duration_s!r}')


def run_pwm_graph(spec: PwmRunSpec, out_dir: Path, progress: bool = True,
                  connect_timeout_s: float = 60.0, drain_s: float = 1.0) -> Path:
    """Run ``spec`` through the ROS graph in lockstep; return the bag's path."""
    controller = NodeSpec('pwm_force_controller', 'hydraulic_controllers',
                          'pwm_force_controller', spec.controller_parameters)
    plant = NodeSpec('plant_sim', 'hydraulic_plant_sim', 'plant_sim', {
        'model': 'pwm_force_sensor',
        'lockstep_command_delay_s': spec.lockstep_command_delay_s,
        'lockstep_wait_for_subscribers': 2, **spec.plant_parameters})
    graph = ScenarioSpec(plant, spec.duration_s + spec.tail_s,
                         [STATE_TOPIC, COMMAND_TOPIC, PLANT_STATUS_TOPIC], [controller],
                         label=spec.name, connect_timeout_s=connect_timeout_s, drain_s=drain_s)
    return run_scenario(graph, out_dir, progress=progress).bag_path


def load_run(bag: Path, duration_s: float) -> dict:
    """The recorded run cut to ``[0, duration_s]`` (the simulated tail dropped)."""
    run = load_pwm_run(bag)
    keep = run['time_s'] <= duration_s + 1e-9
    cut = {key: value[keep] for key, value in run.items() if not key.startswith('command_')}
    commands = run['command_sequence'] <= (cut['sequence'][-1] if len(cut['sequence']) else -1)
    cut['command_sequence'] = run['command_sequence'][commands]
    cut['command_current_a'] = run['command_current_a'][commands]
    return cut


def _checked(run: dict, duration_s: float) -> dict:
    samples, missing, unanswered = answered_fraction(run)
    expected = round(duration_s * 1000.0) + 1                 # plant_sim at 1 kHz, from t = 0
    if samples != expected or missing or unanswered:
        print(f'warning: bag holds {samples} of {expected} samples ({missing} missing, '
              f'{unanswered} unanswered)', file=sys.stderr)
    return {'samples': samples, 'expected_samples': expected, 'missing_samples': missing,
            'unanswered_samples': unanswered,
            'complete': samples == expected and not missing and not unanswered}


# --- studies ------------------------------------------------------------------------------
def pulse_study(out: Path, frequencies=(10.0, 50.0, 100.0, 200.0), variants=('paper_p',),
                reference_n: float = 20.0, duration_s: float = 4.0,
                final_window_s: float = 2.0, progress: bool = True,
                chain: tuple[dict, dict] = ({}, {})) -> dict:
    """Settled band and time to settle of a force step, per pulse frequency and variant."""
    results: dict = {'reference_n': reference_n, 'final_window_s': final_window_s,
                     'paper_band_um': {str(k): v for k, v in PAPER_BAND_UM.items()},
                     'variants': {}}
    traces = {}
    for variant in variants:
        controller, plant = ({**chain[0], **VARIANTS[variant][0]},
                             {**chain[1], **VARIANTS[variant][1]})
        rows = []
        for frequency in frequencies:
            name = f'pulse_{variant}_{frequency:g}hz'
            bag = run_pwm_graph(PwmRunSpec(
                name, duration_s, {'reference_force_n': reference_n, **controller},
                {'pwm_frequency_hz': frequency, **plant}), out / 'runs' / name, progress)
            run = load_run(bag, duration_s)
            band = settled_band(run['time_s'], run['deflection_m'], final_window_s,
                                tolerance=Y.lvdt_resolution_m)
            paper = PAPER_BAND_UM.get(frequency)
            rows.append({
                'pulse_frequency_hz': frequency, **_checked(run, duration_s),
                'band_um': band.band * 1e6, 'band_n': band.band * Y.spring_rate_n_per_m,
                'band_kgf': band.band * Y.spring_rate_n_per_m / KGF_N,
                'mean_force_n': band.mean * Y.spring_rate_n_per_m,
                'settling_time_s': band.settling_time_s,
                'paper_band_um': paper,
                'band_over_paper': band.band * 1e6 / paper if paper else None})
            traces[(variant, frequency)] = (run['time_s'], run['deflection_m'])
        bands = [row['band_um'] for row in rows]
        by_frequency = dict(zip(frequencies, bands))
        results['variants'][variant] = {
            'rows': rows,
            'band_falls_monotonically': bool(all(a > b for a, b in zip(bands, bands[1:]))),
            'band_10_over_200': (by_frequency[10.0] / by_frequency[200.0]
                                 if 10.0 in by_frequency and 200.0 in by_frequency else None)}
    results['traces'] = traces
    return results


def disturbance_study(out: Path, frequencies=(1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0),
                      variants=('paper_p',), amplitude_m: float = 0.5e-3,
                      pulse_frequency_hz: float = 200.0, reference_n: float = 20.0,
                      start_s: float = 0.5, progress: bool = True) -> dict:
    """Deflection amplitude over disturbance amplitude per disturbance frequency."""
    results: dict = {'amplitude_m': amplitude_m, 'pulse_frequency_hz': pulse_frequency_hz,
                     'bound_ratio': 1.0, 'paper_breakdown_hz': PAPER_REJECTION_BREAKDOWN_HZ,
                     'variants': {}}
    for variant in variants:
        controller, plant = VARIANTS[variant]
        rows = []
        for frequency in frequencies:
            settle_s = 0.5                                     # let the onset transient pass
            analysed_s = max(1.0, 3.0 / frequency)
            duration = start_s + settle_s + analysed_s + 0.01
            name = f'disturbance_{variant}_{frequency:g}hz'
            bag = run_pwm_graph(PwmRunSpec(
                name, duration, {'reference_force_n': reference_n, **controller},
                {'pwm_frequency_hz': pulse_frequency_hz, 'disturbance_piston_enabled': True,
                 'disturbance_piston_amplitude_m': amplitude_m,
                 'disturbance_piston_frequency_hz': frequency,
                 'disturbance_piston_start_s': start_s, **plant}),
                out / 'runs' / name, progress)
            run = load_run(bag, duration)
            ratio = rejection_ratio(run['time_s'], run['deflection_m'],
                                    run['disturbance_position_m'], frequency,
                                    start_s + settle_s)
            rows.append({**ratio, **_checked(run, duration),
                         'deviation_um': ratio['deflection_amplitude_m'] * 1e6,
                         'deviation_n': ratio['deflection_amplitude_m'] * Y.spring_rate_n_per_m})
        ratios = [row['ratio'] for row in rows]
        results['variants'][variant] = {
            'rows': rows,
            'breakdown_hz': breakdown_frequency(frequencies, ratios, 1.0),
            'half_rejection_hz': breakdown_frequency(frequencies, ratios, 0.5)}
    return results


def step_study(out: Path, frequencies=(10.0, 50.0, 100.0, 200.0), step_m: float = 14.04e-3,
               duration_s: float = 1.5, final_window_s: float = 0.5,
               progress: bool = True, chain: tuple[dict, dict] = ({}, {})) -> dict:
    """Servovalve-piston subsystem (no spring, position feedback): tau and position band."""
    rows, traces = [], {}
    for frequency in frequencies:
        name = f'step_{frequency:g}hz'
        bag = run_pwm_graph(PwmRunSpec(
            name, duration_s, {**chain[0], 'feedback': 'piston_position',
                               'reference_position_m': step_m},
            {**chain[1], 'pwm_frequency_hz': frequency, 'spring_rate_n_per_m': 0.0}),
            out / 'runs' / name, progress)
        run = load_run(bag, duration_s)
        band = settled_band(run['time_s'], run['control_position_m'], final_window_s, 0.0)
        tau = time_constant(run['time_s'], run['control_position_m'], 0.0, step_m)
        paper_band = PAPER_PISTON_BAND_MM.get(frequency)
        rows.append({'pulse_frequency_hz': frequency, **_checked(run, duration_s),
                     'time_constant_s': tau,
                     'in_paper_range': (tau is not None and PAPER_TIME_CONSTANT_S[0] <= tau
                                        <= PAPER_TIME_CONSTANT_S[1]),
                     'band_mm': band.band * 1e3, 'mean_mm': band.mean * 1e3,
                     'paper_band_mm': paper_band})
        traces[frequency] = (run['time_s'], run['control_position_m'],
                             run['valve_current_mean_a'])
    return {'step_m': step_m, 'paper_time_constant_s': PAPER_TIME_CONSTANT_S, 'rows': rows,
            'traces': traces}


# --- plots -------------------------------------------------------------------------------
def plot_pulse(results: dict, path: Path) -> None:
    plt = headless_pyplot()
    figure, (band_axis, trace_axis) = plt.subplots(1, 2, figsize=(12, 4.8))
    markers = {'paper_p': 'o-', 'pi': 's--', 'p_feedforward': '^:', 'three_level_pwm': 'd-.',
               'pulse_amplitude_1ma': 'v:'}
    for variant, data in results['variants'].items():
        f = [row['pulse_frequency_hz'] for row in data['rows']]
        band_axis.plot(f, [row['band_um'] for row in data['rows']],
                       markers.get(variant, 'o-'), label=f'simulated, {variant}')
    paper = sorted(PAPER_BAND_UM.items())
    band_axis.plot([p[0] for p in paper], [p[1] for p in paper], 'kx', ms=10, mew=2,
                   label='Yaman 2024, Fig. 14')
    band_axis.set_xscale('log')
    band_axis.set_yscale('log')
    band_axis.set_xlabel('pulse frequency [Hz]')
    band_axis.set_ylabel('settled band of the measured deflection [um]')
    right = band_axis.secondary_yaxis(
        'right', functions=(lambda um: um * 1e-6 * Y.spring_rate_n_per_m,
                            lambda n: n / Y.spring_rate_n_per_m * 1e6))
    right.set_ylabel('[N]  (1 kgf/mm spring)')
    band_axis.grid(True, which='both', alpha=0.3)
    band_axis.legend(fontsize=8)
    band_axis.set_title(f'force step to {results["reference_n"]:g} N, band over the last '
                        f'{results["final_window_s"]:g} s', fontsize=10)
    for (variant, frequency), (t, deflection) in results['traces'].items():
        if variant == 'paper_p':
            trace_axis.plot(t, deflection * 1e3, lw=0.7, label=f'{frequency:g} Hz')
    trace_axis.axhline(results['reference_n'] / Y.spring_rate_n_per_m * 1e3, color='k',
                       ls='--', lw=0.8)
    trace_axis.set_xlabel('simulated time [s]')
    trace_axis.set_ylabel('measured deflection [mm]')
    trace_axis.set_title('paper P control (Kp = 20), LVDT reading', fontsize=10)
    trace_axis.legend(fontsize=8)
    trace_axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_disturbance(results: dict, path: Path) -> None:
    plt = headless_pyplot()
    figure, axis = plt.subplots(figsize=(7.5, 4.8))
    for variant, data in results['variants'].items():
        axis.plot([r['frequency_hz'] for r in data['rows']], [r['ratio'] for r in data['rows']],
                  'o-', label=f'{variant} (breakdown '
                  + (f'{data["breakdown_hz"]:.1f} Hz)' if data['breakdown_hz'] else 'none)'))
    axis.axhline(1.0, color='k', lw=0.8, ls='--', label='bound: deviation = disturbance')
    low, high = PAPER_REJECTION_BREAKDOWN_HZ
    axis.axvspan(low, high, color='tab:red', alpha=0.12, label='paper: deviates from 8-10 Hz')
    axis.set_xlabel('disturbance frequency [Hz]')
    axis.set_ylabel('deflection amplitude / disturbance amplitude')
    axis.set_title(f'disturbance {results["amplitude_m"] * 1e3:g} mm, PWM '
                   f'{results["pulse_frequency_hz"]:g} Hz', fontsize=10)
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_step(results: dict, path: Path) -> None:
    plt = headless_pyplot()
    figure, (position_axis, current_axis) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for frequency, (t, position, current) in results['traces'].items():
        position_axis.plot(t, position * 1e3, lw=0.8, label=f'{frequency:g} Hz')
        current_axis.plot(t, current * 1e3, lw=0.8)
    position_axis.axhline(results['step_m'] * 1e3, color='k', ls='--', lw=0.8)
    position_axis.set_ylabel('piston position [mm]')
    position_axis.set_title('servovalve-piston step, Kp = 20 (paper tau 0.065-0.075 s)',
                            fontsize=10)
    position_axis.legend(fontsize=8)
    current_axis.set_ylabel('commanded mean current [mA]')
    current_axis.set_xlabel('simulated time [s]')
    for axis in (position_axis, current_axis):
        axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _write(path: Path, results: dict) -> None:
    clean = {key: value for key, value in results.items() if key != 'traces'}
    write_atomically(path, json.dumps(clean, indent=2) + '\n')


def report(study: str, results: dict) -> str:
    lines = []
    if study == 'pulse':
        for variant, data in results['variants'].items():
            ratio = data['band_10_over_200']
            lines.append(f'pulse-frequency study, {variant}: band falls monotonically: '
                         f'{data["band_falls_monotonically"]}, band(10 Hz)/band(200 Hz) = '
                         + (f'{ratio:.1f}' if ratio is not None else 'n/a'))
            for row in data['rows']:
                settle = row['settling_time_s']
                paper = f'(paper {row["paper_band_um"]:g} um)' if row['paper_band_um'] else \
                    '(paper: no equilibrium)' if row['pulse_frequency_hz'] <= 15 else ''
                lines.append(
                    f'  {row["pulse_frequency_hz"]:5g} Hz: band {row["band_um"]:7.1f} um = '
                    f'{row["band_n"]:6.2f} N ({row["band_kgf"]:.3f} kgf) {paper}, settles '
                    + (f'{settle:.2f} s' if settle is not None else 'never')
                    + f', mean {row["mean_force_n"]:.2f} N; {row["unanswered_samples"]} '
                      f'unanswered')
    elif study == 'disturbance':
        for variant, data in results['variants'].items():
            breakdown = data['breakdown_hz']
            lines.append(f'disturbance rejection, {variant}: breakdown (ratio 1) at '
                         + (f'{breakdown:.1f} Hz' if breakdown else 'none in range')
                         + ', ratio 0.5 at ' + (f'{data["half_rejection_hz"]:.1f} Hz'
                                                if data['half_rejection_hz'] else 'none')
                         + ' (paper: deviates from 8-10 Hz)')
            lines.append('  ' + ', '.join(f'{r["frequency_hz"]:g} Hz {r["ratio"]:.2f}'
                                          for r in data['rows']))
    else:
        for row in results['rows']:
            tau = row['time_constant_s']
            lines.append(f'piston step {results["step_m"] * 1e3:g} mm at '
                         f'{row["pulse_frequency_hz"]:g} Hz: tau63 '
                         + (f'{tau * 1e3:.1f} ms' if tau else 'not reached')
                         + f' (paper 65-75 ms), band {row["band_mm"]:.2f} mm'
                         + (f' (paper {row["paper_band_mm"]:g} mm)' if row['paper_band_mm']
                            else ''))
    return '\n'.join(lines)


@interruptible('pwm_scenario')
@reports_bag_errors('pwm_scenario')
def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog='pwm_scenario', description=__doc__.split('\n\n')[0])
    parser.add_argument('--study', choices=('pulse', 'disturbance', 'step', 'all'),
                        default='all')
    parser.add_argument('--out', type=output_directory, default=Path('out/pwm'))
    parser.add_argument('--variants', default='paper_p',
                        help=f'comma-separated, of {", ".join(VARIANTS)}')
    parser.add_argument('--reference', type=finite_float, default=20.0, help='force step [N]')
    parser.add_argument('--pulse-frequencies', type=positive_float_list,
                        default='10,50,100,200', help='[Hz], comma-separated')
    parser.add_argument('--disturbance-frequencies', type=positive_float_list,
                        default='1,2,4,6,8,10,12,15,20', help='[Hz], comma-separated')
    parser.add_argument('--duration', type=positive_float, default=4.0,
                        help='pulse study: simulated time per run [s]')
    parser.add_argument('--amplifier-gain', type=positive_float, default=None,
                        help='servo amplifier gain [A/V] (default: the controller\'s, '
                             'identified 1.145 mA/V; the amplifier\'s range is 5-190 mA/V)')
    parser.add_argument('--pulse-amplitude', type=positive_float, default=None,
                        help='half pulse height at the coil [A] for the pulse study (default: '
                             'the rated 13.25 mA); the controller\'s mean current is limited '
                             'to it')
    parser.add_argument('--single-rod', action='store_true',
                        help='plant with the single-rod cylinders (445 / 318 mm^2) instead of '
                             'Table 1\'s one area (pulse and step studies)')
    parser.add_argument('--no-progress', action='store_true')
    add_layout_option(parser)
    args = parser.parse_args(argv)
    chain: tuple[dict, dict] = ({}, {})
    if args.single_rod:
        chain[1]['pwm_single_rod_areas'] = True
    if args.amplifier_gain is not None:
        chain[0]['amplifier_gain_a_per_v'] = args.amplifier_gain
    pulsed = (dict(chain[0]), dict(chain[1]))
    if args.pulse_amplitude is not None:
        if args.pulse_amplitude > Y.rated_current_a:
            parser.error(f'--pulse-amplitude {args.pulse_amplitude} A is above the rated '
                         f'current {Y.rated_current_a} A')
        pulsed[0]['current_limit_a'] = args.pulse_amplitude
        pulsed[1]['pwm_amplitude_a'] = args.pulse_amplitude
    apply_layout_option(args)
    variants = tuple(v for v in args.variants.split(',') if v)
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        parser.error(f'unknown variants {unknown}; known: {", ".join(VARIANTS)}')
    pulses = tuple(args.pulse_frequencies)
    disturbances = tuple(args.disturbance_frequencies)
    progress = not args.no_progress
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    studies = ('pulse', 'disturbance', 'step') if args.study == 'all' else (args.study,)
    metrics: dict = {}
    for study in studies:
        if study == 'pulse':
            results = pulse_study(args.out, pulses, variants, args.reference, args.duration,
                                  min(2.0, args.duration / 2), progress, pulsed)
            plot_pulse(results, args.out / 'band_vs_pulse_frequency.png')
        elif study == 'disturbance':
            results = disturbance_study(args.out, disturbances, variants,
                                        reference_n=args.reference, progress=progress)
            plot_disturbance(results, args.out / 'rejection_vs_frequency.png')
        else:
            results = step_study(args.out, pulses, progress=progress, chain=chain)
            plot_step(results, args.out / 'piston_step.png')
        _write(args.out / f'{study}.json', results)
        metrics[study] = {key: value for key, value in results.items() if key != 'traces'}
        print(report(study, results), flush=True)
    metrics['chain'] = {'controller_parameters': chain[0], 'pulsed_controller_parameters':
                        pulsed[0], 'pulsed_plant_parameters': pulsed[1]}
    _write(args.out / 'metrics.json', metrics)
    print(f'wrote {args.out} ({time.monotonic() - started:.0f} s wall time)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
