"""Reference lockstep runs of the Yaman (2024) PWM force sensor: the figures of
docs/reproduction/yaman_pwm.md's ``reproduce:pulse`` and ``reproduce:step`` blocks, computed
in-process.

:func:`lockstep` is ``pwm_scenario``'s lockstep run without the graph: plant_sim's model
(``pwm_force_sensor`` from its parameter table with the parameters ``run_pwm_graph`` gives
plant_sim: the run's plant parameters, its 1 ms command delay), its command schedule, clamp
and watchdog, the samples' stamps as plant_sim writes them (``seconds_to_stamp`` of k periods)
and as the controller reads them, and ``pwm_force_controller``'s law
(:class:`~hydraulic_controllers.core.pwm_force_control.PwmForceController`, built by the
node's ``build_config`` from its parameter table with the run's controller parameters) behind
the node's clamp (``safe_command`` at ``current_limit_a``); every sample answered, the last
one too. The runs themselves are the page's: each command line of
``hydraulic_scenarios.reproduction.yaman_pwm.RUNS`` is handed to ``pwm_scenario.main`` as
``reproduce yaman_pwm`` hands it, with ``run_pwm_graph`` replaced by :func:`lockstep` and the
bag reader (``closed_loop_bag.read_bag``) fed the messages the recorder would have written; so
the scenario's own option handling (``--amplifier-gain``, ``--pulse-amplitude``,
``--single-rod``), loader (``load_run``'s cut at ``duration_s``), analyses (``settled_band``,
``time_constant``) and ``metrics.json`` make the figures, and ``render`` the page's blocks
(:func:`render_blocks`). Only the plant's 0.5 s tail after ``duration_s`` is not simulated:
``load_run`` cuts it off, and no sample depends on a later one. (Plots are not drawn.)
Measured when this was written (2026-12-24, the installed graph built from the same commit):
``pwm_scenario --study step --amplifier-gain 0.005 --pulse-frequencies 50`` and ``--study pulse
--amplifier-gain 0.005 --pulse-amplitude 0.0011 --pulse-frequencies 100`` through the graph
gave bags whose every column (``load_run``'s: stamps, readings, positions, currents, the
answering commands) equals :func:`lockstep`'s to the bit, and ``render`` of these runs writes
the page's two blocks digit for digit (``test_yaman_pwm_reference_runs.py`` checks the latter).

The runs (:data:`RUNS`, by their output directories): the pulse study (force step to 20 N,
4 s, band of the last 2 s) of ``identified`` (10 / 50 / 100 / 200 Hz), ``range_rated``,
``range_fitted`` and ``range_fitted_single_rod`` (50 / 100 / 200 Hz), and the piston step
(14.04 mm, 1.5 s) of ``identified_step``, ``range_step`` and ``range_step_single_rod`` (10 /
50 / 100 / 200 Hz): 25 lockstep runs, 70 000 steps, about 7 s on an idle 2-core machine, so
``tests/core/test_yaman_pwm_reference_runs.py`` pins them all. Run without arguments this file
checks every run against the file, and the rendered blocks against the page.

``tests/yaman_pwm_reference_runs.json`` holds what the runs gave when it was written, and how
far each figure may move on another machine. A change meant to change the results rewrites
the file (and says so in its commit), and the page (``reproduce yaman_pwm``)::

    python tests/yaman_pwm_reference_runs.py --write

**Tolerances: what rounding can do** (as ``tests/crane_reference_runs.py``). Another CPU
rounds some operations differently in the last bit. :func:`lockstep` can put such a
difference into every value that crosses between plant and controller at every step
(``perturbation_seed``: the deflection, piston positions to the controller, the command to the
plant; the bag records what crossed); the tolerance of a figure is ``MARGIN`` times the
largest deviation that ``PERTURBATIONS`` such runs show from the unperturbed one, plus
``FLOOR_ULPS`` units in the last place of its scale (:func:`_scale`). The pulse study's
figures (band, time to settle) are functions of the LVDT's counts alone (the reading is the
true deflection rounded to 19.53 um): they move only if a true deflection lies within rounding
of a count's boundary. :func:`quantization_margin` measures the closest any sample comes to
one; ``--write`` refuses to write unless it exceeds ``MARGIN`` times the perturbed runs'
largest change of the true deflection (then every reading, so every count-valued figure, is
the same on any machine, and their tolerance is the floor). The piston step's figures (tau63
interpolated between samples, the band of the unquantised position) are continuous. Booleans
(``in_paper_range``) and a ``None`` (not settled, not reached) are pinned exactly.

Why the reading is not perturbed, and the state is: the reading is ``round(true / resolution)
* resolution``, correctly rounded IEEE operations on an integer count, the same on any CPU
for the same count; perturbing it instead moved a time to settle by 3 ms (``range_fitted``,
50 Hz): ``settled_band`` widens the band by exactly one count, so a reading one count outside
it sits on the comparison's edge, and its last bit decides. A perturbed command alone, on the
other hand, often does not reach the plant at all (at the controller's clamp, or absorbed in
the PWM's edge time), so :func:`lockstep` perturbs the plant's state after every step too:
where another CPU's matrix exponentials and products would differ. Measured when this was
written: the perturbed runs' true deflections differ by up to 1.1e-14 m; the closest any
sample comes to a count's boundary is 3.1e-11 m (``range_fitted_single_rod``, 200 Hz), and
relative to its run's spread 3.7e4 (``range_rated``, 200 Hz), so no count moves; the
tolerances come to 1.4e-14 .. 1.7e-12 of the pulse figures (the floor; the time to settle on
its 4 s scale) and 2.7e-14 .. 2.0e-11 of the piston step's. A valve flow gain 1e-6 higher
exceeds them (``test_yaman_pwm_reference_runs.py``); 5 % higher (done once by hand, in
:func:`lockstep`) put 43 of the 50 numeric figures outside, in every run, by 1e10 .. 1e13
times their tolerances, and the rendered blocks off the page's.

Run time: the 25 runs take about 7 s on an idle 2-core machine. OpenBLAS's threads compete
with any other busy process for the two cores (``expm`` runs per PWM piece), which made them
take 25 s beside one; ``OPENBLAS_NUM_THREADS=1`` keeps them at 8 s then, with the same
figures.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import io
import json
import tempfile
import time
import zlib
from pathlib import Path
from types import SimpleNamespace
from unittest import mock

import numpy as np

from hydraulic_common.core.controller_guard import safe_command
from hydraulic_common.core.valve_command import UNIT_AMPERE, sanitize_valve_command
from hydraulic_controllers.core.pwm_force_control import PwmForceController
from hydraulic_controllers.pwm_force_controller_node import (PWM_FORCE_CONTROLLER_PARAMETERS,
                                                             PwmForceControllerNode)
from hydraulic_identification.core import closed_loop_bag
from hydraulic_models.yaman import YamanParameters
from hydraulic_plant_sim.core.command_schedule import CommandSchedule
from hydraulic_plant_sim.core.lockstep import command_effect_s
from hydraulic_scenarios import pwm_scenario
from hydraulic_scenarios.core.pwm_run_analysis import PAPER_BAND_UM, PAPER_PISTON_BAND_MM
from hydraulic_scenarios.pwm_scenario import PwmRunSpec
from hydraulic_scenarios.reproduction import yaman_pwm
from plant_parameters import plant_sim_setup

PATH = Path(__file__).with_name('yaman_pwm_reference_runs.json')
ULP = 2.0 ** -52     # one unit in the last place, relative to 1
PERTURBATIONS = 4    # seeded last-bit-perturbed runs that set the tolerances
MARGIN = 16.0        # tolerance / largest deviation of the perturbed runs
# Tolerance floor, in units in the last place of a figure's scale. 64 (the other pages'
# floor) was broken by CONTRIBUTING.md's Nehalem settings: the plant's expm per PWM piece
# rounds differently there, which the last-bit perturbations under-state; the piston steps'
# tau63 moved by up to 38 x 64 ulps and their bands by 3.9e-11 of the figure. 2**22 ulps
# (9.3e-10 of a figure's scale) is 24 x the largest of those.
FLOOR_ULPS = 2.0 ** 22
LVDT_RESOLUTION_M = YamanParameters().lvdt_resolution_m

#: The page's runs: output directory -> ``pwm_scenario`` command line (``{out}`` unfilled), as
#: ``hydraulic_scenarios.reproduction.yaman_pwm.RUNS`` lists them.
RUNS = {line[line.index('--out') + 1].removeprefix('{out}/'): line for line in yaman_pwm.RUNS}

_PULSE_KEYS = ('band_um', 'settling_time_s')
_STEP_KEYS = ('time_constant_s', 'band_mm', 'in_paper_range')


def _scale(key: str, value) -> float:
    """What a figure's rounding floor is relative to."""
    if key.endswith('settling_time_s'):
        return 4.0                # the pulse run's duration: it may be 0
    return abs(value) or 1.0


def study(name: str) -> str:
    """``pulse`` or ``step``: which study run ``name`` is."""
    line = RUNS[name]
    return line[line.index('--study') + 1]


# --- the lockstep loop ------------------------------------------------------------------------
def lockstep(spec: PwmRunSpec, perturbation_seed: int | None = None,
             plant_constants: dict | None = None) -> dict:
    """``spec``'s lockstep run (``duration_s``, every sample answered): what the bag would hold
    (``states``, ``commands``: stand-ins for the messages) and, per sample, the true deflection
    (``true_deflection_m``), for :func:`quantization_margin`.

    ``perturbation_seed``: every value crossing between plant and controller (but the LVDT
    reading, see the module's docstring), and the plant's state after every step, is
    multiplied by ``1 + ULP * n``, ``n`` standard normal (seeded per run: ``spec.name``); what
    another CPU's rounding does. ``plant_constants``: fields of the model's
    ``YamanParameters`` replaced (a test's deliberate change of a constant of Table 1, which
    plant_sim does not expose).
    """
    rng = None if perturbation_seed is None else np.random.default_rng(
        [perturbation_seed, zlib.crc32(spec.name.encode())])

    def rounded(value: float) -> float:
        return value if rng is None else value * (1.0 + ULP * rng.standard_normal())

    # run_pwm_graph's plant_sim parameters, on top of the tables' defaults.
    plant, config, sim = plant_sim_setup({
        'model': 'pwm_force_sensor', 'lockstep_command_delay_s': spec.lockstep_command_delay_s,
        'lockstep_wait_for_subscribers': 2, **spec.plant_parameters})
    if plant_constants:
        config = dataclasses.replace(config, params=dataclasses.replace(config.params,
                                                                        **plant_constants))
    model = plant.make_model(config)
    rated_a = plant.rated_current_a(config)
    period_s = 1.0 / float(sim['sample_rate_hz'])
    delay_s = float(sim['lockstep_command_delay_s'])
    schedule = CommandSchedule(plant.valve_count, float(sim['command_timeout_s']))
    # pwm_force_controller with the run's parameters: its law, reference and clamp.
    node = PwmForceControllerNode.build_config({**PWM_FORCE_CONTROLLER_PARAMETERS.defaults(),
                                                **spec.controller_parameters})
    law = PwmForceController(node.law)
    reference = PwmForceControllerNode._parameter_reference(node)
    deflection_feedback = node.law.feedback == 'deflection'
    limit_a = node.law.current_limit_a

    steps = int(round(spec.duration_s * float(sim['sample_rate_hz'])))
    states, commands = [], []
    true_deflection = np.empty(steps + 1)
    for k in range(steps + 1):
        m = model.measurement()
        # plant_sim: seconds_to_stamp(step * period) on the sample (lockstep_driver.stamp).
        seconds, nanoseconds = divmod(int(round(k * period_s * 1e9)), 1_000_000_000)
        stamp = SimpleNamespace(sec=seconds, nanosec=nanoseconds)
        sample = SimpleNamespace(header=SimpleNamespace(stamp=stamp), sequence=k)
        plant.fill_state(sample, m)
        # The LVDT reading is not perturbed: it is a count times the resolution, the same on
        # every CPU unless the count differs (see quantization_margin).
        sample.control_position = rounded(sample.control_position)
        sample.disturbance_position = rounded(sample.disturbance_position)
        states.append(sample)
        true_deflection[k] = m.true_deflection_m
        # The controller node: the stamp as the guard reads it, compute, safe_command.
        stamp_s = stamp.sec + stamp.nanosec * 1e-9
        measured = sample.deflection if deflection_feedback else sample.control_position
        current, _instant = law.update(stamp_s, reference, measured, sample.disturbance_position)
        command, _zeroed = safe_command((current,), limit_a)
        sent = rounded(command[0])
        commands.append(SimpleNamespace(header=SimpleNamespace(stamp=stamp), sensor_sequence=k,
                                        current=[sent]))
        if k == steps:
            break                       # the last sample: the plant ends after it
        # plant_sim: the gate's clamp to the rated current, the schedule (from t_k + delay).
        currents, _clamped = sanitize_valve_command([sent], UNIT_AMPERE, plant.valve_count,
                                                    rated_a)
        schedule.submit(tuple(currents), k * period_s, command_effect_s(k, period_s, delay_s))
        for segment in schedule.segments(k * period_s, (k + 1) * period_s):
            model.step(segment.current_a[0], segment.duration_s)
        if rng is not None:
            # Inside the plant too: its matrix exponentials and products are where another
            # CPU's kernels round differently (a perturbed command alone is often absorbed:
            # at the clamp, or in the PWM's edge time).
            model.state = model.state * (1.0 + ULP * rng.standard_normal(model.state.shape))
    return {'states': states, 'commands': commands, 'true_deflection_m': true_deflection}


def counts(readings_m: np.ndarray) -> np.ndarray:
    """The LVDT counts of readings (a perturbed run's readings differ by their perturbation)."""
    return np.round(np.asarray(readings_m) / LVDT_RESOLUTION_M).astype(np.int64)


def quantization_margin(true_deflection_m: np.ndarray) -> float:
    """How close any sample's true deflection comes to the boundary between two LVDT counts
    (where the reading's rounding decides) [m]."""
    counts = np.asarray(true_deflection_m) / LVDT_RESOLUTION_M
    return float(np.min(np.abs(counts - np.floor(counts) - 0.5)) * LVDT_RESOLUTION_M)


# --- the page's command lines, through pwm_scenario -------------------------------------------
def scenario(name: str, frequencies: tuple[float, ...] | None = None, **options) -> tuple:
    """``pwm_scenario`` with run ``name``'s command line (``frequencies``: only those pulse
    frequencies, appended as ``--pulse-frequencies``), each graph run replaced by
    :func:`lockstep` with ``options``: (its ``metrics.json``, the lockstep records by run)."""
    records: dict[str, dict] = {}

    def run_in_process(spec: PwmRunSpec, out_dir: Path, progress: bool = True, **_graph):
        records[spec.name] = lockstep(spec, **options)
        return Path(out_dir) / spec.name

    def read_bag(path, topics):
        record = records[Path(path).name]
        state_topic, command_topic = topics
        return SimpleNamespace(messages={state_topic: record['states'],
                                         command_topic: record['commands']})

    with tempfile.TemporaryDirectory() as directory:
        argv = [word.replace('{out}', directory) for word in RUNS[name][1:]]
        if frequencies:
            argv += ['--pulse-frequencies', ','.join(f'{f:g}' for f in frequencies)]
        with mock.patch.object(pwm_scenario, 'run_pwm_graph', run_in_process), \
                mock.patch.object(closed_loop_bag, 'read_bag', read_bag), \
                mock.patch.object(pwm_scenario, 'plot_pulse', lambda *_args: None), \
                mock.patch.object(pwm_scenario, 'plot_step', lambda *_args: None), \
                contextlib.redirect_stdout(io.StringIO()):
            status = pwm_scenario.main(argv)
        if status != 0:
            raise RuntimeError(f'pwm_scenario {" ".join(argv)} exited with {status}')
        metrics = json.loads((Path(directory) / name / 'metrics.json').read_text())
    return metrics, records


def rows(name: str, metrics: dict) -> list[dict]:
    """The rows ``render`` reads of run ``name``'s ``metrics.json``."""
    if study(name) == 'pulse':
        return metrics['pulse']['variants']['paper_p']['rows']
    return metrics['step']['rows']


def figures_of(name: str, metrics: dict) -> dict:
    """``<frequency>/<key>`` of each row (the figures the page's block prints), and whether
    every sample was in the bag and answered."""
    keys = _PULSE_KEYS if study(name) == 'pulse' else _STEP_KEYS
    out = {}
    for row in rows(name, metrics):
        frequency = f'{row["pulse_frequency_hz"]:g}'
        out.update({f'{frequency}/{key}': row[key] for key in keys})
        out[f'{frequency}/complete'] = row['complete']
    return out


def compute(name: str, frequencies: tuple[float, ...] | None = None, **options) -> tuple:
    """Run ``name``: (figures, lockstep records by graph run)."""
    metrics, records = scenario(name, frequencies, **options)
    return figures_of(name, metrics), records


@functools.lru_cache(maxsize=None)
def reference_run(name: str, frequencies: tuple[float, ...] | None = None) -> tuple:
    """Run ``name`` (figures, true deflections and readings by graph run), once per session."""
    got, records = compute(name, frequencies)
    return got, {run: (record['true_deflection_m'],
                       np.array([s.deflection for s in record['states']]))
                 for run, record in records.items()}


# --- tolerances ------------------------------------------------------------------------------
def _exact(value) -> bool:
    """Whether a figure is pinned exactly (a verdict, or a None: not settled / not reached)."""
    return value is None or isinstance(value, bool)


def tolerances(name: str, reference: dict, data: dict) -> dict:
    """Per figure of ``reference`` (run ``name``'s; ``data``: :func:`reference_run`'s second
    part): how far it may move, from the spread of ``PERTURBATIONS`` last-bit-perturbed runs
    (the module's docstring)."""
    numeric = [key for key, value in reference.items() if not _exact(value)]
    spread = dict.fromkeys(numeric, 0.0)
    deflection_spread = dict.fromkeys(data, 0.0)
    readings_changed = dict.fromkeys(data, 0)      # LVDT counts other than the reference's
    for seed in range(PERTURBATIONS):
        perturbed, records = compute(name, perturbation_seed=seed)
        for key, value in reference.items():
            if key in spread and not _exact(perturbed[key]):
                spread[key] = max(spread[key], abs(perturbed[key] - value))
            elif key in spread or perturbed[key] != value:
                raise SystemExit(f'{name}: a last-bit perturbation changes {key} '
                                 f'({value!r} -> {perturbed[key]!r})')
        for run, (true_deflection, readings) in data.items():
            record = records[run]
            deflection_spread[run] = max(deflection_spread[run], float(np.max(np.abs(
                record['true_deflection_m'] - true_deflection))))
            readings_changed[run] += int(np.count_nonzero(
                counts(np.array([s.deflection for s in record['states']])) != counts(readings)))
    out = {key: MARGIN * spread[key] + FLOOR_ULPS * ULP * _scale(key, reference[key])
           for key in numeric}
    extra = {}
    if study(name) == 'pulse':
        margins = {run: quantization_margin(true) for run, (true, _r) in data.items()}
        pinned = {run: margins[run] > MARGIN * deflection_spread[run]
                  + FLOOR_ULPS * ULP * LVDT_RESOLUTION_M for run in data}
        if not all(pinned.values()) or any(readings_changed.values()):
            raise SystemExit(f'{name}: a true deflection lies within rounding of an LVDT '
                             f'count\'s boundary (margins {margins}, perturbed spread '
                             f'{deflection_spread}, readings changed {readings_changed}): '
                             'the count-valued figures are not pinned by the floor')
        extra = {'quantization_margin_m': margins,
                 'true_deflection_spread_m': deflection_spread}
    return {'tolerance': out, **extra}


def deviations(got: dict, expected: dict) -> list[str]:
    """The figures of ``expected`` (an entry of the file's ``runs``) that ``got`` misses or
    holds outside their tolerances, each with its value, the reference and the tolerance.
    ``got`` may hold a subset of the frequencies: only those are compared; a frequency it
    does not hold at all is a deviation only if none of its figures is there."""
    out = []
    for key, reference in expected['figures'].items():
        if key not in got:
            if not any(k.split('/')[0] == key.split('/')[0] for k in got):
                continue            # a frequency not asked for
            out.append(f'{key}: missing')
            continue
        tolerance = expected['tolerance'].get(key)
        value = got[key]
        if tolerance is None:
            if value != reference:
                out.append(f'{key}: {value!r}, reference {reference!r} (exact)')
        elif value is None or isinstance(value, bool) or not abs(value - reference) <= tolerance:
            ratio = '' if value is None or isinstance(value, bool) else \
                f' ({abs(value - reference) / tolerance:.3g} x the tolerance)'
            out.append(f'{key}: {value!r}, reference {reference!r} +- {tolerance:.3g}{ratio}')
    if not got:
        out.append('no figures')
    return out


# --- the page's blocks -----------------------------------------------------------------------
def frequencies_of(figures: dict) -> list[float]:
    """The pulse frequencies of a run's figures, in their order."""
    return list(dict.fromkeys(float(key.split('/')[0]) for key in figures))


def page_metrics(figures: dict[str, dict]) -> dict[str, dict]:
    """The ``metrics.json`` of each of the page's runs, as far as ``render`` reads them, from
    the runs' figures (the paper's columns from ``pwm_run_analysis``)."""
    out = {}
    for name, got in figures.items():
        table = []
        for frequency in frequencies_of(got):
            row = {'pulse_frequency_hz': frequency, 'complete': got[f'{frequency:g}/complete']}
            if study(name) == 'pulse':
                row.update({key: got[f'{frequency:g}/{key}'] for key in _PULSE_KEYS},
                           paper_band_um=PAPER_BAND_UM.get(frequency))
            else:
                row.update({key: got[f'{frequency:g}/{key}'] for key in _STEP_KEYS},
                           paper_band_mm=PAPER_PISTON_BAND_MM.get(frequency))
            table.append(row)
        out[name] = ({'pulse': {'variants': {'paper_p': {'rows': table}}}}
                     if study(name) == 'pulse' else {'step': {'rows': table}})
    return out


def render_blocks(figures: dict[str, dict]) -> dict[str, str]:
    """``reproduction.yaman_pwm.render``'s blocks of these figures (every run of :data:`RUNS`)."""
    with tempfile.TemporaryDirectory() as directory:
        for name, metrics in page_metrics(figures).items():
            (Path(directory) / name).mkdir()
            (Path(directory) / name / 'metrics.json').write_text(json.dumps(metrics))
        return yaman_pwm.render(Path(directory))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--write', action='store_true', help=f'rewrite {PATH.name}')
    parser.add_argument('--only', action='append', default=[], help='run names (default all)')
    args = parser.parse_args()
    names = args.only or list(RUNS)
    stored = json.loads(PATH.read_text())['runs'] if PATH.exists() else {}
    runs, failures = {}, []
    for name in names:
        started = time.monotonic()
        reference, data = reference_run(name)
        elapsed = time.monotonic() - started
        if args.write:
            runs[name] = {'figures': reference, **tolerances(name, reference, data)}
        elif name in stored:
            beyond = deviations(reference, stored[name])
            failures += [f'{name}: {text}' for text in beyond]
        else:
            failures.append(f'{name}: not in {PATH.name}')
        print(f'{name} ({elapsed:.1f} s)', json.dumps(reference), flush=True)
    if not args.only:
        blocks = render_blocks({name: reference_run(name)[0] for name in RUNS})
        from page_figures import page_block
        for block, text in blocks.items():
            print(f'<!-- reproduce:{block} begin -->\n{text}\n<!-- reproduce:{block} end -->')
            if text.strip() != page_block('reproduction/yaman_pwm.md', block).strip():
                failures.append(f'block {block}: not the page\'s')
    if args.write:
        if args.only:
            runs = {**stored, **runs}
        PATH.write_text(json.dumps({'perturbations': PERTURBATIONS, 'margin': MARGIN,
                                    'floor_ulps': FLOOR_ULPS, 'runs': runs}, indent=1) + '\n')
        print(f'wrote {PATH}')
    if failures:
        raise SystemExit('\n'.join(failures))
    if not args.write:
        print(f'every figure of {", ".join(names)} within {PATH.name}\'s tolerances'
              + ('' if args.only else '; the blocks are the page\'s'))


if __name__ == '__main__':
    main()
