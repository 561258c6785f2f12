"""``crane_identify_bag``: identify the crane joint's minimal model (K, Td, W) from a recorded bag.

    ros2 run hydraulic_identification crane_identify_bag BAG [--out DIR] [--start S --end S] ...

Prints a Table-I-like row (with standard errors), the fit's quality and its verdict
(``adequate`` / ``inadequate``: does the minimal model explain the data?) and writes the
paper's three figures as PNG into ``--out``: measured vs fitted stroke (Fig. 3,
``fig3_stroke_fit.png``), parameter convergence over the iterations (Fig. 4,
``fig4_convergence.png``), residual histogram (Fig. 5, ``fig5_residuals.png``), and
``identification.json`` (the fit and its quality). With ``--model auto`` (default) it also fits
the extended model (direction-dependent K+/K-, W+/W-) and keeps the minimal one if adequate,
else the one of lower BIC; it prints both rows, both verdicts, both BICs and the choice, and the
figures show the chosen model. ``--sample-times publish`` (or ``receive``) times the samples as
a host sees them instead of by the encoder's stamps (default). Needs no ROS (reads the bag with
``rosbags``). A missing, truncated or corrupt bag, one that was never closed (see
``salvage_bag``), a missing, empty or mistyped topic or too little excitation gives one line on
stderr and exit code 2, and writes nothing. Every output is written to a temporary file and
renamed into place, so none is ever half-written.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_common.core.cli import (ArgumentParser, finite_float, non_negative_float,
                                       non_negative_int, output_directory, positive_float)
from hydraulic_common.core.atomic_file import atomic_output, write_atomically
from hydraulic_recording.bag import reports_bag_errors
from hydraulic_identification.core.crane_bag import (DEFAULT_COMMAND_TOPIC,
                                                     DEFAULT_MEASUREMENT_TOPIC, SAMPLE_TIMES,
                                                     load_crane_experiment)
from hydraulic_identification.core.extended_model import (CraneModelSelection, ExtendedModelFit,
                                                          identify_crane_model)
from hydraulic_models.crane import PAPER_TABLE_I

from hydraulic_identification.core.fit_quality import IdentificationError
from hydraulic_identification.core.minimal_model import MinimalModelFit

__all__ = ['table_row', 'extended_row', 'quality_line', 'choice_lines', 'plot_identification',
           'main']


def table_row(fit: MinimalModelFit, label: str = 'identified') -> str:
    return (f'{label:<14} K = {fit.gain:.4f} +- {fit.gain_stderr:.4f} m/s   '
            f'Td = {fit.dead_time_s:.3f} +- {fit.dead_time_stderr_s:.3f} s   '
            f'W = {fit.dead_zone_width:.3f} +- {fit.dead_zone_width_stderr:.3f}   '
            f'(rms {fit.residual_rms_m * 1e3:.2f} mm, {fit.sample_count} encoder samples'
            + (f' in {fit.segment_count} segments' if fit.segment_count > 1 else '')
            + f', {fit.iterations} iterations, {fit.method}, '
            f'{"converged" if fit.success else "NOT converged"})')


def extended_row(fit: ExtendedModelFit, label: str = 'extended') -> str:
    return (f'{label:<14} K+ = {fit.gain_extending:.4f} +- {fit.gain_extending_stderr:.4f}, '
            f'K- = {fit.gain_retracting:.4f} +- {fit.gain_retracting_stderr:.4f} m/s   '
            f'Td = {fit.dead_time_s:.3f} +- {fit.dead_time_stderr_s:.3f} s   '
            f'W+ = {fit.dead_zone_width_extending:.3f} +- '
            f'{fit.dead_zone_width_extending_stderr:.3f}, W- = '
            f'{fit.dead_zone_width_retracting:.3f} +- {fit.dead_zone_width_retracting_stderr:.3f}'
            f'   (rms {fit.residual_rms_m * 1e3:.2f} mm, {fit.iterations} iterations, '
            f'{"converged" if fit.success else "NOT converged"})')


def quality_line(fit: MinimalModelFit | ExtendedModelFit, label: str = 'fit quality') -> str:
    """The verdict and its figures, plus the parameter correlations."""
    quality = fit.quality
    correlation = quality.parameter_correlation
    if correlation.shape == (5, 5):
        names = ('K+', 'K-', 'Td', 'W+', 'W-')
        pairs = ', '.join(f'{names[i]}-{names[j]} {correlation[i, j]:+.3f}'
                          for i, j in ((0, 1), (0, 3), (1, 4), (2, 3)))
    else:
        pairs = (f'K-Td {correlation[0, 1]:+.3f}, K-W {correlation[0, 2]:+.3f}, '
                 f'Td-W {correlation[1, 2]:+.3f}')
    return f'{label}: {quality.verdict.upper()} - {quality.reason}; correlations {pairs}'


def choice_lines(selection: CraneModelSelection) -> list[str]:
    """The extended row and verdict (if fitted) and the choice with both criteria."""
    lines = []
    if selection.extended is not None:
        lines += [extended_row(selection.extended),
                  quality_line(selection.extended, 'extended fit quality')]
    else:
        lines.append(f'extended model {selection.extended_note}')
    lines.append(f'chosen: {selection.chosen.upper()} model ({selection.verdict}) - '
                 f'{selection.reason}; {selection.criterion} minimal {selection.minimal_bic:.6g}'
                 f', extended {selection.extended_bic:.6g}')
    return lines


def plot_identification(fit: MinimalModelFit, out_dir: Path, title: str = '') -> list[Path]:
    """Figures 3, 4, 5 of the paper for ``fit``; returns the paths written."""
    plt = headless_pyplot()

    out_dir.mkdir(parents=True, exist_ok=True)
    t = fit.sample_time_s - fit.sample_time_s[0]
    paths = []

    figure, axis = plt.subplots(figsize=(9, 4))
    axis.plot(t, fit.measured_m * 1e3, lw=0.8, label='measured (encoder)')
    extended = isinstance(fit, ExtendedModelFit)
    axis.plot(t, fit.fitted_m * 1e3, lw=1.2,
              label='extended model' if extended else 'minimal model')
    axis.set_xlabel('time [s]')
    axis.set_ylabel('stroke [mm]')
    axis.set_title((title + '\n' if title else '') + (
        f'K+ = {fit.gain_extending:.4f}, K- = {fit.gain_retracting:.4f} m/s, Td = '
        f'{fit.dead_time_s:.3f} s, W+ = {fit.dead_zone_width_extending:.3f}, W- = '
        f'{fit.dead_zone_width_retracting:.3f}' if extended else
        f'K = {fit.gain:.4f} m/s, Td = {fit.dead_time_s:.3f} s, '
        f'W = {fit.dead_zone_width:.3f}'), fontsize=10)
    axis.legend(fontsize=8)
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    paths.append(out_dir / 'fig3_stroke_fit.png')
    with atomic_output(paths[-1]) as tmp:
        figure.savefig(tmp, dpi=110)
    plt.close(figure)

    figure, axes = plt.subplots(3, 1, figsize=(6, 6), sharex=True)
    iterations = np.arange(len(fit.history))
    if isinstance(fit, ExtendedModelFit):
        columns = (((0, 'K+'), (1, 'K-')), ((2, 'Td'),), ((3, 'W+'), (4, 'W-')))
    else:
        columns = (((0, ''),), ((1, ''),), ((2, ''),))
    for axis, curves, label in zip(axes, columns, ('K [m/s]', 'Td [s]', 'W [1]')):
        for column, name in curves:
            axis.plot(iterations, fit.history[:, column], 'o-', label=name or None)
        if len(curves) > 1:
            axis.legend(fontsize=8)
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
    axes[-1].set_xlabel('iteration')
    axes[-1].xaxis.get_major_locator().set_params(integer=True)
    axes[0].set_title('parameter convergence' + (f' ({title})' if title else ''), fontsize=10)
    figure.tight_layout()
    paths.append(out_dir / 'fig4_convergence.png')
    with atomic_output(paths[-1]) as tmp:
        figure.savefig(tmp, dpi=110)
    plt.close(figure)

    figure, axis = plt.subplots(figsize=(6, 4))
    residuals_mm = fit.residuals_m * 1e3
    axis.hist(residuals_mm, bins=50, density=True, alpha=0.7, label='residuals')
    sigma = float(np.std(residuals_mm))
    grid = np.linspace(residuals_mm.min(), residuals_mm.max(), 200)
    axis.plot(grid, np.exp(-0.5 * ((grid - residuals_mm.mean()) / sigma) ** 2)
              / (sigma * np.sqrt(2 * np.pi)), label=f'Gauss, sigma {sigma:.2f} mm')
    axis.set_xlabel('measured - model stroke [mm]')
    axis.set_ylabel('density')
    axis.set_title('residual identification errors' + (f' ({title})' if title else ''),
                   fontsize=10)
    axis.legend(fontsize=8)
    figure.tight_layout()
    paths.append(out_dir / 'fig5_residuals.png')
    with atomic_output(paths[-1]) as tmp:
        figure.savefig(tmp, dpi=110)
    plt.close(figure)
    return paths


@reports_bag_errors('crane_identify_bag', IdentificationError, OSError)
def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog='crane_identify_bag', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', type=Path, help='rosbag2 directory (MCAP or sqlite3)')
    parser.add_argument('--command-topic', default=DEFAULT_COMMAND_TOPIC)
    parser.add_argument('--measurement-topic', default=DEFAULT_MEASUREMENT_TOPIC)
    parser.add_argument('--valve-index', type=non_negative_int, default=0)
    parser.add_argument('--start', type=non_negative_float, default=0.0,
                        help='window start, s after the first command or encoder sample')
    parser.add_argument('--end', type=non_negative_float, default=0.0,
                        help='window end (0: to the end)')
    parser.add_argument('--method', choices=('trf', 'lm'), default='trf',
                        help='least squares of the minimal fit (the extended one: trf)')
    parser.add_argument('--model', choices=('auto', 'minimal'), default='auto',
                        help='auto: fit the extended model too and choose (default); '
                             'minimal: the minimal model only')
    parser.add_argument('--sample-times', choices=SAMPLE_TIMES, default='encoder',
                        help="encoder: the encoder's stroke_stamp (default, exact); publish: "
                             "the publish time of the first message carrying each encoder "
                             "value, as a host sees it; receive: the bag's receive times")
    parser.add_argument('--initial-guess', type=finite_float, nargs=3, metavar=('K', 'TD', 'W'),
                        help='start the iteration here instead of the data-derived guess '
                             '(the initial stroke is the first sample); shows a longer '
                             'convergence in Fig. 4')
    parser.add_argument('--frequency', type=positive_float, default=None,
                        help='excitation frequency [Hz] to print the paper\'s column beside '
                             'the result (0.2 or 0.1)')
    parser.add_argument('--out', type=output_directory, default=None,
                        help='directory for the figures and identification.json '
                             '(default: out/crane_identify_bag/<bag name>)')
    parser.add_argument('--no-figures', action='store_true')
    args = parser.parse_args(argv)
    data = load_crane_experiment(args.bag, args.command_topic, args.measurement_topic,
                                 args.valve_index, args.start, args.end, args.sample_times)
    guess = None if args.initial_guess is None else (*args.initial_guess,
                                                      float(data.stroke_m[0]))
    selection = identify_crane_model(data, method=args.method, initial_guess=guess,
                                     extended='always' if args.model == 'auto' else 'never')
    fit = selection.minimal
    paper = PAPER_TABLE_I.get(args.frequency) if args.frequency is not None else None
    if paper:
        print(f'{"paper " + str(args.frequency) + " Hz":<14} K = {paper["gain"]:.4f}'
              f'            Td = {paper["dead_time_s"]:.3f}           W = '
              f'{paper["dead_zone_width"]:.3f}')
    print(table_row(fit))
    print(quality_line(fit))
    for line in choice_lines(selection):
        print(line)
    fit_time_s = fit.compute_time_s + (selection.extended.compute_time_s
                                       if selection.extended is not None else 0.0)
    print(f'fit time {fit_time_s:.2f} s for {data.duration_s:.1f} s of data '
          f'({args.sample_times} sample times)')
    out = args.out or Path('out/crane_identify_bag') / args.bag.resolve().name
    out.mkdir(parents=True, exist_ok=True)
    # The minimal fit's keys at the top (what a reader of a minimal fit looks for), the choice
    # beside them.
    result = fit.as_dict() | {'sample_times': args.sample_times,
                              'selection': selection.as_dict()}
    write_atomically(out / 'identification.json', json.dumps(result, indent=2) + '\n')
    if not args.no_figures:
        paths = plot_identification(selection.model, out, args.bag.name)
        print('wrote ' + ', '.join(str(p) for p in paths))
    return 0


if __name__ == '__main__':
    sys.exit(main())
