"""Every measured figure in README.md and docs/ is generated or labelled (tests/doc_figures.py).

The checker on small synthetic pages (what it reports, and what it must not), then on the
real pages: a figure outside the generated blocks without its label, or a broken marker pair,
fails here with file:line and the figure.
"""

from __future__ import annotations

import re

import pytest
from doc_figures import (NOT_MEASURED_PAGES, REPO, check, check_repository, given_figures, labels,
                         markers, significant_digits, unlabelled_figures)

PAGE = """# A page

The loop's round trip was 371.4 us and 2.16 % of the steps were stale.

The round trip was 0.42 ms (measured 2026-12-24, `make bench`).

`make soak` pinned (measured 2026-12-24 16:43 UTC, nothing else running) had a 2.13 % window.

A 10-min soak (`scripts/soak.sh --duration 600`, 12:30 UTC; measured 2026-12-24) lost 0.02 %.

Build time (about 25 s; measured 2026-12-12, `make build`), setup 45 s.

Stale steps <= 2 % in every window, under 2.5 s, at most 20.5 ms; target 0.30 ms.

The paper's 65-75 ms, the thesis' +-0.03 rad, the stated 5-190 mA/V; default 13.25 mA.

Fig. 4.5, Table 4.2, section 4.4.1, issue 18, the law (4.15), Fast DDS 2.14, on 2026-12-17.

A 500 N step, 0.03 m at 1 Hz, 1000 trials, 30 min, 0.5 ms, published in 2024.

Code spans hold commands: `BENCH_DURATION_S=30 make bench --kills 100 0.25 s`.

<!-- given figures: 14.04 mm the step; 1.145 mA/V the default gain -->
A 14.04 mm step at 1.145 mA/V, then 3.42 mm of residual.

Counts: 145,036 accepted, 639 052 malformed.

<!-- reproduce:table begin -->
| run | band [um] | tau63 [ms] |
|---|---|---|
| a | 1152 (9.60x) | 174.4 |
<!-- reproduce:table end -->

The block's 1152 um and 9.60x, tau63 174 ms (rounded), but 9.6x and 1153 um are not in it.

Measured by hand (measured 2026-12-17, `pwm_scenario --study pulse`):

| frequency | band |
|---|---|
| 50 Hz | 11.30 N |

| frequency | band |
|---|---|
| 100 Hz | 5.36 N |

The runs (measured 2026-12-17, `crane_identify_bag`):

- first 0.289 mm;

- second 0.291 mm.

After the list, 16.6 x.

    make demo    # ~75 s
    ros2 param set /force_controller reference_force_n 800.0

It prints:

    force_feedback    109.02   131.25

It prints (measured 2026-12-12, `make demo`):

    force_feedback    109.02   131.25
"""

LINE = {line: number for number, line in enumerate(PAGE.split('\n'), 1)}


def _line_of(fragment: str) -> int:
    (number,) = [n for line, n in LINE.items() if fragment in line]
    return number


def _reported(text: str = PAGE) -> list[tuple[int, str]]:
    return [(finding.line, finding.text) for finding in unlabelled_figures(text)]


def test_exactly_the_unlabelled_figures_are_reported():
    assert _reported() == [
        (_line_of('371.4 us'), '371.4 us'), (_line_of('371.4 us'), '2.16 %'),
        (_line_of('3.42 mm of residual'), '3.42 mm'),
        (_line_of('145,036'), '145,036'), (_line_of('145,036'), '639 052'),
        (_line_of('but 9.6x'), '9.6x'), (_line_of('but 9.6x'), '1153 um'),
        (_line_of('| 100 Hz |'), '5.36 N'),
        (_line_of('After the list'), '16.6 x'),
        (_line_of('# ~75 s'), '~75 s'),
        (_line_of('It prints:') + 2, '109.02'), (_line_of('It prints:') + 2, '131.25')]


def test_a_label_covers_its_own_block_and_what_that_block_introduces():
    # Its paragraph (PAGE: "setup 45 s"), the table or code block after a paragraph ending in
    # ':' and every item of a list after it (PAGE: the second table and the paragraph after
    # the list are reported), nothing else.
    page = 'Build (about 25 s; measured 2026-12-12, `make build`), setup 45 s.\n\nNext 45 s.\n'
    assert _reported(page) == [(3, '45 s')]
    introduced = 'Runs (measured 2026-12-17, `x`):\n\n- 0.289 mm\n\n- 0.291 mm\n\nThen 0.292 mm\n'
    assert _reported(introduced) == [(7, '0.292 mm')]


def test_one_significant_digit_dates_years_and_references_are_no_figures():
    page = ('A 500 N step, 0.03 m at 1 Hz, 1000 trials, 20 ms, published 2024, on 2026-12-17 '
            'at 16:43 UTC, Fig. 4.5, Table 3.1, equation (4.14), Python 3.12, issue 31.\n')
    assert _reported(page) == []
    assert [significant_digits(n) for n in ('0.03', '500', '1000', '0.00', '20.0', '145,036')] \
        == [1, 1, 1, 2, 3, 6]


def test_thresholds_and_quoted_sources_are_no_measurements():
    page = ('Stale <= 2.5 %, >= 0.999, under 2.5 s, at most 24.9 ms, within 10 %, target 0.30 ms; '
            "the paper's 65-75 ms, paper: 120 um, the thesis' +-0.03 rad, stated 5-190 mA/V, "
            'default 13.25 mA.\n')
    assert _reported(page) == []
    # Only the word right before a number makes it a threshold.
    assert _reported('The target was met: 24.9 ms at most.\n') == [(1, '24.9 ms')]


def test_figures_inside_generated_blocks_code_spans_and_comments_are_not_read():
    page = ('<!-- bench:latest begin -->\nround trip 371.4 us\n<!-- bench:latest end -->\n'
            '`timeout 0.25 s`, <!-- 12.5 ms --> [the 1.5 kHz page](x.md#a-12.5-ms-anchor)\n'
            '<!-- params:plant_sim -->\n| `max_substep_s` | 0.0001 | 1.5 s |\n'
            '<!-- /params:plant_sim -->\n')
    assert _reported(page) == []


def test_prose_may_quote_the_pages_own_generated_block():
    block = ('<!-- reproduce:t begin -->\n| 1152 (9.60x) | 174.4 | 0.0334 |\n'
             '<!-- reproduce:t end -->\n')
    assert _reported(block + '1152 um, 9.60x, 174 ms, 0.0334\n') == []
    # Rounded quotes need three significant digits; a figure of another value is no quote.
    assert _reported(block + '9.6x, 1153 um, 0.033\n') == [(4, '9.6x'), (4, '1153 um'),
                                                           (4, '0.033')]
    # ... and only the same page's blocks count.
    assert _reported('1152 um\n') == [(1, '1152 um')]


def test_given_figures_are_the_numbers_of_the_pages_comments():
    assert given_figures('<!-- given figures: 14.04 mm the step; 9.3 at 11 000 samples -->') \
        == {'14.04', '9.3', '11 000'}
    page = '<!-- given figures: 14.04 mm the step -->\nA 14.04 mm step, 14.05 mm later.\n'
    assert _reported(page) == [(2, '14.05 mm')]


def test_commands_in_code_blocks_are_arguments_their_output_is_figures():
    page = ('Run:\n\n    make bench   # 22.7 min\n    python -m bench.volume --kills 100 0.25\n'
            '    BENCH_DURATION_S=30 make bench\n    ros2 param set /x gain 800.0\n\n'
            'Output:\n\n    rate 0.999   round trip 371.4 us\n')
    assert _reported(page) == [(3, '22.7 min'), (10, '0.999'), (10, '371.4 us')]


def test_the_three_ways_to_write_a_label():
    assert labels('(measured 2026-12-24 16:43 UTC, `make soak`, idle)') \
        == [('2026-12-24', 'make soak')]
    assert labels('(about 25 s; measured 2026-12-12 on a fresh\n   machine, `make build`)') \
        == [('2026-12-12', 'make build')]
    assert labels('(`scripts/soak.sh --duration 600`, 12:30 UTC; measured 2026-12-24)') \
        == [('2026-12-24', 'scripts/soak.sh --duration 600')]
    assert labels('`make soak` pinned (measured 2026-12-24, 16:43 UTC)') \
        == [('2026-12-24', 'make soak')]
    # A date without a command, a command without the word: no label.
    assert labels('(2026-12-24, `make soak`)') == labels('(measured 2026-12-24)') == []


def test_a_label_whose_date_is_no_date_is_reported():
    found = check('Round trip 371.4 us (measured 2026-13-45, `make bench`).\n')
    assert [(f.line, f.text) for f in found] == [(1, '2026-13-45')]


def test_marker_pairs_are_checked():
    page = '\n'.join([
        '<!-- reproduce:a begin -->', '<!-- reproduce:a end -->',       # fine
        '<!-- reproduce:b begin -->', '<!-- reproduce:c begin -->',     # c nested in b
        '<!-- reproduce:b end -->',
        '<!-- reproduce:d end -->',                                     # never began
        '<!-- reproduce:e begin -->', '<!-- reproduce:f end -->',       # another name
        '<!-- reproduce:a begin -->', '<!-- reproduce:a end -->',       # a second block a
        '`<!-- reproduce:g begin -->` in a code span is text',
        '<!-- params:plant_sim -->', '<!-- /params:plant_sim -->',     # fine
        '<!-- force_identification results: begin -->',               # never ends
    ])
    spans, problems = markers(page)
    assert [(begin, end, name) for begin, end, name in spans] == [
        (1, 2, 'reproduce:a'), (3, 5, 'reproduce:b'), (9, 10, 'reproduce:a'),
        (12, 13, 'params:plant_sim')]
    assert [(p.line, p.text, p.why.split(' ')[0]) for p in problems] == [
        (4, 'reproduce:c', 'begins'), (6, 'reproduce:d', 'ends'), (8, 'reproduce:f', 'ends'),
        (9, 'reproduce:a', 'a'), (14, 'force_identification results', 'begins')]


def test_the_pages_of_the_sources_values_are_not_read():
    assert unlabelled_figures('ct = 3.5e-12 (m^3/s)/Pa\n', 'docs/references.md') == []
    assert set(NOT_MEASURED_PAGES) <= {str(p.relative_to(REPO)) for p in (REPO / 'docs').glob('*')}


@pytest.mark.parametrize('page', ['README.md', 'docs/performance.md', 'docs/safety.md'])
def test_the_real_pages_fail_without_their_labels(page):
    text = (REPO / page).read_text()
    unlabelled = re.sub(r'measured (\d{4}-\d{2}-\d{2})', r'\1', text)
    assert unlabelled != text and unlabelled_figures(unlabelled, page)


def test_every_figure_in_readme_and_docs_is_generated_or_labelled():
    found = check_repository()
    assert not found, ('figures without their label (write "(measured YYYY-MM-DD, `command`)", '
                       'or generate them; CONTRIBUTING.md, "Figures in the docs"):\n'
                       + '\n'.join(map(str, found)))
