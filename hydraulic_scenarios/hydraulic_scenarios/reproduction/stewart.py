"""Stewart platform (thesis ch. 3-4): the reproduction runs and the blocks of
``docs/reproduction/stewart.md`` rendered from their ``metrics.json``.

``RUNS`` lists one ``stewart_scenario`` command line per run, as an argument list. Placeholder
convention: every argument may contain ``{out}``, which the driver (``ros2 run
hydraulic_scenarios reproduce stewart``) replaces by its out directory (``str.format`` style:
``arg.format(out=out_dir)``); each run writes into its own subdirectory ``{out}/<name>``, named
as in :data:`RUN_NAMES`. :func:`render` then reads ``<out_dir>/<name>/metrics.json`` and only
those, and returns the markdown block of each ``<!-- reproduce:NAME begin -->`` ...
``<!-- reproduce:NAME end -->`` pair in the doc, by ``NAME``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from hydraulic_controllers.core.stewart_backstepping import steady_heave_error

__all__ = ['RUNS', 'RUN_NAMES', 'THESIS', 'render']

_AXES = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')


def _run(name: str, *arguments: str) -> list[str]:
    return ['stewart_scenario', *arguments, '--out', '{out}/' + name, '--no-progress']


#: name -> command line; the order is the order they run in.
_RUN_TABLE = {
    # Headline: plant != model (PLANT_MISMATCH), sensor noise, gains by the oil-column rule.
    'mismatch_tracking': _run('mismatch_tracking', '--experiment', 'tracking',
                              '--plant', 'mismatch', '--gains', 'oil_column'),
    'mismatch_pitch': _run('mismatch_pitch', '--experiment', 'pitch', '--plant', 'mismatch',
                           '--gains', 'oil_column'),
    # Labelled variants: the plant is the model (same gains, same noise) ...
    'matched_tracking': _run('matched_tracking', '--experiment', 'tracking',
                             '--plant', 'matched', '--gains', 'oil_column'),
    'matched_pitch': _run('matched_pitch', '--experiment', 'pitch', '--plant', 'matched',
                          '--gains', 'oil_column'),
    # ... the mismatch without its valve-gain error (how much of the error that is) ...
    'mismatch_exact_valve': _run('mismatch_exact_valve', '--experiment', 'tracking',
                                 '--plant', 'mismatch', '--plant-servo-gain', '0.1',
                                 '--gains', 'oil_column'),
    # ... and z under a 200 kg plant (model 150 kg), the thesis' law vs integral action.
    'heavy_thesis_law': _run('heavy_thesis_law', '--experiment', 'tracking', '--plant',
                             'matched', '--plant-mass', '200', '--gains', 'thesis_law'),
    'heavy_integral': _run('heavy_integral', '--experiment', 'tracking', '--plant', 'matched',
                           '--plant-mass', '200', '--gains', 'oil_column'),
}
RUN_NAMES = tuple(_RUN_TABLE)
RUNS = list(_RUN_TABLE.values())

#: The thesis' figures (section 4.3, Figs. 4.5, 4.6; section 4.4.1, Fig. 4.8) [m, rad, s].
THESIS = {'tracking': {'x': 0.004, 'y': 0.005, 'z': 0.0, 'roll': 0.03, 'pitch': 0.03,
                       'yaw': 0.01},
          'estimation_s': 0.1, 'observer_vs_newton_raphson_rad': 0.01}


def _load(out_dir: Path, name: str) -> dict:
    path = Path(out_dir) / name / 'metrics.json'
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f'{path}: missing; run {name!r} of RUNS first') from None


def _value(value: float | None, scale: float, digits: int) -> str:
    if value is None or not math.isfinite(value):
        return 'never' if value is None else '-'
    return f'{value * scale:.{digits}f}'


def _seconds(value: float | None) -> str:
    return 'never' if value is None else f'{value:.3f} s'


def _recorded(metrics: dict) -> str:
    expected = round(metrics['scenario']['duration_s'] * 1000.0) + 1
    return f'{metrics["samples"]} of {expected}'


def _conditions(runs: dict) -> str:
    head = runs['mismatch_tracking']
    model = head['conditions']['model']
    plant = head['scenario']['plant_parameters']
    rule = head['conditions']['gain_rule']
    scenario = head['scenario']
    rows = [
        ('mass', f'{model["mass_kg"]:g} kg', f'{plant["stewart_platform_mass_kg"]:g} kg'),
        ('inertia (principal)', ' / '.join(f'{v:g}' for v in model['inertia_kg_m2'])
         + ' kg m^2', ' / '.join(f'{v:g}' for v in plant['stewart_platform_inertia_kg_m2'])
         + ' kg m^2'),
        ('valve gain ka', f'{model["servo_gain_m_per_a"]:g} m/A',
         f'{plant["stewart_servo_gain_m_per_a"]:g} m/A'),
        ('platform joint radius', f'{model["platform_radius_m"] * 1e3:.1f} mm',
         f'{plant["stewart_platform_radius_m"] * 1e3:.1f} mm'),
        ('base joints of a pair, half azimuth',
         f'{math.degrees(model["base_half_angle_rad"]):.2f} deg',
         f'{math.degrees(plant["stewart_base_half_angle_rad"]):.2f} deg'),
    ]
    lines = ['| | model (observer, controller) | headline plant |', '|---|---|---|']
    lines += [f'| {a} | {b} | {c} |' for a, b, c in rows]
    gains = scenario['controller_parameters']
    lines += [
        '',
        f'Sensor noise (standard deviations, every run): LVDT '
        f'{scenario["leg_length_noise_m"] * 1e6:g} um, force {scenario["force_noise_n"]:g} N, '
        f'chamber pressures {scenario["pressure_noise_pa"] * 1e-3:g} kPa. Gains by the rule '
        f'(`oil_column_gains`): slowest oil-column mode at q = '
        f'{rule["posture"]} omega_h = {rule["oil_column_rad_s"]:.1f} rad/s, so K_tau = '
        f'{gains["k_tau"]:.1f} 1/s and every axis at a triple pole -omega_h / '
        f'{rule["ratio"]:g} = -{rule["omega_rad_s"]:.1f} rad/s: Kp = '
        f'{gains["kp"][0]:.0f} N/m (x y z), {gains["kp"][3]:.0f} / {gains["kp"][5]:.0f} N m/rad '
        f'(roll pitch / yaw), Kd = {gains["kd"][0]:.0f} N s/m, lam = {gains["lam"][0]:.2f} 1/s,'
        f' Ki = {gains["ki"][0]:.0f} N/(m s).']
    return '\n'.join(lines)


def _tracking(runs: dict) -> str:
    columns = [('mismatch_tracking', 'headline: mismatch + noise'),
               ('matched_tracking', 'variant: plant = model, noise'),
               ('mismatch_exact_valve', 'variant: mismatch, exact valve gain')]
    lines = ['| max \\|error\\|, t >= 2 s | thesis (Fig. 4.5) | '
             + ' | '.join(label for _, label in columns) + ' |',
             '|---|---|' + '---|' * len(columns)]
    for axis in _AXES:
        linear = axis in ('x', 'y', 'z')
        scale, unit = (1e3, 'mm') if linear else (1e3, 'mrad')
        thesis = THESIS['tracking'][axis]
        thesis_text = 'converges to 0' if thesis == 0.0 else f'+-{thesis * scale:g} {unit}'
        cells = [_value(runs[name]['tracking']['max_abs_error'][axis], scale, 2) + f' {unit}'
                 for name, _ in columns]
        lines.append(f'| {axis} | {thesis_text} | ' + ' | '.join(cells) + ' |')
    cells = [_value(runs[name]['tracking']['mean_error']['z'], 1e3, 2) + ' mm'
             for name, _ in columns]
    lines.append('| z, mean | 0 | ' + ' | '.join(cells) + ' |')
    cells = []
    for name, _ in columns:
        force = runs[name]['force_tracking_leg_1']
        cells.append(f'rms {force["rms_error_n"]:.0f} N over {force["desired_range_n"][0]:.0f}'
                     f'..{force["desired_range_n"][1]:.0f} N')
    lines.append('| leg 1 force, actual - desired | Fig. 4.9(c) (rig) | '
                 + ' | '.join(cells) + ' |')
    lines.append('| samples recorded | - | '
                 + ' | '.join(_recorded(runs[name]) for name, _ in columns) + ' |')
    head = runs['mismatch_tracking']['tracking']['max_abs_error']
    ratios = ', '.join(f'{axis} {head[axis] / THESIS["tracking"][axis]:.2g}'
                       for axis in _AXES if THESIS['tracking'][axis])
    outside = [axis for axis in _AXES if THESIS['tracking'][axis]
               and not 1.0 / 3.0 <= head[axis] / THESIS['tracking'][axis] <= 3.0]
    verdict = ('met on every axis' if not outside else
               'missed on ' + ', '.join(outside) + ' (why: below the table)')
    lines += ['', f'Headline / thesis: {ratios}. Kind: **prediction** (nothing is fitted to '
              'the thesis\' figures: the gains come from the rule, the mismatch amounts are '
              'our choice). Aimed for: the thesis\' order of magnitude (within a factor 3 '
              f'either way), not a match: {verdict}.']
    return '\n'.join(lines)


def _estimation(runs: dict) -> str:
    lines = ['| observer (in the controller), 0.1 m start error in x and z | thesis (Fig. 4.6) '
             '| headline: mismatch + noise | variant: plant = model, noise |', '|---|---|---|---|']
    head, matched = runs['mismatch_tracking'], runs['matched_tracking']
    lines.append('| \\|x\\| and \\|z\\| error below 1 mm from | about 0.1 s | '
                 + ' | '.join(_seconds(m['estimation']['below_1mm_xz_from_s'])
                              for m in (head, matched)) + ' |')
    cells = []
    for m in (head, matched):
        worst = m['estimation']['max_abs_error_after_0_2_s']
        cells.append(f'{max(worst[a] for a in ("x", "y", "z")) * 1e3:.2f} mm / '
                     f'{max(worst[a] for a in ("roll", "pitch", "yaw")) * 1e3:.2f} mrad')
    lines.append('| largest error after 0.2 s, translation / rotation | - | '
                 + ' | '.join(cells) + ' |')
    lines += ['', 'Kind: **built in by a calibration**: the thesis\' eigenvalues are garbled '
              '("-[15 3 32]") and we read them as -3 x [15, 32] because that reading gives '
              'its 0.1 s. Aimed for: 0.1 s within 20 %.']
    return '\n'.join(lines)


def _observer_vs_newton_raphson(runs: dict) -> str:
    lines = ['| 0.0873 rad, 2 rad/s pitch oscillation, t >= 0.2 s | thesis (Fig. 4.8, rig) | '
             'headline: mismatch + noise | variant: plant = model, noise |',
             '|---|---|---|---|']
    head, matched = runs['mismatch_pitch'], runs['matched_pitch']
    pick = [m['observer_vs_newton_raphson'] for m in (head, matched)]
    rows = [('max \\|observer - NR\\|, pitch', '~0.01 rad',
             [_value(c['max_abs_difference_after_0_2_s'].get('pitch'), 1e3, 2) + ' mrad'
              for c in pick]),
            ('max \\|observer - truth\\|, pitch', '-',
             [_value(c['observer_max_abs_error_after_0_2_s']['pitch'], 1e3, 2) + ' mrad'
              for c in pick]),
            ('max \\|NR - truth\\|, pitch', '-',
             [_value(c['newton_raphson_max_abs_error'].get('pitch'), 1e3, 2) + ' mrad'
              for c in pick]),
            ('max \\|observer - truth\\|, z', '-',
             [_value(c['observer_max_abs_error_after_0_2_s']['z'], 1e3, 2) + ' mm'
              for c in pick]),
            ('max \\|NR - truth\\|, z', '-',
             [_value(c['newton_raphson_max_abs_error'].get('z'), 1e3, 2) + ' mm' for c in pick]),
            ('NR failures / observer invalid after 0.2 s', '-',
             [f'{c["newton_raphson_failures"]} / {c["observer_invalid_after_0_2_s"]}'
              for c in pick]),
            ('samples recorded', '-', [_recorded(m) for m in (head, matched)])]
    lines += [f'| {a} | {b} | ' + ' | '.join(c) + ' |' for a, b, c in rows]
    lines += ['', 'Kind: **prediction** for our simulated plant; the thesis\' figure is a '
              'rig measurement whose parametric errors we do not know, so no tolerance is '
              'aimed for beyond the order of magnitude.']
    return '\n'.join(lines)


def _gravity(runs: dict) -> str:
    heavy = runs['heavy_thesis_law']
    lines = [f'| z, {heavy["scenario"]["plant_parameters"]["stewart_platform_mass_kg"]:g} kg '
             f'plant on the {heavy["conditions"]["model"]["mass_kg"]:g} kg model (t >= 2 s) | '
             'predicted steady error | mean | max \\|error\\| |', '|---|---|---|---|']
    for name, label in (('heavy_thesis_law', 'thesis\' law (4.14): gravity by the model\'s G '
                         'only, no integral'),
                        ('heavy_integral', 'with integral action (the rule\'s triple pole)')):
        metrics = runs[name]
        conditions, scenario = metrics['conditions'], metrics['scenario']
        gains = scenario['controller_parameters']
        integral = max(gains['ki']) > 0.0
        predicted = steady_heave_error(
            scenario['plant_parameters']['stewart_platform_mass_kg'],
            conditions['model']['mass_kg'], gains['kp'][2], gains['kd'][2], gains['lam'][2],
            conditions['observer_eigenvalues_per_s'], integral=integral,
            gravity_m_s2=conditions['model']['gravity_m_s2'],
            integral_limit_n=gains['integral_limit'][2])
        if integral:
            label += f', clamped at {gains["integral_limit"][2]:.0f} N'
        lines.append(f'| {label}, Kp_z = {gains["kp"][2]:.0f} N/m | {predicted * 1e3:.2f} mm | '
                     f'{metrics["tracking"]["mean_error"]["z"] * 1e3:.2f} mm | '
                     f'{metrics["tracking"]["max_abs_error"]["z"] * 1e3:.2f} mm |')
    lines += ['', 'Predicted by `steady_heave_error` (the law and the observer linearised at '
              'rest: the weight the model lacks, and the observer reading it as an '
              'acceleration, which biases its velocity estimate by k1 a / k2 and its '
              'position by a / k2; an integral at its clamp carries only the clamp). Kind: '
              '**prediction** (no fit). Aimed for: the mean within '
              '10 % of the prediction (for the thesis\' law; Table 4.2 moves the platform, '
              'the prediction is for rest).']
    return '\n'.join(lines)


def render(out_dir: Path) -> dict[str, str]:
    """Markdown blocks by name, from ``<out_dir>/<run>/metrics.json`` of every run in RUNS."""
    runs = {name: _load(out_dir, name) for name in RUN_NAMES}
    return {'conditions': _conditions(runs), 'tracking': _tracking(runs),
            'estimation': _estimation(runs),
            'observer_vs_newton_raphson': _observer_vs_newton_raphson(runs),
            'gravity': _gravity(runs)}
