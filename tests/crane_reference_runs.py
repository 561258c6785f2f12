"""Reference lockstep runs of the loader crane: the figures of docs/reproduction/crane.md,
computed in-process.

:func:`lockstep` is ``crane_scenario``'s lockstep loop without the graph: plant_sim's model
(``crane_joint`` from its parameter table with the parameters ``crane_runs`` gives plant_sim),
its command schedule, clamp and 1 ms command delay, the sample and encoder stamps as plant_sim
writes them, and the answering node's law - ``crane_excitation``'s ``input_at`` or
``crane_controller``'s law, each built from its node's parameter table with the parameters
``crane_runs`` gives it, behind the controller node's clamp. What a run records is handed to
the scenario's own loaders (``load_crane_experiment``, ``load_tracking``, ``load_ramp``, fed
the columns / messages the bag would hold) and its own analyses (``identify_crane_model``,
``cross_validate``, ``analyse_tracking``, ``analyse_ramp``). On this machine the default
plant's excitation gives the shipped bags (``bags/crane_excitation_0p*hz``, cut from the
graph's runs) to the bit; the figures render into the page's blocks digit for digit
(``tests/core/test_crane_reference_runs.py`` checks both).

The runs (:data:`RUNS`) are the page's: Table I at 0.2 and 0.1 Hz (5 periods, amplitude 0.8)
on the default plant and on ``crane_preset:=loader_crane``, with the cross-validation between
the two records; trajectory A over 1.5 periods, FB only and FF + FB, on both plants; the
ramp (0.5 over 20 s) on both. Only the ramp is shorter: it stops 2 s after the later of its
two onsets (:data:`RAMP_STEPS`; the input still ramps at 0.5 / 20 s). Every ramp figure is
decided by then: the onsets are the first samples past their thresholds, the encoder's
threshold comes from its first second, and the other figures (W/2, the minimal-model onset,
the breakaway force) from the plant's configuration. ``--write`` checks that (the full 20 s
once more, every ramp figure within its tolerance) before it writes. Table I and tracking
run their full length: a fit, and the peak of an error, depend on every sample.

``tests/crane_reference_runs.json`` holds what the runs gave when it was written, and how far
each figure may move on another machine; ``tests/core/test_crane_reference_runs.py`` checks
that the cores still give it, and compares the same figures with the paper at the page's
tolerances. A change meant to change the results rewrites the file (and says so in its
commit), and the page (``reproduce crane``)::

    python tests/crane_reference_runs.py --write

**Tolerances: what rounding can do** (as ``tests/conrad_jensen_reference_runs.py``). Another
CPU rounds some operations differently in the last bit. :func:`lockstep` can put such a
difference into every value that crosses between plant and excitation / controller at every
step (``perturbation_seed``: the encoder value to the node, the command to the plant; the bag
records what crossed); the tolerance of a figure is ``MARGIN`` times the largest deviation
that ``PERTURBATIONS`` such runs show from the unperturbed one, plus ``FLOOR_ULPS`` units in
the last place of its scale (:data:`SCALES`). Discrete figures: the verdict and the encoder
sample count are pinned exactly; the ramp's onset samples are pinned exactly where the
deciding samples lie further from the threshold than ``MARGIN`` times the perturbed runs'
largest change of the compared distance (:func:`onset_margins`), else to one sample (then the
onset's input gets one sample's change of the input as room). The fits stop on scipy's
``gtol`` or ``xtol``: one iteration more or less on another machine would move K, Td, W by the
last step, which the perturbed runs show if it is near (their iteration counts are stored).
Measured when this was written: no perturbed run changed an iteration count, a verdict or an
onset sample (the onsets' deciding samples lie 0.2 um (true stroke) and 68 um (encoder) from
their thresholds, against perturbations below 1e-15 m); the tolerances come to 2e-14 .. 3e-11
of the figures (Td at its bound 0: 64 ulps of 1 s). A no-load gain 1e-6 higher exceeds them
(``test_crane_reference_runs.py``).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
from pathlib import Path
from types import SimpleNamespace
from unittest import mock

import numpy as np

from hydraulic_common.core.controller_guard import safe_command
from hydraulic_common.core.valve_command import UNIT_NORMALIZED, sanitize_valve_command
from hydraulic_controllers.core.crane_feedforward import TRAJECTORIES, CraneController
from hydraulic_controllers.crane_controller_node import (CRANE_CONTROLLER_PARAMETERS,
                                                         CraneControllerNode)
from hydraulic_identification.core import crane_bag
from hydraulic_identification.core.cross_validation import cross_validate
from hydraulic_identification.core.extended_model import identify_crane_model
from hydraulic_identification.crane_excitation_node import (CRANE_EXCITATION_PARAMETERS,
                                                            CraneExcitationNode)
from hydraulic_plant_sim.core.command_schedule import CommandSchedule
from hydraulic_plant_sim.core.lockstep import command_effect_s
from hydraulic_plant_sim.plant_sim_node import SIM_PARAMETERS
from hydraulic_scenarios import crane_runs
from hydraulic_scenarios.crane_runs import (CONTROLLER_STATUS_TOPIC, IdentificationRun,
                                            RampRun, TrackingRun, TRUTH_TOPIC, analyse_ramp,
                                            analyse_tracking, load_ramp, load_tracking)
from plant_parameters import plant_sim_setup

PATH = Path(__file__).with_name('crane_reference_runs.json')
ULP = 2.0 ** -52     # one unit in the last place, relative to 1
PERTURBATIONS = 4    # seeded last-bit-perturbed runs that set the tolerances
MARGIN = 16.0        # tolerance / largest deviation of the perturbed runs
FLOOR_ULPS = 64.0    # tolerance floor, in units in the last place of a figure's scale

#: The page's plants: ``--plant`` of hydraulic_scenarios/reproduction/crane.py's RUNS.
PLANTS_OF_THE_PAGE = {'default': {}, 'loader_crane': {'crane_preset': 'loader_crane'}}
FREQUENCIES_HZ = (0.2, 0.1)          # run_table_one's
#: crane_scenario's defaults, which the page's command lines keep: table1 --amplitude 0.8
#: --excitation-periods 5; track --trajectory A --periods 1.5; ramp --amplitude 0.5
#: --duration 20.
AMPLITUDE, PERIODS = 0.8, 5
TRACK_PERIODS = 1.5
RAMP_AMPLITUDE, RAMP_DURATION_S = 0.5, 20.0
#: Steps of the shortened ramp (see the module docstring): the later onset (the encoder's on
#: loader_crane, 11.4 s) + 2 s.
RAMP_STEPS = 13_500

#: name -> (kind, plant); ``table1/<plant>`` holds both frequencies and the cross-validation.
RUNS = {
    **{f'table1/{plant}': ('table1', plant) for plant in PLANTS_OF_THE_PAGE},
    **{f'track/{plant}': ('track', plant) for plant in PLANTS_OF_THE_PAGE},
    **{f'ramp/{plant}': ('ramp', plant) for plant in PLANTS_OF_THE_PAGE},
}

_FIT_KEYS = ('gain', 'dead_time_s', 'dead_zone_width', 'initial_stroke_m', 'residual_rms_m')
_QUALITY_KEYS = ('noise_floor_m', 'residual_to_noise_ratio', 'ljung_box_q')
_CROSS_KEYS = ('prediction_rms_m', 'prediction_to_noise_ratio', 'own_residual_rms_m',
               'prediction_to_own_residual_ratio')
_TRACK_KEYS = ('peak_error_true_m', 'peak_error_measured_m', 'rms_error_true_m',
               'peak_command')
_RAMP_KEYS = ('onset_input_true', 'onset_input_encoder', 'onset_beyond_minimal_model',
              'minimal_model_onset_input', 'true_half_dead_zone', 'breakaway_force_n',
              'onset_time_true_s', 'onset_time_encoder_s', 'encoder_threshold_m')


def _scale(key: str, value: float) -> float:
    """What a figure's rounding floor is relative to."""
    if key.endswith('dead_time_s'):
        return 1.0          # Td may sit at its bound 0: its scale is its range, 1 s
    if key.endswith('_time_true_s') or key.endswith('_time_encoder_s'):
        return RAMP_DURATION_S
    if key.endswith('_pct'):
        return 100.0
    return abs(value) or 1.0    # 0: a plant without stiction's breakaway force [N]


# --- the lockstep loop ------------------------------------------------------------------------
def _plant(run) -> tuple:
    """plant_sim's model, schedule and settings for ``run`` (a crane_runs run), as
    ``crane_runs._record`` starts plant_sim: model crane_joint, the run's command delay and
    plant parameters on top of the parameter tables' defaults."""
    values = {'model': 'crane_joint', 'lockstep_command_delay_s': run.lockstep_command_delay_s,
              **run.plant_parameters}
    return plant_sim_setup(values)


def lockstep(run, steps: int, answer, perturbation_seed: int | None = None,
             plant_overrides: dict | None = None) -> dict[str, np.ndarray]:
    """``steps`` lockstep steps of plant_sim with ``answer(stamp_s, stroke_m) -> u`` answering
    every sample (the last one too, as the graph's node does before the plant ends).

    Returns per sample: ``stamp_ns`` (header), ``stroke_m`` (the encoder value as published),
    ``stroke_stamp_ns``, ``stroke_update_count``, ``true_stroke_m``, ``command`` (the answer
    as sent). With ``perturbation_seed`` every value crossing between plant and node is
    multiplied by ``1 + ULP * n``, ``n`` standard normal (seeded): what another CPU's rounding
    does. ``plant_overrides``: ``crane_*`` parameters on top of the run's (a test's deliberate
    change of the plant).
    """
    rng = np.random.default_rng(perturbation_seed) if perturbation_seed is not None else None

    def rounded(value: float) -> float:
        return value if rng is None else value * (1.0 + ULP * rng.standard_normal())

    if plant_overrides:
        run = dataclasses.replace(run, plant_parameters={**run.plant_parameters,
                                                         **plant_overrides})
    plant, config, sim = _plant(run)
    model = plant.make_model(config)
    rated_a = plant.rated_current_a(config)
    period_s = 1.0 / float(sim['sample_rate_hz'])
    delay_s = float(sim['lockstep_command_delay_s'])
    schedule = CommandSchedule(plant.valve_count, float(sim['command_timeout_s']))
    n = steps + 1
    out = {'stamp_ns': np.empty(n, np.int64), 'stroke_m': np.empty(n),
           'stroke_stamp_ns': np.empty(n, np.int64), 'stroke_update_count': np.empty(n, np.int64),
           'true_stroke_m': np.empty(n), 'command': np.empty(n)}
    for k in range(n):
        m = model.measurement()
        # plant_sim: the sample's stamp (seconds_to_stamp of k periods), the encoder value's
        # stamp older by its age (fill_state).
        stamp_ns = int(round(k * period_s * 1e9))
        age_ns = round((m.time_s - m.stroke_time_s) * 1e9)
        stroke = rounded(m.stroke_m)
        out['stamp_ns'][k], out['stroke_m'][k] = stamp_ns, stroke
        out['stroke_stamp_ns'][k] = max(0, stamp_ns - age_ns)
        out['stroke_update_count'][k] = m.stroke_update_count
        out['true_stroke_m'][k] = m.true_stroke_m
        seconds, nanoseconds = divmod(stamp_ns, 1_000_000_000)
        # The node's clamp (ControllerNode: safe_command at command_limit 1).
        command, _zeroed = safe_command((answer(seconds + nanoseconds * 1e-9, stroke),), 1.0)
        sent = rounded(command[0])
        out['command'][k] = sent
        if k == steps:
            break                       # the last sample: the plant ends after it
        currents, _clamped = sanitize_valve_command([sent], UNIT_NORMALIZED, plant.valve_count,
                                                    rated_a)
        schedule.submit(tuple(currents), k * period_s, command_effect_s(k, period_s, delay_s))
        for segment in schedule.segments(k * period_s, (k + 1) * period_s):
            model.step(segment.current_a[0], segment.duration_s)
    return out


def _steps(run) -> int:
    return int(round(run.duration_s * float(SIM_PARAMETERS.defaults()['sample_rate_hz'])))


def excitation(node_parameters: dict):
    """``crane_excitation``'s answer with ``node_parameters`` (its time from the first
    sample)."""
    config = CraneExcitationNode.build_config({**CRANE_EXCITATION_PARAMETERS.defaults(),
                                               **node_parameters})
    start = []

    def answer(stamp_s: float, _stroke_m: float) -> float:
        if not start:
            start.append(stamp_s)
        return config.input_at(stamp_s - start[0])
    return answer


def controller(run: TrackingRun):
    """``crane_controller``'s answer with the parameters ``record_tracking`` gives it."""
    config = CraneControllerNode.build_config({
        **CRANE_CONTROLLER_PARAMETERS.defaults(), 'trajectory': run.trajectory,
        'feedforward_enabled': run.feedforward_enabled, **run.controller_parameters})
    law = CraneController(config.control)
    trajectory = TRAJECTORIES[config.trajectory]
    anchor = []

    def answer(stamp_s: float, stroke_m: float) -> float:
        if not anchor:                  # the first sample: the trajectory's start and centre
            anchor.append((stamp_s, stroke_m))
        x_ref, v_ref = trajectory.at(stamp_s - anchor[0][0], anchor[0][1])
        answer.reference.append(x_ref)
        return law.update(x_ref, v_ref, stroke_m)[0]
    answer.reference = []
    return answer


# --- the bag, as the scenario's loaders read it -----------------------------------------------
def _split(ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return ns // 1_000_000_000, ns % 1_000_000_000


def identification_data(samples: dict[str, np.ndarray]):
    """``load_crane_experiment`` of the bag holding ``samples`` (its column reader fed the
    columns the recorder would have written: every sample and every answer)."""
    sec, nsec = _split(samples['stamp_ns'])
    stroke_sec, stroke_nsec = _split(samples['stroke_stamp_ns'])
    sequence = np.arange(len(sec), dtype=np.uint64)
    columns = {
        crane_bag.DEFAULT_COMMAND_TOPIC: {
            'header.stamp.sec': sec, 'header.stamp.nanosec': nsec, 'sensor_sequence': sequence,
            'current': samples['command'][:, None]},
        crane_bag.DEFAULT_MEASUREMENT_TOPIC: {
            'stroke_update_count': samples['stroke_update_count'].astype(np.uint64),
            'stroke_stamp.sec': stroke_sec, 'stroke_stamp.nanosec': stroke_nsec,
            'stroke': samples['stroke_m'], 'header.stamp.sec': sec,
            'header.stamp.nanosec': nsec}}
    timestamps = {topic: samples['stamp_ns'] for topic in columns}
    with mock.patch.object(crane_bag, 'read_bag_columns',
                           lambda *_args: (columns, timestamps, 0)):
        return crane_bag.load_crane_experiment('in-process')


def _stamp(ns: int) -> SimpleNamespace:
    return SimpleNamespace(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _messages(topics: dict):
    """A stand-in for ``read_bag`` returning ``topics`` (name -> messages)."""
    return lambda _path, _types: SimpleNamespace(messages=topics)


def tracking_data(samples: dict[str, np.ndarray], reference: list[float]):
    """``load_tracking`` of the bag holding ``samples``: one running status per sample, the
    truth of each sample."""
    status = [SimpleNamespace(state='running', sensor_sequence=k,
                              header=SimpleNamespace(stamp=_stamp(ns)), reference=[x_ref],
                              measured=[stroke], command=[u])
              for k, (ns, x_ref, stroke, u) in enumerate(zip(
                  samples['stamp_ns'], reference, samples['stroke_m'], samples['command']))]
    truth = [SimpleNamespace(header=SimpleNamespace(stamp=_stamp(ns)), position=x)
             for ns, x in zip(samples['stamp_ns'], samples['true_stroke_m'])]
    with mock.patch.object(crane_runs, 'read_bag', _messages({CONTROLLER_STATUS_TOPIC: status,
                                                              TRUTH_TOPIC: truth})):
        return load_tracking('in-process')


def ramp_data(samples: dict[str, np.ndarray]):
    """``load_ramp`` of the bag holding ``samples``."""
    stamps = [SimpleNamespace(stamp=_stamp(ns)) for ns in samples['stamp_ns']]
    commands = [SimpleNamespace(sensor_sequence=k, header=h, current=[u])
                for k, (h, u) in enumerate(zip(stamps, samples['command']))]
    truth = [SimpleNamespace(header=h, position=x)
             for h, x in zip(stamps, samples['true_stroke_m'])]
    encoder = [SimpleNamespace(stroke_update_count=int(c), stroke_stamp=_stamp(ns), stroke=x)
               for c, ns, x in zip(samples['stroke_update_count'], samples['stroke_stamp_ns'],
                                   samples['stroke_m'])]
    with mock.patch.object(crane_runs, 'read_bag', _messages({
            crane_runs.COMMAND_TOPIC: commands, crane_runs.MEASUREMENT_TOPIC: encoder,
            TRUTH_TOPIC: truth})):
        return load_ramp('in-process')


# --- the page's runs --------------------------------------------------------------------------
def identification_run(plant: str, frequency_hz: float) -> IdentificationRun:
    return IdentificationRun(frequency_hz, AMPLITUDE, PERIODS,
                             plant_parameters=dict(PLANTS_OF_THE_PAGE[plant]))


def tracking_run(plant: str, feedforward: bool) -> TrackingRun:
    return TrackingRun('A', feedforward, TRACK_PERIODS,
                       plant_parameters=dict(PLANTS_OF_THE_PAGE[plant]))


def ramp_run(plant: str) -> RampRun:
    return RampRun(RAMP_AMPLITUDE, RAMP_DURATION_S,
                   plant_parameters=dict(PLANTS_OF_THE_PAGE[plant]))


def record_identification(run: IdentificationRun, **options) -> dict[str, np.ndarray]:
    """``record_identification``'s run: crane_excitation with the parameters it gets there."""
    return lockstep(run, _steps(run), excitation({
        'amplitude': run.amplitude, 'frequency_hz': run.frequency_hz,
        'duration_s': run.duration_s}), **options)


def record_tracking(run: TrackingRun, **options):
    answer = controller(run)
    samples = lockstep(run, _steps(run), answer, **options)
    return samples, answer.reference


def record_ramp(run: RampRun, steps: int = RAMP_STEPS, **options) -> dict[str, np.ndarray]:
    return lockstep(run, steps, excitation({'waveform': 'ramp', 'amplitude': run.amplitude,
                                            'duration_s': run.duration_s}), **options)


def _fit_figures(fit) -> dict:
    quality = fit.quality
    return {**{key: getattr(fit, key) for key in _FIT_KEYS},
            **{key: getattr(quality, key) for key in _QUALITY_KEYS},
            'verdict': fit.verdict, 'sample_count': fit.sample_count,
            'iterations': fit.iterations}


def table_one(plant: str, **options) -> tuple[dict, dict]:
    """``run_table_one`` on ``plant``: (figures, records) - figures ``<f>/<key>`` per
    frequency and ``<source>-><target>/<key>`` per cross-validation."""
    records = {}
    for frequency in FREQUENCIES_HZ:
        data = identification_data(record_identification(identification_run(plant, frequency),
                                                         **options))
        records[frequency] = (data, identify_crane_model(data).minimal)
    figures = {}
    for frequency, (_data, fit) in records.items():
        figures.update({f'{frequency:g}/{k}': v for k, v in _fit_figures(fit).items()})
    for source, target in ((0.2, 0.1), (0.1, 0.2)):
        check = cross_validate(records[source][1], records[target][0], records[target][1])
        figures.update({f'{source:g}->{target:g}/{k}': check[k] for k in _CROSS_KEYS})
    return figures, records


def tracking(plant: str, **options) -> tuple[dict, dict]:
    """``run_tracking`` of ``track --compare`` on ``plant``: (figures, loaded data per run)."""
    figures, loaded, peaks = {}, {}, {}
    for feedforward in (False, True):
        run = tracking_run(plant, feedforward)
        data = tracking_data(*record_tracking(run, **options))
        metrics = analyse_tracking(data, run)
        label = 'ff_fb' if feedforward else 'fb'
        figures.update({f'{label}/{k}': metrics[k] for k in _TRACK_KEYS})
        figures[f'{label}/samples'] = metrics['samples']
        loaded[label] = data
        peaks[feedforward] = metrics
    for which in ('true', 'measured'):
        fb, ff = peaks[False][f'peak_error_{which}_m'], peaks[True][f'peak_error_{which}_m']
        figures[f'peak_error_reduction_{which}_pct'] = 100.0 * (1.0 - ff / fb)
    return figures, loaded


def ramp(plant: str, steps: int = RAMP_STEPS, **options) -> tuple[dict, dict]:
    """``run_ramp``'s analysis of the ramp on ``plant``: (figures, loaded data)."""
    run = ramp_run(plant)
    data = ramp_data(record_ramp(run, steps, **options))
    metrics = analyse_ramp(data, run)
    return {k: metrics[k] for k in _RAMP_KEYS}, data


def compute(name: str, **options) -> tuple[dict, dict]:
    """Run ``name``: (figures, what the analysis read)."""
    kind, plant = RUNS[name]
    return {'table1': table_one, 'track': tracking, 'ramp': ramp}[kind](plant, **options)


@functools.lru_cache(maxsize=None)
def reference_run(name: str) -> tuple[dict, dict]:
    """Run ``name`` (figures, data), once per test session."""
    return compute(name)


# --- tolerances ------------------------------------------------------------------------------
#: The ramp's onsets (true stroke, encoder) and the figures each decides.
ONSETS = {'true': ('onset_input_true', 'onset_beyond_minimal_model', 'onset_time_true_s'),
          'encoder': ('onset_input_encoder', 'onset_time_encoder_s')}


def onset_distances(data: dict, figures: dict) -> dict[str, np.ndarray]:
    """Per onset, each sample's distance past its threshold [m] (``analyse_ramp``'s
    comparisons: the true stroke's change against 0.1 mm; the encoder's deviation from its
    first second's mean against its threshold); the onset is the first positive one."""
    run = ramp_run('default')
    et, ev = data['encoder_time_s'], data['encoder_m']
    rest = ev[et < et[0] + 1.0]
    return {'true': np.abs(data['true_stroke_m'] - data['true_stroke_m'][0])
            - run.onset_threshold_m,
            'encoder': np.abs(ev - rest.mean()) - figures['encoder_threshold_m']}


def onset_margins(distances: dict[str, np.ndarray]) -> dict[str, float]:
    """How far the two samples that decide each onset - the first past the threshold and the
    one before it - lie from the threshold [m]."""
    out = {}
    for key, distance in distances.items():
        onset = int(np.flatnonzero(distance > 0.0)[0])
        out[key] = float(min(abs(distance[onset]), abs(distance[onset - 1])))
    return out


def one_sample(data: dict, onset: str) -> dict[str, float]:
    """How much each figure of ``onset`` changes if the onset moves by one sample (the true
    stroke's 1 ms, the encoder's 6-12 ms update): the largest such change over the run."""
    if onset == 'true':
        step = float(np.max(np.abs(np.diff(data['input']))))
        return {'onset_input_true': step, 'onset_beyond_minimal_model': step,
                'onset_time_true_s': float(np.max(np.diff(data['time_s'])))}
    inputs = [data['input'][max(np.searchsorted(data['time_s'], t, 'right') - 1, 0)]
              for t in data['encoder_time_s']]
    return {'onset_input_encoder': float(np.max(np.abs(np.diff(inputs)))),
            'onset_time_encoder_s': float(np.max(np.diff(data['encoder_time_s'])))}


def tolerances(name: str, reference: dict, data: dict) -> dict:
    """Per figure of ``reference`` (run ``name``'s, read from ``data``): how far it may move,
    from the spread of ``PERTURBATIONS`` last-bit-perturbed runs (the module's docstring)."""
    numeric = [k for k in reference if not _exact(k) and not k.endswith('iterations')]
    spread = dict.fromkeys(numeric, 0.0)
    iterations = {k: {reference[k]} for k in reference if k.endswith('iterations')}
    ramp_kind = RUNS[name][0] == 'ramp'
    distances = onset_distances(data, reference) if ramp_kind else {}
    distance_spread = dict.fromkeys(distances, 0.0)
    for seed in range(PERTURBATIONS):
        perturbed, perturbed_data = compute(name, perturbation_seed=seed)
        for key in reference:
            if key in spread:
                spread[key] = max(spread[key], abs(perturbed[key] - reference[key]))
            elif key in iterations:
                iterations[key].add(perturbed[key])
            elif perturbed[key] != reference[key]:
                raise SystemExit(f'{name}: a last-bit perturbation changes {key} '
                                 f'({reference[key]!r} -> {perturbed[key]!r})')
        for key, value in (onset_distances(perturbed_data, perturbed).items()
                           if ramp_kind else ()):
            distance_spread[key] = max(distance_spread[key],
                                       float(np.max(np.abs(value - distances[key]))))
    out = {key: MARGIN * spread[key] + FLOOR_ULPS * ULP * _scale(key, reference[key])
           for key in numeric}
    extra = {'iterations_seen': {k: sorted(v) for k, v in iterations.items()}}
    if ramp_kind:
        margins = onset_margins(distances)
        pinned = {key: margin > MARGIN * distance_spread[key] + FLOOR_ULPS * ULP
                  for key, margin in margins.items()}
        for key, exact in pinned.items():
            if not exact:
                for figure, room in one_sample(data, key).items():
                    out[figure] = max(out[figure], room)
        extra.update({'onset_margin_m': margins, 'onset_distance_spread_m': distance_spread,
                      'onset_pinned_exactly': pinned})
    return {'tolerance': out, **extra}


def _exact(key: str) -> bool:
    """Whether figure ``key`` is discrete: pinned exactly."""
    return key.split('/')[-1] in ('verdict', 'sample_count', 'samples')


def deviations(got: dict, expected: dict) -> list[str]:
    """The figures of ``got`` outside ``expected``'s tolerances (an entry of the file's
    ``runs``), each with its value, the reference and the tolerance."""
    out = []
    for key, reference in expected['figures'].items():
        tolerance = expected['tolerance'].get(key)
        if key.endswith('iterations'):
            continue                      # informative: see iterations_seen
        if tolerance is None:
            if got[key] != reference:
                out.append(f'{key}: {got[key]!r}, reference {reference!r} (exact)')
        elif not abs(got[key] - reference) <= tolerance:
            out.append(f'{key}: {got[key]!r}, reference {reference!r} +- {tolerance:.3g} '
                       f'({abs(got[key] - reference) / tolerance:.3g} x the tolerance)')
    return out


# --- the page's blocks -----------------------------------------------------------------------
def page_metrics(figures: dict[str, dict]) -> dict[str, dict]:
    """The ``metrics.json`` of each of the page's scenario runs (``reproduction.crane.RUNS``'
    output subdirectories), as far as ``render`` reads them, from the runs' figures."""
    from hydraulic_models.crane import PAPER_PEAK_ERROR_REDUCTION_PCT, PAPER_TABLE_I

    out = {}
    for plant in PLANTS_OF_THE_PAGE:
        got = figures[f'table1/{plant}']
        fits = {}
        for f in ('0.2', '0.1'):
            fits[f] = {key: got[f'{f}/{key}'] for key in ('gain', 'dead_time_s',
                                                          'dead_zone_width', 'verdict')}
            fits[f]['quality'] = {key: got[f'{f}/{key}'] for key in
                                  ('residual_rms_m', 'residual_to_noise_ratio', 'noise_floor_m')}
        out[f'table1_{plant}'] = {
            'fits': fits, 'paper': {f'{f:g}': v for f, v in PAPER_TABLE_I.items()},
            'cross_validation': {key: {k: got[f'{key}/{k}'] for k in _CROSS_KEYS}
                                 for key in ('0.2->0.1', '0.1->0.2')}}
        got = figures[f'track/{plant}']
        out[f'track_{plant}'] = {
            'runs': [{'feedforward_enabled': label == 'ff_fb',
                      **{k: got[f'{label}/{k}'] for k in _TRACK_KEYS}}
                     for label in ('fb', 'ff_fb')],
            **{f'peak_error_reduction_{w}_pct': got[f'peak_error_reduction_{w}_pct']
               for w in ('true', 'measured')},
            'paper_peak_error_reduction_pct': PAPER_PEAK_ERROR_REDUCTION_PCT}
    run = ramp_run('default')
    common = {'amplitude': run.amplitude, 'duration_s': run.duration_s,
              'ramp_rate_per_s': run.rate_per_s, 'onset_threshold_m': run.onset_threshold_m}
    out['ramp'] = {'runs': {
        label: {**common, **figures[f'ramp/{plant}'], 'plant': PLANTS_OF_THE_PAGE[plant]}
        for label, plant in (('plant', 'loader_crane'), ('default', 'default'))}}
    return out


def render_blocks(figures: dict[str, dict]) -> dict[str, str]:
    """``reproduction.crane.render``'s blocks (all but the study) of these figures."""
    import tempfile

    from hydraulic_scenarios.reproduction import crane

    with tempfile.TemporaryDirectory() as directory:
        for name, metrics in page_metrics(figures).items():
            (Path(directory) / name).mkdir()
            (Path(directory) / name / 'metrics.json').write_text(json.dumps(metrics))
        (Path(directory) / 'study').mkdir()
        with mock.patch.object(crane, '_study', lambda _metrics: ''):
            (Path(directory) / 'study' / 'metrics.json').write_text('{}')
            blocks = crane.render(Path(directory))
    blocks.pop('crane_study')
    return blocks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--write', action='store_true', help=f'rewrite {PATH.name}')
    parser.add_argument('--only', action='append', default=[], help='run names (default all)')
    args = parser.parse_args()
    runs = {}
    for name in args.only or RUNS:
        reference, data = reference_run(name)
        entry = {'figures': reference, **tolerances(name, reference, data)}
        if RUNS[name][0] == 'ramp':
            # The full 20 s: the same figures (see the module's docstring).
            full, _data = ramp(RUNS[name][1], _steps(ramp_run(RUNS[name][1])))
            beyond = deviations(full, entry)
            if beyond:
                raise SystemExit(f'{name}: over the full ramp {beyond}')
        runs[name] = entry
        print(name, json.dumps(reference), flush=True)
    reference = {'perturbations': PERTURBATIONS, 'margin': MARGIN, 'floor_ulps': FLOOR_ULPS,
                 'ramp_steps': RAMP_STEPS, 'runs': runs}
    if not args.only:
        for name, block in render_blocks({n: e['figures'] for n, e in runs.items()}).items():
            print(f'<!-- reproduce:{name} begin -->\n{block}\n<!-- reproduce:{name} end -->')
    if args.write:
        PATH.write_text(json.dumps(reference, indent=1) + '\n')
        print(f'wrote {PATH}')


if __name__ == '__main__':
    main()
