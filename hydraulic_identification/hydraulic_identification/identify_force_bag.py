"""``identify_force_bag``: identify a force actuator's linear model (Conrad & Jensen) from a bag.

    ros2 run hydraulic_identification identify_force_bag BAG [--area M2] [--supply-pressure PA]
        [--start S --end S] [--out DIR] [--no-figures]

Prints the identified T1, T2 (and their sum), T3, the delay, kq, ct and C = Vt / (4 beta) with
standard errors, the fit's verdict (``adequate`` / ``inadequate``) and the force_controller
parameters that design from it; writes ``force_identification.json`` and three figures into
``--out``: measured vs model force (``force_fit.png``), residuals (``force_residuals.png``) and
the current-to-force frequency response of the data beside the model's
(``force_frequency_response.png``). Needs no ROS (reads the bag with ``rosbags``). A missing,
truncated, corrupt or foreign bag, a missing or empty topic, or a record without excitation gives
one line on stderr and exit code 2, and writes nothing.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_common.core.cli import (ArgumentParser, non_negative_float, output_directory,
                                       positive_float)
from hydraulic_common.core.atomic_file import atomic_output, write_atomically
from hydraulic_recording.bag import reports_bag_errors
from hydraulic_identification.core.force_model import (DEFAULT_COMMAND_TOPIC,
                                                       DEFAULT_STATE_TOPIC, ForceModelFit,
                                                       controller_parameters,
                                                       identify_force_model,
                                                       load_force_experiment)
from hydraulic_identification.core.fit_quality import IdentificationError
from hydraulic_models.conrad_jensen import ConradJensenParameters

__all__ = ['fit_table', 'plot_force_identification', 'main']

#: Default window start [s]: the force excitation's hold loop has settled (settle_s 0.3 s).
DEFAULT_START_S = 0.2

_ROWS = (('T1', 'valve_time_constant_1_s', 1e3, 'ms'),
         ('T2', 'valve_time_constant_2_s', 1e3, 'ms'),
         ('T1 + T2', 'valve_time_constant_sum_s', 1e3, 'ms'),
         ('T3', 'pressure_time_constant_s', 1e3, 'ms'),
         ('delay', 'dead_time_s', 1e3, 'ms'),
         ('kq', 'flow_gain_m3_per_s_a', 1.0, 'm^3/(s A)'),
         ('coeff', 'flow_gain_coefficient', 1.0, 'm^3/(s A Pa^0.5)'),
         ('ct', 'total_leakage_m3_per_s_pa', 1.0, 'm^3/(s Pa)'),
         ('C', 'capacitance_m3_per_pa', 1.0, 'm^3/Pa'),
         ('a kq / ct', 'force_gain_n_per_a', 1.0, 'N/A'))


def fit_table(fit: ForceModelFit) -> str:
    lines = []
    for label, name, scale, unit in _ROWS:
        value = getattr(fit, name)
        error = fit.stderr.get(name, math.nan)
        lines.append(f'  {label:<10s} {value * scale:12.5g} +- {error * scale:9.2g} {unit}')
    lines.append(f'  working force {fit.working_force_n:.1f} N (area {fit.piston_area_m2:g} m^2, '
                 f'supply {fit.supply_pressure_pa / 1e5:g} bar given); rms residual '
                 f'{fit.residual_rms_n:.3g} N from {fit.sample_count} samples in '
                 f'{fit.compute_time_s:.2f} s ({fit.function_evaluations} evaluations, '
                 f'{"converged" if fit.success else "NOT converged"})')
    if not fit.velocity_identified:
        lines.append('  kq, ct, C not identified: the rod did not move (only kq / C and T3 are; '
                     'move the rod during the excitation)')
    lines.append(f'fit quality: {fit.verdict.upper()} - {fit.quality.reason}')
    return '\n'.join(lines)


def _save(figure, path: Path) -> Path:
    with atomic_output(path) as tmp:
        figure.savefig(tmp, dpi=110, format='png')
    return path


def plot_force_identification(fit: ForceModelFit, out_dir: Path, title: str = '') -> list[Path]:
    """The three figures of a fit; returns the paths written."""
    plt = headless_pyplot()

    out_dir.mkdir(parents=True, exist_ok=True)
    t = fit.time_s - fit.time_s[0]
    paths = []
    figure, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    axes[0].plot(t, fit.measured_n, lw=0.8, label='measured')
    axes[0].plot(t, fit.fitted_n, lw=0.8, ls='--', label='identified linear model')
    axes[0].set_ylabel('force [N]')
    axes[0].legend(fontsize=8)
    axes[0].set_title((title + '\n' if title else '') +
                      f'T1 {fit.valve_time_constant_1_s * 1e3:.2f} ms, T2 '
                      f'{fit.valve_time_constant_2_s * 1e3:.2f} ms, T3 '
                      f'{fit.pressure_time_constant_s * 1e3:.2f} ms, delay '
                      f'{fit.dead_time_s * 1e3:.2f} ms ({fit.verdict})', fontsize=9)
    axes[1].plot(t, fit.current_a * 1e3, lw=0.8, color='tab:orange')
    axes[1].set_ylabel('valve current [mA]')
    axes[1].set_xlabel('time in the fit window [s]')
    for axis in axes:
        axis.grid(True, alpha=0.3)
    figure.tight_layout()
    paths.append(_save(figure, out_dir / 'force_fit.png'))
    plt.close(figure)

    figure, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    axes[0].plot(t, fit.residuals_n, lw=0.6)
    axes[0].set_xlabel('time [s]')
    axes[0].set_ylabel('measured - model [N]')
    axes[0].set_title(f'residuals, rms {fit.residual_rms_n:.3g} N', fontsize=9)
    axes[1].hist(fit.residuals_n, bins=60, density=True, alpha=0.7)
    axes[1].set_xlabel('measured - model [N]')
    axes[1].set_ylabel('density')
    for axis in axes:
        axis.grid(True, alpha=0.3)
    figure.tight_layout()
    paths.append(_save(figure, out_dir / 'force_residuals.png'))
    plt.close(figure)

    frequency, measured, model, coherence = fit.frequency_response()
    keep = (frequency > 0) & (coherence > 0.5)
    figure, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    axes[0].loglog(frequency[keep], np.abs(measured[keep]), '.', ms=3, label='data (H1)')
    axes[0].loglog(frequency[frequency > 0], np.abs(model[frequency > 0]), label='model')
    axes[0].set_ylabel('|F / i| [N/A]')
    axes[0].legend(fontsize=8)
    axes[0].set_title('current-to-force frequency response (data where coherence > 0.5)',
                      fontsize=9)
    axes[1].semilogx(frequency[keep], np.degrees(np.unwrap(np.angle(measured[keep]))), '.',
                     ms=3)
    axes[1].semilogx(frequency[frequency > 0],
                     np.degrees(np.unwrap(np.angle(model[frequency > 0]))))
    axes[1].set_ylabel('phase [deg]')
    axes[1].set_xlabel('frequency [Hz]')
    for axis in axes:
        axis.grid(True, which='both', alpha=0.3)
    figure.tight_layout()
    paths.append(_save(figure, out_dir / 'force_frequency_response.png'))
    plt.close(figure)
    return paths


@reports_bag_errors('identify_force_bag', IdentificationError, OSError)
def main(argv: list[str] | None = None) -> int:
    paper = ConradJensenParameters()
    parser = ArgumentParser(prog='identify_force_bag', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', type=Path, help='rosbag2 directory (MCAP or sqlite3)')
    parser.add_argument('--state-topic', default=DEFAULT_STATE_TOPIC)
    parser.add_argument('--command-topic', default=DEFAULT_COMMAND_TOPIC)
    parser.add_argument('--area', type=positive_float, default=paper.piston_area_m2,
                        help='piston area a [m^2] (given, not identified; default the paper\'s)')
    parser.add_argument('--supply-pressure', type=positive_float,
                        default=paper.supply_pressure_pa, help='supply pressure ps [Pa]')
    parser.add_argument('--start', type=non_negative_float, default=DEFAULT_START_S,
                        help='window start, s after the first sample (default: past the '
                             'excitation\'s settling)')
    parser.add_argument('--end', type=non_negative_float, default=0.0,
                        help='window end (0: to the end)')
    parser.add_argument('--out', type=output_directory, default=None,
                        help='directory for the figures and force_identification.json '
                             '(default: out/identify_force_bag/<bag name>)')
    parser.add_argument('--no-figures', action='store_true')
    args = parser.parse_args(argv)
    data = load_force_experiment(args.bag, args.state_topic, args.command_topic, args.start,
                                 args.end)
    fit = identify_force_model(data, args.area, args.supply_pressure)
    print(f'identified from {data.source}:')
    print(fit_table(fit))
    pushed = controller_parameters(fit)
    print('force_controller parameters: ' + ' '.join(f'{k}:={v:.6g}' for k, v in pushed.items()))
    out = args.out or Path('out/identify_force_bag') / args.bag.resolve().name
    out.mkdir(parents=True, exist_ok=True)
    result = fit.as_dict()
    result['force_controller_parameters'] = pushed
    write_atomically(out / 'force_identification.json', json.dumps(result, indent=2) + '\n')
    if not args.no_figures:
        paths = plot_force_identification(fit, out, args.bag.name)
        print('wrote ' + ', '.join(str(p) for p in [out / 'force_identification.json', *paths]))
    return 0


if __name__ == '__main__':
    sys.exit(main())
