"""Conrad & Jensen (1987): the runs behind docs/reproduction/conrad_jensen.md, and its tables.

Runs (``force_scenario``, everything through the ROS graph in lockstep at 1 kHz):

* ``paper``: the paper's conditions as close as the sampled loop allows - the command acts at
  the sample it answers (no extra command delay); the five strategies, static-offset checks;
* ``networked``: the same with the 1 ms command delay of a networked 1 kHz loop (the controller
  designs for it);
* ``ff_no_load``, ``ff_orifice``: the two feed-forward strategies under the other readings of
  the feed-forward gain (kq at no load; the orifice equation inverted with the measured load
  pressure), at the paper's conditions.

:func:`render` reads only the runs' ``metrics.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ['RUNS', 'render']

_FF = ['--strategy', 'force_feedback_velocity_ff',
       '--strategy', 'state_feedback_integral_velocity_ff', '--no-static-check']
RUNS = [
    ['force_scenario', '--out', '{out}/paper', '--delay', '0', '--no-progress'],
    ['force_scenario', '--out', '{out}/networked', '--delay', '0.001', '--no-progress'],
    ['force_scenario', '--out', '{out}/ff_no_load', '--delay', '0',
     '--feedforward-model', 'linear_no_load', *_FF, '--no-progress'],
    ['force_scenario', '--out', '{out}/ff_orifice', '--delay', '0',
     '--feedforward-model', 'orifice', *_FF, '--no-progress'],
]

STRATEGIES = ('force_feedback', 'force_feedback_velocity_ff', 'state_feedback',
              'state_feedback_integral', 'state_feedback_integral_velocity_ff')
#: The paper's figures: disturbance-induced amplitude [% of 500 N], settling time [s].
PAPER_PCT = {'force_feedback': 130.0, 'force_feedback_velocity_ff': 5.0,
             'state_feedback': 110.0, 'state_feedback_integral': 2.0,
             'state_feedback_integral_velocity_ff': 2.0}
PAPER_SETTLING_S = {'state_feedback': 0.015, 'state_feedback_integral': 0.020,
                    'state_feedback_integral_velocity_ff': 0.020}
#: How each figure came about. The paper gives no force-feedback gain: 3.5e-4 V/N was chosen
#: on the linear model to give its 130 % and 5 % (a fit); the state-feedback strategies use the
#: paper's poles (-500 rad/s) and our observer poles (-1000 rad/s): predictions.
KIND = {'force_feedback': 'fit (gain)', 'force_feedback_velocity_ff': 'fit (gain)',
        'state_feedback': 'prediction', 'state_feedback_integral': 'prediction',
        'state_feedback_integral_velocity_ff': 'prediction'}


def _tolerance(strategy: str) -> tuple[str, callable]:
    """Tolerance aimed for, as text and as a test of the measured figure [%]."""
    paper = PAPER_PCT[strategy]
    if strategy == 'state_feedback_integral_velocity_ff':
        return '<= 2 %', lambda value: value <= 2.0
    if strategy == 'state_feedback_integral':
        return '+-1 point', lambda value: abs(value - paper) <= 1.0
    return '+-25 %', lambda value: abs(value - paper) <= 0.25 * paper


def _load(out_dir: Path, run: str) -> dict:
    return json.loads((out_dir / run / 'metrics.json').read_text())


def _pct(value: float | None, digits: int = 2) -> str:
    return '-' if value is None else f'{value:.{digits}f}'


def _ms(value: float | None) -> str:
    return '-' if value is None else f'{value * 1e3:.0f}'


def _strategy_table(results: dict) -> str:
    rows = ['| strategy | ours [%] | ours, half peak-to-peak [%] | linear theory [%] | paper [%] '
            '| kind | tolerance | met | settling [ms] (paper) | static error at 0.01 m/s [N] |',
            '|---|---|---|---|---|---|---|---|---|---|']
    for number, strategy in enumerate(STRATEGIES, 1):
        if strategy not in results:
            continue
        result = results[strategy]
        metrics = result['metrics']
        disturbance = metrics['disturbance']
        ours = disturbance['amplitude_pct_of_reference']
        reference = abs(metrics['step']['reference'])
        half_pp = disturbance['half_peak_to_peak'] / reference * 100.0
        tolerance, accept = _tolerance(strategy)
        paper = PAPER_PCT[strategy]
        paper_text = f'<= {paper:g}' if strategy.endswith('integral_velocity_ff') else f'{paper:g}'
        settling = metrics['step']['settling_time_s']
        paper_settling = PAPER_SETTLING_S.get(strategy)
        settling_text = _ms(settling) + (f' ({paper_settling * 1e3:.0f})' if paper_settling
                                         else '')
        offset = result.get('static_offset_error_n')
        rows.append(
            f'| {number} {strategy} | {ours:.2f} | {half_pp:.2f} | '
            f'{result["continuous_theory_pct"]:.2f} | {paper_text} | {KIND[strategy]} | '
            f'{tolerance} | {"yes" if accept(ours) else "**no**"} | {settling_text} | '
            f'{"-" if offset is None else f"{offset:.3f}"} |')
    return '\n'.join(rows)


def _conditions(results: dict) -> str:
    scenario = next(iter(results.values()))['metrics']['scenario']
    return (f'Conditions: lockstep at {scenario["sample_rate_hz"]:g} Hz, command delay '
            f'{scenario["lockstep_command_delay_s"] * 1e3:g} ms, set point '
            f'{scenario["reference_force_n"]:g} N, disturbance '
            f'{scenario["disturbance_amplitude_m"]:g} m at {scenario["disturbance_frequency_hz"]:g}'
            f' Hz from t = {scenario["step_duration_s"]:g} s, amplitude fitted over the last '
            f'{scenario["disturbance_periods"] - 1} periods.')


def _order(results: dict) -> str:
    present = [s for s in STRATEGIES if s in results]

    def ranking(value_of) -> list[int]:
        return [STRATEGIES.index(s) + 1 for s in sorted(present, key=lambda s: -value_of(s))]

    ours = ranking(lambda s: results[s]['metrics']['disturbance']['amplitude_pct_of_reference'])
    paper = ranking(PAPER_PCT.get)
    text = ' > '.join(map(str, ours))
    return ('Order of the strategies, largest amplitude first: ' + text
            + (' - the paper\'s.' if ours == paper else
               f' (paper: {" > ".join(map(str, paper))}).'))


def _feedforward_table(out_dir: Path) -> str:
    paper = _load(out_dir, 'paper')
    readings = [
        ('kq at the working point, pm = 500 N / a (the paper\'s formula; our default)', paper),
        ('kq at no load, pm = 0 (the valve\'s no-load flow gain)', _load(out_dir, 'ff_no_load')),
        ('orifice equation inverted with the measured pm (our extension)',
         _load(out_dir, 'ff_orifice')),
    ]
    rows = ['| reading of the feed-forward gain R a / kq | strategy 2 [%] | strategy 2, half '
            'peak-to-peak [%] | strategy 5 [%] | strategy 2 within 2 points of 5 % |',
            '|---|---|---|---|---|']
    for label, results in readings:
        figures = []
        for strategy in ('force_feedback_velocity_ff', 'state_feedback_integral_velocity_ff'):
            metrics = results[strategy]['metrics']
            disturbance = metrics['disturbance']
            figures.append((disturbance['amplitude_pct_of_reference'],
                            disturbance['half_peak_to_peak'] / abs(metrics['step']['reference'])
                            * 100.0))
        (two, two_pp), (five, _) = figures
        rows.append(f'| {label} | {two:.2f} | {two_pp:.2f} | {five:.2f} | '
                    f'{"yes" if abs(two - 5.0) <= 2.0 else "no"} |')
    theory = paper['force_feedback_velocity_ff']['continuous_theory_pct']
    theory5 = paper['state_feedback_integral_velocity_ff']['continuous_theory_pct']
    rows.append(f'| the paper\'s linear model (kq at the working point, both flow directions '
                f'alike), continuous controller | {theory:.2f} | - | {theory5:.2f} | '
                f'{"yes" if abs(theory - 5.0) <= 2.0 else "no"} |')
    return '\n'.join(rows)


def render(out_dir: Path) -> dict[str, str]:
    """The page's blocks from the runs' metrics.json under ``out_dir``."""
    out_dir = Path(out_dir)
    paper = _load(out_dir, 'paper')
    networked = _load(out_dir, 'networked')
    return {
        'paper_conditions': '\n\n'.join([_conditions(paper), _strategy_table(paper),
                                         _order(paper)]),
        'networked': '\n\n'.join([_conditions(networked), _strategy_table(networked),
                                  _order(networked)]),
        'feedforward': _feedforward_table(out_dir),
    }
