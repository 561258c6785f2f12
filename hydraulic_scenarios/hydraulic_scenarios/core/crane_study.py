"""The crane identification over randomly drawn realistic plants (ROS-free part of ``crane_study``).

Each plant is drawn, from one seed, out of ranges around the ``loader_crane`` preset
(:data:`hydraulic_plant_sim.core.crane_joint.LOADER_CRANE_REALISM` on the ``crane_joint``
defaults); :data:`PLANT_RANGES` lists every drawn quantity, its range and why. The truth of a
plant is what its configuration implies for the minimal model: the gain extending and
retracting, the dead zone, and the linear residual dynamics' lag at the excitation frequency
(:meth:`CraneJointConfig.aggregated_lag_s`, plus the loop's 1 ms answer delay), which is what
``Td`` aggregates. Friction, stiction and the load-dependent gain have no minimal-model
counterpart: they are what the verdict should notice.

What is compared comes from the identification result as it reports itself (its ``as_dict()``):
``model`` (``'minimal'`` when the result does not name one), ``verdict``, the parameters, the
residual and the noise floor, so a result that chooses a richer model is counted under its own
name without a change here.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
from hydraulic_common.core.plotting import headless_pyplot
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig

__all__ = ['PLANT_RANGES', 'LOOP_DELAY_S', 'compare', 'draw_plants', 'plant_config',
           'plant_parameters', 'plot_study', 'summarise', 'truth']

#: The lockstep loop answers each sample 1 ms later (``lockstep_command_delay_s``): counted in Td.
LOOP_DELAY_S = 0.001

#: (config field, low, high, why). Uniform draws; ``stiction_force_n`` is drawn as a multiple of
#: the drawn Coulomb friction; ``load_dependent_gain`` is true with the probability given as
#: ``low`` (the preset has it on).
PLANT_RANGES = (
    ('no_load_gain_m_per_s', 0.032, 0.048, 'K0: +-20 % around 0.040 (another valve size)'),
    ('dead_zone_width', 0.35, 0.65, 'W: +-30 % around 0.5 (overlap of another spool)'),
    ('transport_delay_s', 0.030, 0.060, 'interface + valve electronics, 45 ms +-33 %'),
    ('valve_natural_frequency_hz', 3.5, 7.0, 'mobile proportional valves, 5 Hz nominal'),
    ('boom_weight_n', 48000.0, 72000.0, 'boom weight on the rod, 60 kN +-20 %'),
    ('payload_kg', 0.0, 500.0, 'payload at the tip (the reason to re-identify)'),
    ('viscous_friction_n_s_per_m', 0.7e5, 1.5e5, 'b, 1e5 N s/m: hydraulic-mode damping'),
    ('coulomb_friction_n', 1000.0, 3000.0, 'Fc, preset 2 kN: 0.5-1.5 % of the rated force'),
    ('stiction_force_n', 1.0, 2.0, 'Fs / Fc, preset 1.5'),
    ('area_ratio', 0.75, 1.0, 'annulus / piston as the valve sees it, preset 0.9 (a spool '
                              'partly matched to a 100/60 cylinder, 0.64 bare; our range)'),
    ('load_dependent_gain', 0.75, None, 'probability of no pressure compensator; preset: on'),
)


def draw_plants(count: int, seed: int) -> list[dict]:
    """``count`` plants as ``CraneJointConfig`` field values (``seed`` the encoder's too)."""
    if count < 1:
        raise ValueError(f'count must be >= 1, got {count}')
    rng = np.random.default_rng(seed)
    plants = []
    for index in range(count):
        fields: dict = {}
        for name, low, high, _why in PLANT_RANGES:
            if name == 'load_dependent_gain':
                fields[name] = bool(rng.uniform() < low)
            elif name == 'stiction_force_n':
                fields[name] = float(fields['coulomb_friction_n'] * rng.uniform(low, high))
            else:
                fields[name] = float(rng.uniform(low, high))
        fields['seed'] = int(seed * 1000 + index)
        plants.append(fields)
    return plants


def plant_config(fields: dict) -> CraneJointConfig:
    return CraneJointConfig(**fields)


def plant_parameters(fields: dict) -> dict:
    """The ``plant_sim`` parameters (``crane_<field>``) of a drawn plant."""
    return {f'crane_{name}': value for name, value in fields.items()}


def truth(fields: dict, frequency_hz: float) -> dict:
    """What the drawn plant implies for the minimal model (see the module notes)."""
    config = plant_config(fields)
    extend, retract = config.gain_m_per_s, config.retracting_gain_m_per_s
    return {
        'gain_extend': extend, 'gain_retract': retract,
        # The minimal model has one K: a sinusoid spends equal time in either direction.
        'gain': 0.5 * (extend + retract),
        'dead_zone_width': config.dead_zone_width,
        'dead_time_s': config.aggregated_lag_s(frequency_hz) + LOOP_DELAY_S,
        'hydraulic_natural_frequency_hz': config.hydraulic_natural_frequency_hz,
        'breakaway_force_n': config.breakaway_force_n,
    }


def compare(true: dict, estimate: dict) -> dict:
    """Errors of an identification result (its ``as_dict()``) against a plant's truth."""
    quality = estimate.get('quality') or {}
    errors = {
        'gain_rel': estimate['gain'] / true['gain'] - 1.0,
        'dead_time_s': estimate['dead_time_s'] - true['dead_time_s'],
        'dead_zone_width_rel': estimate['dead_zone_width'] / true['dead_zone_width'] - 1.0,
    }
    # A result that reports direction-dependent gains is compared per direction.
    for key in ('gain_extend', 'gain_retract'):
        if isinstance(estimate.get(key), (int, float)):
            errors[f'{key}_rel'] = estimate[key] / true[key] - 1.0
    return {
        'model': estimate.get('model', 'minimal'),
        'verdict': estimate.get('verdict', 'not assessed'),
        'success': bool(estimate.get('success', False)),
        'residual_rms_m': quality.get('residual_rms_m', estimate.get('residual_rms_m')),
        'noise_floor_m': quality.get('noise_floor_m'),
        'residual_to_noise_ratio': quality.get('residual_to_noise_ratio'),
        'ljung_box_p_value': quality.get('ljung_box_p_value'),
        'reason': quality.get('reason', ''),
        'errors': errors,
    }


def _stats(values: list[float]) -> dict:
    array = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if len(array) == 0:
        return {'count': 0}
    return {'count': int(len(array)), 'mean': float(array.mean()),
            'rms': float(math.sqrt(np.mean(array ** 2))), 'min': float(array.min()),
            'max': float(array.max()), 'max_abs': float(np.max(np.abs(array)))}


def summarise(plants: list[dict]) -> dict:
    """Verdict counts (per model) and error statistics over the plants' ``comparison``."""
    done = [p for p in plants if 'comparison' in p]
    verdicts = Counter(f'{p["comparison"]["model"]}: {p["comparison"]["verdict"]}' for p in done)
    error_keys = sorted({key for p in done for key in p['comparison']['errors']})
    return {
        'plants': len(plants), 'identified': len(done),
        'failed': [{'index': p['index'], 'error': p['error']} for p in plants if 'error' in p],
        'verdict_counts': dict(sorted(verdicts.items())),
        'errors': {key: _stats([p['comparison']['errors'].get(key) for p in done])
                   for key in error_keys},
        'residual_to_noise_ratio': _stats([p['comparison']['residual_to_noise_ratio']
                                           for p in done]),
    }


def plot_study(plants: list[dict], summary: dict, path, title: str) -> None:
    """Parameter errors per plant (coloured by verdict) and the verdict counts."""
    plt = headless_pyplot()

    done = [p for p in plants if 'comparison' in p]
    figure, axes = plt.subplots(2, 2, figsize=(10, 6.5))
    index = np.array([p['index'] for p in done])
    adequate = np.array([p['comparison']['verdict'] == 'adequate' for p in done], dtype=bool)
    panels = ((axes[0, 0], 'gain_rel', 100.0, 'K error [%]'),
              (axes[0, 1], 'dead_time_s', 1e3, 'Td - aggregated lag [ms]'),
              (axes[1, 0], 'dead_zone_width_rel', 100.0, 'W error [%]'))
    for axis, key, scale, label in panels:
        values = np.array([p['comparison']['errors'][key] for p in done]) * scale
        axis.axhline(0.0, color='k', lw=0.6)
        for mask, colour, name in ((adequate, 'tab:green', 'adequate'),
                                   (~adequate, 'tab:red', 'inadequate')):
            if np.any(mask):
                axis.bar(index[mask], values[mask], color=colour, label=name)
        axis.set_ylabel(label)
        axis.set_xlabel('plant')
        axis.set_xticks(index[::max(1, len(index) // 10)])
        axis.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    counts = summary['verdict_counts']
    axis = axes[1, 1]
    names = list(counts)
    axis.bar(range(len(names)), [counts[n] for n in names],
             color=['tab:green' if n.endswith(': adequate') else 'tab:red' for n in names])
    axis.set_xticks(range(len(names)), names, fontsize=8)
    axis.set_ylabel('plants')
    axis.set_title('verdicts (model: verdict)', fontsize=9)
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
