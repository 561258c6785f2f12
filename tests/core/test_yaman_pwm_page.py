"""docs/reproduction/yaman_pwm.md: its figures from the committed run are that run's.

The page's generated blocks (``reproduce:pulse``, ``reproduce:step``) are rendered by
``hydraulic_scenarios.reproduction.yaman_pwm.render`` from the ``metrics.json`` of seven
``pwm_scenario`` runs under ``out/reproduction/yaman_pwm/``, which are not committed: checking
them means running the simulations (``reproduce yaman_pwm``, about 11 min). What is committed is
the earlier complete run, before the plant's physical limits
(``docs/reproduction/yaman_pwm/{pulse,disturbance,step}.json``): the page's disturbance table
and the variants it quotes from that run must print its values.
"""

from __future__ import annotations

import json
import re

import pytest
from page_figures import DOCS, states, table_rows

PAGE = (DOCS / 'reproduction' / 'yaman_pwm.md').read_text()
RUN = DOCS / 'reproduction' / 'yaman_pwm'


def _section(heading: str) -> str:
    start = PAGE.index(f'\n## {heading}')
    end = PAGE.find('\n## ', start + 1)
    return PAGE[start:end if end >= 0 else None]


def _run(study: str) -> dict:
    return json.loads((RUN / f'{study}.json').read_text())


def test_the_disturbance_table_is_the_committed_runs():
    variants = _run('disturbance')['variants']
    rows = table_rows(_section('Disturbance rejection'))
    assert [row[0] for row in rows] == list(variants)
    for row in rows:
        variant = variants[row[0]]
        assert len(row) == len(variant['rows']) + 3, row
        for printed, measured in zip(row[1:], variant['rows']):
            assert states(printed, measured['ratio']), (row[0], measured['frequency_hz'])
        assert states(row[-2].removesuffix(' Hz'), variant['breakdown_hz']), row[0]
        assert states(row[-1].removesuffix(' Hz'), variant['half_rejection_hz']), row[0]


@pytest.mark.parametrize('variant, before', [
    ('pulse_amplitude_1ma', 'the bands are'), ('three_level_pwm', 'narrows the band** to')])
def test_the_quoted_pulse_bands_are_the_committed_runs(variant, before):
    printed = re.search(rf'{re.escape(before)}\s+(\d+) / (\d+) / (\d+) um at 50 / 100 / 200 Hz',
                        PAGE)
    assert printed, f'{variant}: no bands at 50 / 100 / 200 Hz after {before!r}'
    bands = {row['pulse_frequency_hz']: row['band_um']
             for row in _run('pulse')['variants'][variant]['rows']}
    for text, frequency in zip(printed.groups(), (50.0, 100.0, 200.0)):
        assert states(text, bands[frequency]), (variant, frequency)
