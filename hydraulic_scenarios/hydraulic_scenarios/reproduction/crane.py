"""Reproduction of the loader-crane paper: the runs, and the doc blocks made from their results.

``RUNS``: the scenario command lines (executables of ``hydraulic_scenarios``, argument lists);
``{out}`` in an argument stands for the output directory the runs share, and each run writes
into its own subdirectory of it (:func:`command_lines` substitutes it). ``render(out_dir)``
reads only those subdirectories' ``metrics.json`` and returns the markdown blocks of
``docs/reproduction/crane.md`` by name (``<!-- reproduce:NAME begin -->`` ...
``<!-- reproduce:NAME end -->``). ``FIGURES``: the plots the page shows, as
``docs/images/<name>`` <- ``<run subdirectory>/<file>`` (copied from the runs' outputs).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

__all__ = ['FIGURES', 'RUNS', 'command_lines', 'render']

_LOADER = ['--plant', 'crane_preset:=loader_crane']

RUNS: list[list[str]] = [
    ['crane_scenario', 'table1', '--no-progress', '--out', '{out}/table1_default'],
    ['crane_scenario', 'table1', *_LOADER, '--no-progress', '--out', '{out}/table1_loader_crane'],
    ['crane_scenario', 'track', '--compare', '--no-progress', '--out', '{out}/track_default'],
    ['crane_scenario', 'track', '--compare', *_LOADER, '--no-progress',
     '--out', '{out}/track_loader_crane'],
    ['crane_scenario', 'ramp', *_LOADER, '--beside-default', '--no-progress',
     '--out', '{out}/ramp'],
    ['crane_study', '--plants', '20', '--seed', '1', '--out', '{out}/study'],
]

FIGURES: dict[str, str] = {
    'crane_tracking_loader_crane.png': 'track_loader_crane/tracking.png',
    'crane_ramp.png': 'ramp/ramp.png',
    'crane_study.png': 'study/study.png',
}


def command_lines(out_dir: Path) -> list[list[str]]:
    """:data:`RUNS` with ``{out}`` replaced by ``out_dir``."""
    return [[argument.replace('{out}', str(out_dir)) for argument in run] for run in RUNS]


def _load(out_dir: Path, name: str) -> dict:
    with open(Path(out_dir) / name / 'metrics.json') as stream:
        return json.load(stream)


def _pct(value: float) -> str:
    return f'{100.0 * value:+.1f} %'


def _mm(value: float) -> str:
    return f'{1e3 * value:.2f} mm'


def _table_one(metrics: dict) -> str:
    fits, paper = metrics['fits'], metrics['paper']
    lines = ['| parameter | 0.2 Hz: ours | paper | 0.1 Hz: ours | paper |',
             '|---|---|---|---|---|']
    for key, label, digits in (('gain', 'K [m/s]', 4), ('dead_time_s', 'Td [s]', 3),
                               ('dead_zone_width', 'W', 3)):
        cells = [f'{fits[f][key]:.{digits}f} | {paper[f][key]:.{digits}f}' for f in ('0.2', '0.1')]
        lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    lines.append('| Td(0.1 Hz) - Td(0.2 Hz) | {:+.3f} s | {:+.3f} s | | |'.format(
        fits['0.1']['dead_time_s'] - fits['0.2']['dead_time_s'],
        paper['0.1']['dead_time_s'] - paper['0.2']['dead_time_s']))
    for f in ('0.2', '0.1'):
        quality = fits[f]['quality']
        lines.append(f'| verdict {f} Hz | {fits[f]["verdict"]}: residual '
                     f'{_mm(quality["residual_rms_m"])} = {quality["residual_to_noise_ratio"]:.1f}'
                     f' x floor {_mm(quality["noise_floor_m"])} | | | |')
    return '\n'.join(lines)


def _cross_validation(default: dict, loader: dict) -> str:
    lines = ['| plant | model from -> record | prediction RMS | x noise floor | the record\'s own '
             'fit | prediction / own fit |', '|---|---|---|---|---|---|']
    for label, metrics in (('default', default), ('loader_crane', loader)):
        for key, check in metrics['cross_validation'].items():
            source, target = key.split('->')
            lines.append(f'| {label} | {source} Hz -> {target} Hz | '
                         f'{_mm(check["prediction_rms_m"])} | '
                         f'{check["prediction_to_noise_ratio"]:.1f} | '
                         f'{_mm(check["own_residual_rms_m"])} | '
                         f'{check["prediction_to_own_residual_ratio"]:.2f} |')
    return '\n'.join(lines)


def _tracking(default: dict, loader: dict) -> str:
    lines = ['| plant | FB only: peak error | FF + FB: peak error | reduction (true stroke) | '
             'reduction (encoder) | paper |', '|---|---|---|---|---|---|']
    for label, metrics in (('default', default), ('loader_crane', loader)):
        fb, ff = (next(r for r in metrics['runs'] if r['feedforward_enabled'] == enabled)
                  for enabled in (False, True))
        lines.append(f'| {label} | {_mm(fb["peak_error_true_m"])} | '
                     f'{_mm(ff["peak_error_true_m"])} | '
                     f'{metrics["peak_error_reduction_true_pct"]:.0f} % | '
                     f'{metrics["peak_error_reduction_measured_pct"]:.0f} % | '
                     f'about {metrics["paper_peak_error_reduction_pct"]:.0f} % |')
    return '\n'.join(lines)


def _ramp(metrics: dict) -> str:
    first = next(iter(metrics['runs'].values()))
    lines = [f'Ramp {first["amplitude"]:g} over {first["duration_s"]:g} s '
             f'({first["ramp_rate_per_s"]:.3g} per s) from rest; onset: the true stroke moved '
             f'{first["onset_threshold_m"] * 1e3:g} mm.', '',
             '| plant | breakaway force | true W/2 | onset: u = | a minimal-model joint: u = | '
             'beyond it | onset on the encoder (> 1 mm): u = |', '|---|---|---|---|---|---|---|']
    for label, run in metrics['runs'].items():
        onset = run.get('onset_input_true')
        encoder = run.get('onset_input_encoder')
        name = ', '.join(f'{k}:={v}' for k, v in run.get('plant', {}).items()) or 'default'
        lines.append(f'| {name} | {run["breakaway_force_n"]:.0f} N | '
                     f'{run["true_half_dead_zone"]:.3f} | '
                     + (f'{onset:.3f}' if onset is not None else 'never')
                     + f' | {run["minimal_model_onset_input"]:.3f} | '
                     + (f'{run["onset_beyond_minimal_model"]:+.3f}' if onset is not None else '-')
                     + ' | ' + (f'{encoder:.3f}' if encoder is not None else 'never') + ' |')
    return '\n'.join(lines)


def _study(metrics: dict) -> str:
    summary = metrics['summary']
    labels = {'gain_rel': ('K error', _pct), 'dead_time_s': ('Td - aggregated lag',
                                                             lambda v: f'{1e3 * v:+.0f} ms'),
              'dead_zone_width_rel': ('W error', _pct),
              'gain_extend_rel': ('K+ (extending) error', _pct),
              'gain_retract_rel': ('K- (retracting) error', _pct)}
    lines = [f'{summary["plants"]} plants (seed {metrics["seed"]}), {metrics["periods"]} '
             f'periods at {metrics["frequency_hz"]:g} Hz, amplitude {metrics["amplitude"]:g}; '
             f'{summary["identified"]} identified, '
             + ', '.join(f'**{n} {k}**' for k, n in summary['verdict_counts'].items())
             + f'; residual / noise floor {summary["residual_to_noise_ratio"]["min"]:.1f} .. '
               f'{summary["residual_to_noise_ratio"]["max"]:.1f}; '
               f'{metrics["wall_time_s"] / 60:.0f} min wall.', '',
             '| error over the plants | mean | RMS | min | max |', '|---|---|---|---|---|']
    for key, stats in summary['errors'].items():
        if not stats.get('count'):
            continue
        label, form = labels.get(key, (key, lambda v: f'{v:+.3g}'))
        lines.append(f'| {label} | {form(stats["mean"])} | {form(stats["rms"]).lstrip("+")} | '
                     f'{form(stats["min"])} | {form(stats["max"])} |')
    if metrics.get('ranges'):
        lines += ['', 'Drawn uniformly (per plant, from the seed):', '',
                  '| quantity | range | why |', '|---|---|---|']
        for row in metrics['ranges']:
            span = (f'P(true) = {row["low"]:g}' if row['high'] is None
                    else f'{row["low"]:g} .. {row["high"]:g}')
            lines.append(f'| `{row["field"]}` | {span} | {row["why"]} |')
    lines += ['', '| plant | K true | K est. | Td true | Td est. | W true | W est. | model: '
              'verdict | residual / floor |', '|---|---|---|---|---|---|---|---|---|']
    for plant in metrics['plants']:
        if 'comparison' not in plant:
            lines.append(f'| {plant["index"]} | failed: {plant.get("error", "?")} |||||||| ')
            continue
        t, e, c = plant['truth'], plant['estimate'], plant['comparison']
        ratio = c['residual_to_noise_ratio']
        lines.append(f'| {plant["index"]} | {t["gain"]:.4f} | {e["gain"]:.4f} | '
                     f'{t["dead_time_s"]:.3f} | {e["dead_time_s"]:.3f} | '
                     f'{t["dead_zone_width"]:.3f} | {e["dead_zone_width"]:.3f} | '
                     f'{c["model"]}: {c["verdict"]} | '
                     + (f'{ratio:.1f}' if ratio is not None and math.isfinite(ratio) else '-')
                     + ' |')
    return '\n'.join(lines)


def render(out_dir: Path) -> dict[str, str]:
    """The doc blocks by name, from the runs' ``metrics.json`` under ``out_dir``."""
    out_dir = Path(out_dir)
    default, loader = _load(out_dir, 'table1_default'), _load(out_dir, 'table1_loader_crane')
    return {
        'crane_table1_default': _table_one(default),
        'crane_table1_loader_crane': _table_one(loader),
        'crane_cross_validation': _cross_validation(default, loader),
        'crane_tracking': _tracking(_load(out_dir, 'track_default'),
                                    _load(out_dir, 'track_loader_crane')),
        'crane_ramp': _ramp(_load(out_dir, 'ramp')),
        'crane_study': _study(_load(out_dir, 'study')),
    }
