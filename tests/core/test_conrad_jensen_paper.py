"""The Conrad & Jensen figures beside the paper's, at the tolerances
docs/reproduction/conrad_jensen.md aims for: 25 % relative for 130 / 110 / 5 %, one percentage
point for strategy 4's 2 %, <= 2 % for strategy 5, settling within 50 % of 15 / 20 ms, and
within two points of 5 % for the feed-forward readings.

The figures are the reference runs' (tests/conrad_jensen_reference_runs.py), which
test_conrad_jensen_loop.py pins to what rounding allows; these tests only say how they compare
with the paper. A miss the page explains is an expected failure, strict: a figure that starts
to match fails here until the page and this file are brought up to date.
"""

from __future__ import annotations

import pytest

from conrad_jensen_reference_runs import STRATEGIES, reference_run
from hydraulic_scenarios.reproduction.conrad_jensen import PAPER_PCT, PAPER_SETTLING_S
from page_figures import page_block, table_rows

FEEDFORWARD_MISS = ('kq taken at the working point cannot give 5 % on a four-way valve: the '
                    'current reverses every half period and the flow gain differs by 42 % '
                    'between the two directions; the paper\'s 5 % is what its linear model '
                    'gives (page: "Velocity feed-forward: which reading gives 5 %")')
DELAY_MISS = ('the 1 ms command delay: designing for it keeps the poles but lowers the loop\'s '
              'gain at 1 Hz (page: "The networked 1 kHz loop")')
#: run/strategy -> why the page says it misses the paper.
MISSES = {
    'paper/force_feedback_velocity_ff': FEEDFORWARD_MISS,
    'networked/force_feedback_velocity_ff': FEEDFORWARD_MISS,
    'networked/state_feedback_integral': DELAY_MISS,
}


def figure(name: str, key: str = 'amplitude_pct') -> float:
    return reference_run(name)[1][key]


def meets_the_paper(strategy: str, pct: float) -> bool:
    """The page's tolerance for ``strategy``'s disturbance amplitude [% of 500 N]."""
    paper = PAPER_PCT[strategy]
    if strategy == 'state_feedback_integral_velocity_ff':
        return pct <= 2.0                       # "nearly insignificant": <= 2 %
    if strategy == 'state_feedback_integral':
        return abs(pct - paper) <= 1.0          # about 2 %: +-1 point
    return abs(pct - paper) <= 0.25 * paper     # 130 / 5 / 110 %: +-25 %


def _cases(names):
    return [pytest.param(name, marks=pytest.mark.xfail(strict=True, reason=MISSES[name]))
            if name in MISSES else name for name in names]


@pytest.mark.parametrize('name', _cases(f'{run}/{strategy}' for run in ('paper', 'networked')
                                        for strategy in STRATEGIES))
def test_paper_disturbance_amplitude_within_the_pages_tolerance(name):
    strategy = name.split('/')[1]
    assert meets_the_paper(strategy, figure(name)), (figure(name), PAPER_PCT[strategy])


@pytest.mark.parametrize('name', [f'{run}/{strategy}' for run in ('paper', 'networked')
                                  for strategy in PAPER_SETTLING_S])
def test_paper_settling_time_within_50_percent(name):
    strategy = name.split('/')[1]
    assert figure(name, 'settling_time_s') == pytest.approx(PAPER_SETTLING_S[strategy],
                                                            rel=0.5)


@pytest.mark.parametrize('run', ['paper', pytest.param('networked', marks=pytest.mark.xfail(
    strict=True, reason=DELAY_MISS + ': state feedback rises above force feedback'))])
def test_paper_order_of_the_strategies(run):
    # Paper: 1 > 3 > 2 > 4 >= 5, largest amplitude first.
    pct = {strategy: figure(f'{run}/{strategy}') for strategy in STRATEGIES}
    assert pct['force_feedback'] > pct['state_feedback'] > pct['force_feedback_velocity_ff'] \
        > pct['state_feedback_integral'] >= pct['state_feedback_integral_velocity_ff']


@pytest.mark.parametrize('name', [f'{run}/{strategy}/static_offset'
                                  for run in ('paper', 'networked')
                                  for strategy in ('state_feedback_integral',
                                                   'state_feedback_integral_velocity_ff')])
def test_paper_costate_strategies_have_no_static_error_under_a_load_offset(name):
    # The paper: the co-state removes the static error. The page prints it to 1e-3 N.
    assert abs(figure(name, 'static_offset_error_n')) < 0.0005


@pytest.mark.parametrize('run', ['ff_no_load', 'ff_orifice', pytest.param('paper', marks=(
    pytest.mark.xfail(strict=True, reason=FEEDFORWARD_MISS)))])
def test_paper_feedforward_reading_gives_strategy_2_within_two_points_of_5_percent(run):
    assert abs(figure(f'{run}/force_feedback_velocity_ff') - 5.0) <= 2.0


@pytest.mark.parametrize('block, run', [('paper_conditions', 'paper'),
                                        ('networked', 'networked')])
def test_the_pages_met_column_is_what_these_comparisons_find(block, run):
    rows = {row[0]: row for row in table_rows(page_block('reproduction/conrad_jensen.md',
                                                         block))}
    for number, strategy in enumerate(STRATEGIES, 1):
        row = rows[f'{number} {strategy}']
        paper, met = row[4], row[7]
        assert paper == (f'<= {PAPER_PCT[strategy]:g}' if strategy.endswith('velocity_ff')
                         and 'integral' in strategy else f'{PAPER_PCT[strategy]:g}')
        name = f'{run}/{strategy}'
        assert met == ('yes' if meets_the_paper(strategy, figure(name)) else '**no**'), name
        assert (name in MISSES) == (met == '**no**'), name


def test_the_pages_within_two_points_column_is_what_the_comparison_finds():
    rows = table_rows(page_block('reproduction/conrad_jensen.md', 'feedforward'))
    for row, run in zip(rows, ('paper', 'ff_no_load', 'ff_orifice')):
        within = abs(figure(f'{run}/force_feedback_velocity_ff') - 5.0) <= 2.0
        assert row[4] == ('yes' if within else 'no'), run
