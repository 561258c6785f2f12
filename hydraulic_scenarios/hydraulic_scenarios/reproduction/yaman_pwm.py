"""Yaman (2024): the runs behind docs/reproduction/yaman_pwm.md, and its tables.

The gain chain Kp = 20 (V/V, ADC counts to DAC counts) -> DAC volts -> servo amplifier Ga
[A/V] -> mean coil current, with the PWM carrier switching the coil between +-H/2:

* ``identified``: the old default, Ga = 1.145 mA/V identified from the 70 ms piston time
  constant (below the amplifier's stated 5-190 mA/V), pulses at the rated +-13.25 mA;
* ``range_rated``: Ga = 5 mA/V, the lowest the amplifier allows, pulses at +-13.25 mA - every
  parameter as stated;
* ``range_fitted``: Ga = 5 mA/V and the one unknown, the pulse height at the coil, fitted to
  Fig. 14's 100 Hz band (80 um); 50 and 200 Hz are then the validation;
* ``range_fitted_single_rod`` / ``range_step_single_rod``: ``range_fitted`` and the Ga = 5 mA/V
  piston step with the plant's single-rod cylinders (445 / 318 mm^2, two chamber pressures)
  instead of Table 1's one 269 mm^2 area, nothing refitted: what the areas alone change.

Each configuration runs ``pwm_scenario``'s pulse study (force step to 20 N, band of the last
2 s of 4 s); the two stated-range configurations with the rated pulses also run the piston
step (Fig. 11/12). :func:`render` reads only the runs' ``metrics.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ['RUNS', 'render', 'RANGE_GAIN_A_PER_V', 'FITTED_PULSE_AMPLITUDE_A']

#: The lowest gain of the amplifier's stated 5-190 mA/V range [A/V].
RANGE_GAIN_A_PER_V = 0.005
#: Half pulse height at the coil fitted to Fig. 14's 100 Hz band (80 um) [A], with Ga = 5 mA/V:
#: the best of a scan through the graph (100 Hz band: 0.93 / 1.0 / 1.1 / 1.2 / 1.36 / 2.0 mA ->
#: 137 / 156 / 98 / 117 / 117 / 176 um; not monotonic, the loop limit-cycles and the band is a
#: few LVDT counts of 19.5 um). One fit; with Ga = 5 mA/V it is a pulse of +-0.22 V at the DAC.
FITTED_PULSE_AMPLITUDE_A = 1.1e-3

_GA = ['--amplifier-gain', f'{RANGE_GAIN_A_PER_V:g}']
#: Fig. 14's pulse frequencies (10 Hz, no equilibrium in the paper, only in the old run).
_PAPER_FREQUENCIES = ['--pulse-frequencies', '50,100,200']
RUNS = [
    ['pwm_scenario', '--study', 'pulse', '--out', '{out}/identified', '--no-progress'],
    ['pwm_scenario', '--study', 'step', '--out', '{out}/identified_step', '--no-progress'],
    ['pwm_scenario', '--study', 'pulse', *_GA, *_PAPER_FREQUENCIES, '--out', '{out}/range_rated',
     '--no-progress'],
    ['pwm_scenario', '--study', 'step', *_GA, '--out', '{out}/range_step', '--no-progress'],
    ['pwm_scenario', '--study', 'pulse', *_GA, *_PAPER_FREQUENCIES, '--pulse-amplitude',
     f'{FITTED_PULSE_AMPLITUDE_A:g}', '--out', '{out}/range_fitted', '--no-progress'],
    ['pwm_scenario', '--study', 'pulse', *_GA, *_PAPER_FREQUENCIES, '--pulse-amplitude',
     f'{FITTED_PULSE_AMPLITUDE_A:g}', '--single-rod', '--out', '{out}/range_fitted_single_rod',
     '--no-progress'],
    ['pwm_scenario', '--study', 'step', *_GA, '--single-rod', '--out',
     '{out}/range_step_single_rod', '--no-progress'],
]

CONFIGURATIONS = (
    ('identified', 'Ga 1.145 mA/V (identified, outside the range), pulses +-13.25 mA',
     'old default'),
    ('range_rated', 'Ga 5 mA/V, pulses +-13.25 mA (all as stated)', 'prediction'),
    ('range_fitted', f'Ga 5 mA/V, pulses +-{FITTED_PULSE_AMPLITUDE_A * 1e3:g} mA (fitted)',
     'fit at 100 Hz, prediction at 50 / 200 Hz'),
    ('range_fitted_single_rod', f'Ga 5 mA/V, pulses +-{FITTED_PULSE_AMPLITUDE_A * 1e3:g} mA, '
     'single-rod 445 / 318 mm^2', 'the fit above, areas changed (not refitted)'),
)
PAPER_MARGINAL_STABILITY_S = 8.0


def _load(out_dir: Path, run: str) -> dict:
    return json.loads((out_dir / run / 'metrics.json').read_text())


def _pulse_table(out_dir: Path) -> str:
    rows = ['| configuration | kind | 10 Hz [um] | 50 Hz [um] (paper 120) | 100 Hz [um] (paper 80) '
            '| 200 Hz [um] (paper 50) | within 2x at 50-200 Hz | settles at 50 / 100 / 200 Hz '
            '[s] (paper ~8) |', '|---|---|---|---|---|---|---|---|']
    for run, label, kind in CONFIGURATIONS:
        pulse = _load(out_dir, run)['pulse']['variants']['paper_p']['rows']
        by_frequency = {row['pulse_frequency_hz']: row for row in pulse}
        cells, ratios, settles = [], [], []
        for frequency in (10.0, 50.0, 100.0, 200.0):
            row = by_frequency.get(frequency)
            if row is None:
                cells.append('-')
                continue
            text = f'{row["band_um"]:.0f}'
            if row['paper_band_um']:
                ratios.append(row['band_um'] / row['paper_band_um'])
                text += f' ({ratios[-1]:.2f}x)'
                settle = row['settling_time_s']
                settles.append('never' if settle is None else f'{settle:.2f}')
            cells.append(text)
        within = bool(ratios) and all(0.5 <= ratio <= 2.0 for ratio in ratios)
        rows.append(f'| {label} | {kind} | {" | ".join(cells)} | '
                    f'{"yes" if within else "**no**"} | {" / ".join(settles)} |')
    return '\n'.join(rows)


def _step_table(out_dir: Path) -> str:
    rows = ['| configuration | kind | pulse frequency | tau63 [ms] (paper 65-75) | in range | '
            'piston band [mm] (paper) |', '|---|---|---|---|---|---|']
    for run, label, kind in (
            ('identified_step', 'Ga 1.145 mA/V (identified from tau = 70 ms)',
             'built in by calibration'),
            ('range_step', 'Ga 5 mA/V (stated range)', 'prediction'),
            ('range_step_single_rod', 'Ga 5 mA/V, single-rod 445 / 318 mm^2', 'prediction')):
        step = _load(out_dir, run)['step']
        for row in step['rows']:
            tau = row['time_constant_s']
            paper = row['paper_band_mm']
            rows.append(f'| {label} | {kind} | {row["pulse_frequency_hz"]:g} Hz | '
                        + ('not reached' if tau is None else f'{tau * 1e3:.1f}')
                        + f' | {"yes" if row["in_paper_range"] else "no"} | '
                        f'{row["band_mm"]:.2f}' + (f' ({paper:g})' if paper else '') + ' |')
    return '\n'.join(rows)


def render(out_dir: Path) -> dict[str, str]:
    """The page's blocks from the runs' metrics.json under ``out_dir``."""
    out_dir = Path(out_dir)
    return {'pulse': _pulse_table(out_dir), 'step': _step_table(out_dir)}
