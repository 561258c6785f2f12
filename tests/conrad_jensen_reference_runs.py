"""Reference lockstep runs of the Conrad & Jensen force loop: the figures of
docs/reproduction/conrad_jensen.md, computed in-process.

:func:`run` is ``force_scenario``'s lockstep loop without the graph: plant_sim's model, command
schedule and clamp, force_controller's law and clamp, each started from its node's parameter
table with the parameters ``force_scenario`` gives it (:func:`~hydraulic_scenarios.
force_scenario.node_parameters`), the stamps as the bag stores them; the figures come from
``force_scenario``'s own analysis. Through the graph the same run gives the same figures to
the last bit or two (``tests/process/test_force_strategies_lockstep.py`` checks it against this
file), so the page's tables are pinned here, in the core tier.

The runs are shorter than the page's (a 0.2 s step window and two disturbance periods instead
of 1 s and three, the process test's ``SHORT``): the loop is in its periodic steady state one
period after the disturbance starts, so the fit over the last period gives the page's figure
over the last two. ``--write`` checks that (every run once more at the page's conditions,
within the tolerances below) before it writes.

``tests/conrad_jensen_reference_runs.json`` holds what the runs gave when it was written, and
how far each figure may move on another machine; ``tests/core/test_conrad_jensen_loop.py``
checks that the cores still give it, ``tests/core/test_conrad_jensen_paper.py`` compares the
same figures with the paper at the page's tolerances. A change meant to change the results
rewrites the file (and says so in its commit), and the page (``reproduce conrad_jensen``)::

    python tests/conrad_jensen_reference_runs.py --write

**Tolerances: what rounding can do** (as ``tests/stewart_reference_runs.py``). Another CPU
rounds some operations differently in the last bit. :func:`run` can put such a difference into
every value that crosses between plant and controller at every step (``perturbation_seed``:
force, rod velocity and load pressure to the controller, the current to the plant); the
tolerance of a figure is ``MARGIN`` times the largest deviation that ``PERTURBATIONS`` such
runs show from the unperturbed one, plus ``FLOOR_ULPS`` units in the last place of its scale
(:data:`SCALES`). The settling time is a whole number of samples: it moves only if a sample
near its end lies within rounding of the 2 % band's edge. :func:`settling_margin` measures the
distance of those samples from the edge; where it exceeds ``MARGIN`` times the perturbed runs'
largest change of the normalised response the settling time is pinned exactly (the floor),
otherwise to one sample. Measured when this was set up: with numpy's dispatch at X86_V3 and
OpenBLAS' Haswell kernels every figure was the file's to the bit; at X86_V2 with Nehalem
kernels 27 of the 60 figures moved, by at most 0.09 of their tolerances (1.5 times the
perturbed runs' spread). The amplitudes' tolerances come to 2e-14 .. 2e-12 of their values:
a plant constant changed by 1e-6 exceeds them (``test_conrad_jensen_loop.py``).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
from pathlib import Path

import numpy as np

from hydraulic_common.core.controller_guard import safe_command
from hydraulic_common.core.valve_command import UNIT_AMPERE, sanitize_valve_command
from hydraulic_controllers.core.conrad_jensen_force import STRATEGIES, ConradJensenForceController
from hydraulic_controllers.force_controller_node import (FORCE_CONTROLLER_PARAMETERS,
                                                         ForceControllerNode)
from hydraulic_plant_sim.core.command_schedule import CommandSchedule
from hydraulic_plant_sim.core.lockstep import command_effect_s
from hydraulic_scenarios.core.force_run_analysis import analyse_force_run
from hydraulic_scenarios.force_scenario import (ForceScenario, node_parameters,
                                                static_offset_error_n, static_offset_scenario)
from plant_parameters import plant_sim_setup

PATH = Path(__file__).with_name('conrad_jensen_reference_runs.json')
ULP = 2.0 ** -52     # one unit in the last place, relative to 1
PERTURBATIONS = 4    # seeded last-bit-perturbed runs that set the tolerances
MARGIN = 16.0        # tolerance / largest deviation of the perturbed runs
FLOOR_ULPS = 64.0    # tolerance floor, in units in the last place of a figure's scale
BAND_FRACTION = 0.02  # step_metrics' settling band (its default, what the analysis uses)

#: The runs' conditions (the process test's SHORT) and the page's (force_scenario's defaults).
SCENARIO = ForceScenario(step_duration_s=0.2, disturbance_periods=2)
PAGE_SCENARIO = ForceScenario()
COSTATE = ('state_feedback_integral', 'state_feedback_integral_velocity_ff')
FEEDFORWARD = ('force_feedback_velocity_ff', 'state_feedback_integral_velocity_ff')

#: The runs of hydraulic_scenarios/reproduction/conrad_jensen.py (``RUNS``, by its names):
#: name -> (command delay [s], controller parameters, static-offset run).
#: ``<run>/<strategy>``: the disturbance experiment; ``.../static_offset``: the rod pushed in
#: at 0.01 m/s (the page's static error column).
RUNS = {
    **{f'paper/{s}': (0.0, {'strategy': s}, False) for s in STRATEGIES},
    **{f'paper/{s}/static_offset': (0.0, {'strategy': s}, True) for s in COSTATE},
    **{f'networked/{s}': (0.001, {'strategy': s}, False) for s in STRATEGIES},
    **{f'networked/{s}/static_offset': (0.001, {'strategy': s}, True) for s in COSTATE},
    **{f'ff_no_load/{s}': (0.0, {'strategy': s, 'feedforward_model': 'linear_no_load'}, False)
       for s in FEEDFORWARD},
    **{f'ff_orifice/{s}': (0.0, {'strategy': s, 'feedforward_model': 'orifice'}, False)
       for s in FEEDFORWARD},
}

#: The figures the page states (the step's static error is pinned for the SHORT runs only: the
#: P loops are still creeping at 0.2 s, by 2e-6 %).
PAGE_FIGURES = ('amplitude_pct', 'half_peak_to_peak_pct', 'settling_time_s',
                'static_offset_error_n')
#: figure -> what its rounding floor is relative to (a function of the scenario and figure).
SCALES = {
    'amplitude_pct': lambda scenario, value: abs(value),
    'half_peak_to_peak_pct': lambda scenario, value: abs(value),
    'settling_time_s': lambda scenario, value: scenario.step_duration_s,
    'static_error_pct': lambda scenario, value: 100.0,
    'static_offset_error_n': lambda scenario, value: abs(scenario.reference_force_n),
}


def scenario_of(name: str, base: ForceScenario = SCENARIO) -> ForceScenario:
    """The ForceScenario of run ``name`` (on ``base``'s conditions)."""
    delay_s, controller, static = RUNS[name]
    scenario = dataclasses.replace(base, lockstep_command_delay_s=delay_s,
                                   controller_parameters=dict(controller))
    return static_offset_scenario(scenario) if static else scenario


def run(scenario: ForceScenario, perturbation_seed: int | None = None,
        plant_overrides: dict | None = None) -> dict[str, np.ndarray]:
    """The lockstep run of ``scenario`` in-process, as ``load_force_run`` reads it from the bag.

    With ``perturbation_seed``, every value crossing between plant and controller is
    multiplied by ``1 + ULP * n`` with ``n`` standard normal (seeded): a last-bit difference at
    every step, what another CPU's rounding does to the same computation. ``plant_overrides``:
    plant parameters on top of the scenario's (a test's deliberate change of the plant).
    """
    rng = np.random.default_rng(perturbation_seed) if perturbation_seed is not None else None

    def rounded(value: float) -> float:
        return value if rng is None else value * (1.0 + ULP * rng.standard_normal())

    plant_values, controller_values = node_parameters(scenario)
    plant_values = {**plant_values, **(plant_overrides or {})}
    plant, config, sim = plant_sim_setup(plant_values)
    model = plant.make_model(config)
    rated_a = plant.rated_current_a(config)
    period_s = 1.0 / float(sim['sample_rate_hz'])
    delay_s = float(sim['lockstep_command_delay_s'])
    schedule = CommandSchedule(plant.valve_count, float(sim['command_timeout_s']))

    law = ForceControllerNode.build_config({**FORCE_CONTROLLER_PARAMETERS.defaults(),
                                            **controller_values})
    controller = ConradJensenForceController(law.design, law.strategy, law.feedback,
                                             law.feedforward_model)
    steps = int(round(scenario.duration_s * float(sim['sample_rate_hz'])))
    time_s, force_n = np.empty(steps + 1), np.empty(steps + 1)
    for k in range(steps + 1):
        m = model.measurement()
        # The sample's stamp as plant_sim writes it and the bag reader reads it.
        seconds, nanoseconds = divmod(int(round(k * period_s * 1e9)), 1_000_000_000)
        time_s[k] = seconds + nanoseconds * 1e-9
        force_n[k] = m.force_n
        if k == steps:
            break                       # the last sample; the plant exits after it
        current = controller.update(law.reference_force_n, rounded(m.force_n),
                                    rounded(m.velocity_m_s),
                                    rounded(m.pressure_a_pa - m.pressure_b_pa))
        command, _zeroed = safe_command((current,), law.feedback.current_limit_a)
        currents, _clamped = sanitize_valve_command([rounded(command[0])], UNIT_AMPERE,
                                                    plant.valve_count, rated_a)
        schedule.submit(tuple(currents), k * period_s, command_effect_s(k, period_s, delay_s))
        for segment in schedule.segments(k * period_s, (k + 1) * period_s):
            model.step(segment.current_a[0], segment.duration_s)
    sequence = np.arange(steps + 1)
    return {'sequence': sequence, 'time_s': time_s, 'force_n': force_n,
            'command_sequence': sequence[:-1]}


def figures(samples: dict[str, np.ndarray], scenario: ForceScenario) -> dict[str, float]:
    """The page's figures of one run, by ``force_scenario``'s analysis."""
    if not scenario.disturbance_periods:        # a static-offset run
        return {'static_offset_error_n': static_offset_error_n(samples, scenario)}
    return metrics_figures(analyse_force_run(samples, scenario))


def metrics_figures(metrics: dict) -> dict[str, float]:
    """The figures of one disturbance run from its ``analyse_force_run`` metrics."""
    disturbance, step = metrics['disturbance'], metrics['step']
    return {'amplitude_pct': disturbance['amplitude_pct_of_reference'],
            'half_peak_to_peak_pct': disturbance['half_peak_to_peak']
            / abs(step['reference']) * 100.0,
            'settling_time_s': step['settling_time_s'],
            'static_error_pct': step['static_error_pct']}


def normalised_step(samples: dict[str, np.ndarray], scenario: ForceScenario) -> np.ndarray:
    """The step response as ``step_metrics`` normalises it (0 at the step, 1 at the end)."""
    t, force = samples['time_s'], samples['force_n']
    v = force[(t >= 0.0) & (t < scenario.step_duration_s)]
    final = float(np.mean(v[-max(1, len(v) // 10):]))
    return (v - v[0]) / (final - v[0])


def settling_margin(normalised: np.ndarray) -> float:
    """How far the samples that decide the settling time - the last one outside the band and
    every one after it - lie from the band's edge, in units of the normalised response."""
    distance = np.abs(normalised - 1.0) - BAND_FRACTION
    last_outside = np.nonzero(distance > 0.0)[0][-1]
    return float(np.min(np.abs(distance[last_outside:])))


def deviations(got: dict[str, float], expected: dict) -> list[str]:
    """The figures of ``got`` outside ``expected``'s tolerances (an entry of the file's
    ``runs``), each with its value, the reference and the tolerance."""
    out = []
    for key, reference in expected['figures'].items():
        tolerance = expected['tolerance'][key]
        if not abs(got[key] - reference) <= tolerance:
            out.append(f'{key}: {got[key]!r}, reference {reference!r} +- {tolerance:.3g} '
                       f'({abs(got[key] - reference) / tolerance:.3g} x the tolerance)')
    return out


@functools.lru_cache(maxsize=None)
def reference_run(name: str) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Run ``name`` (the samples and its figures), once per test session."""
    scenario = scenario_of(name)
    samples = run(scenario)
    return samples, figures(samples, scenario)


def tolerances(name: str, reference: dict[str, float]) -> dict:
    """Per figure of ``reference`` (run ``name``'s): how far it may move, from the spread of
    ``PERTURBATIONS`` last-bit-perturbed runs (see the module's docstring)."""
    scenario = scenario_of(name)
    samples = run(scenario)
    spread = dict.fromkeys(reference, 0.0)
    normalised = normalised_step(samples, scenario) if 'settling_time_s' in reference else None
    normalised_spread = 0.0
    for seed in range(PERTURBATIONS):
        perturbed = run(scenario, perturbation_seed=seed)
        for key, value in figures(perturbed, scenario).items():
            spread[key] = max(spread[key], abs(value - reference[key]))
        if normalised is not None:
            normalised_spread = max(normalised_spread, float(np.max(np.abs(
                normalised_step(perturbed, scenario) - normalised))))
    out = {key: MARGIN * spread[key] + FLOOR_ULPS * ULP * SCALES[key](scenario, value)
           for key, value in reference.items()}
    extra = {}
    if normalised is not None:
        margin = settling_margin(normalised)
        if margin <= MARGIN * normalised_spread + FLOOR_ULPS * ULP:
            out['settling_time_s'] = max(out['settling_time_s'], 1.0 / scenario.sample_rate_hz)
        extra = {'settling_band_margin': margin, 'normalised_spread': normalised_spread}
    return {'tolerance': out, **extra}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--write', action='store_true', help=f'rewrite {PATH.name}')
    args = parser.parse_args()
    runs = {}
    for name in RUNS:
        _samples, reference = reference_run(name)
        entry = {'figures': reference, **tolerances(name, reference)}
        # The page ran 1 s + three periods: the same figures (see the module's docstring).
        page = figures(run(scenario_of(name, PAGE_SCENARIO)), scenario_of(name, PAGE_SCENARIO))
        entry['page_conditions_deviation'] = {key: abs(page[key] - value)
                                              for key, value in reference.items()
                                              if key in PAGE_FIGURES}
        beyond = [key for key, value in entry['page_conditions_deviation'].items()
                  if value > entry['tolerance'][key]]
        if beyond:
            raise SystemExit(f'{name}: at the page\'s conditions {beyond} differ by more than '
                             f'their tolerances: {entry["page_conditions_deviation"]}')
        runs[name] = entry
        print(name, json.dumps(reference), flush=True)
    reference = {'scenario': {'step_duration_s': SCENARIO.step_duration_s,
                              'disturbance_periods': SCENARIO.disturbance_periods},
                 'perturbations': PERTURBATIONS, 'margin': MARGIN, 'floor_ulps': FLOOR_ULPS,
                 'runs': runs}
    if args.write:
        PATH.write_text(json.dumps(reference, indent=1) + '\n')
        print(f'wrote {PATH}')


if __name__ == '__main__':
    main()
