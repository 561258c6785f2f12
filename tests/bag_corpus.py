"""A corpus of broken bags for the reader tests, generated from good ones (ROS-free).

``write_run_bag`` writes a small run of one analysis' topics (force, pwm, stewart) with
``BagSink``, as the recorder does; ``broken_bags`` derives every kind of damage from a good bag
(structural: truncated, bytes flipped, files missing or empty) and ``content_variants`` writes
bags whose files are sound but whose content is wrong (mistyped, missing or empty topic,
non-finite values).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Callable

import numpy as np
from rosbags.interfaces import Nodetype

from hydraulic_common.core.topics import (ACTUATOR_STATE, CRANE_JOINT_MEASUREMENT,
                                          FORCE_SENSOR_STATE, STEWART_SENSORS, VALVE_COMMAND,
                                          recorded)
from hydraulic_recording.bag import BagSink, default_typestore, register_type

REPO = Path(__file__).resolve().parents[1]
_NUMPY = {'float64': np.float64, 'float32': np.float32, 'uint8': np.uint8, 'int8': np.int8,
          'uint16': np.uint16, 'int16': np.int16, 'uint32': np.uint32, 'int32': np.int32,
          'uint64': np.uint64, 'int64': np.int64, 'bool': np.bool_}


def repo_definition(msgtype: str) -> str:
    package, kind, name = msgtype.split('/')
    if package != 'hydraulic_interfaces':
        raise LookupError(msgtype)
    return (REPO / package / kind / f'{name}.msg').read_text()


def typestore(*msgtypes: str):
    store = default_typestore()
    for msgtype in msgtypes:
        if msgtype.startswith('hydraulic_interfaces/'):
            register_type(store, msgtype, repo_definition)
    return store


def _default(store, kind, detail):
    if kind == Nodetype.BASE:
        name = detail[0]
        return '' if name in ('string', 'wstring') else False if name == 'bool' else 0
    if kind == Nodetype.NAME:
        return make_message(store, detail)
    (item_kind, item_detail), count = detail
    if item_kind == Nodetype.BASE and item_detail[0] in _NUMPY:
        return np.zeros(count if kind == Nodetype.ARRAY else 0, dtype=_NUMPY[item_detail[0]])
    return [_default(store, item_kind, item_detail)
            for _ in range(count if kind == Nodetype.ARRAY else 0)]


def make_message(store, msgtype: str, **values):
    """A message of ``msgtype`` with every field at its zero value but those in ``values``."""
    _constants, fields = store.fielddefs[msgtype]
    kwargs = {name: _default(store, kind, detail) for name, (kind, detail) in fields}
    kwargs.update(values)
    return store.types[msgtype](**kwargs)


def stamp(store, seconds: float):
    nanoseconds = round(seconds * 1e9)
    return store.types['builtin_interfaces/msg/Time'](sec=nanoseconds // 1_000_000_000,
                                                       nanosec=nanoseconds % 1_000_000_000)


# --- good runs ------------------------------------------------------------------------------

Factory = Callable[[object, int], dict]   # (store, sample k) -> field values
COMMAND = 'hydraulic_interfaces/msg/ValveCommand'
POSE = 'hydraulic_interfaces/msg/PlatformPoseEstimate'


def _header(store, k: int):
    return make_message(store, 'std_msgs/msg/Header', stamp=stamp(store, k * 1e-3))


def _command(valves: int) -> tuple[str, Factory]:
    return COMMAND, lambda s, k: {'header': _header(s, k), 'sensor_sequence': k,
                                  'current': np.full(valves, 1e-3 * math.sin(k / 10))}


def _pose(s, k):
    return {'header': _header(s, k), 'posture': np.full(6, 1e-3 * k), 'valid': True}


#: analysis -> {topic: (type, field values of sample k)}
RUNS: dict[str, dict[str, tuple[str, Factory]]] = {
    'force': {
        recorded(ACTUATOR_STATE): ('hydraulic_interfaces/msg/ActuatorState', lambda s, k: {
            'header': _header(s, k), 'sequence': k, 'force': 500.0 * (1 - math.exp(-k / 20)),
            'position': 1e-4 * k, 'pressure_a': 7e6, 'pressure_b': 1e5}),
        recorded(VALVE_COMMAND): _command(1),
    },
    'pwm': {
        recorded(FORCE_SENSOR_STATE): ('hydraulic_interfaces/msg/ForceSensorState', lambda s, k: {
            'header': _header(s, k), 'sequence': k, 'deflection': 1e-5 * math.sin(k / 5),
            'force': 0.1 * math.sin(k / 5)}),
        recorded(VALVE_COMMAND): _command(1),
    },
    'stewart': {
        recorded(STEWART_SENSORS): ('hydraulic_interfaces/msg/StewartSensors', lambda s, k: {
            'header': _header(s, k), 'sequence': k, 'leg_length': np.full(6, 1.0 + 1e-4 * k),
            'actuator_force': np.full(6, 100.0)}),
        '/stewart_ground_truth': (POSE, _pose),
        recorded(VALVE_COMMAND): _command(6),
        '/stewart_controller/status': ('hydraulic_interfaces/msg/ControllerStatus',
                                       lambda s, k: {'header': _header(s, k), 'state': 'running',
                                                     'sensor_sequence': k,
                                                     'reference': np.zeros(6)}),
        '/stewart_controller/estimate': (POSE, _pose),
        '/stewart_controller/desired_force': ('hydraulic_interfaces/msg/Reference',
                                              lambda s, k: {'header': _header(s, k),
                                                            'value': np.full(6, 100.0)}),
        '/platform_pose_estimate': (POSE, _pose),
        '/platform_pose_newton_raphson': (POSE, _pose),
    },
    'crane': {
        recorded(VALVE_COMMAND): _command(1),
        recorded(CRANE_JOINT_MEASUREMENT): ('hydraulic_interfaces/msg/CraneJointMeasurement',
                                     lambda s, k: {'header': _header(s, k), 'sequence': k,
                                                   'stroke': 0.5 + 1e-4 * k,
                                                   'stroke_stamp': stamp(s, k * 1e-3),
                                                   'stroke_update_count': k}),
    },
}


def write_run_bag(path: Path, analysis: str, samples: int = 400, *,
                  override: dict[str, tuple[str, Factory]] | None = None,
                  drop: tuple[str, ...] = (), empty: tuple[str, ...] = (),
                  storage: str = 'mcap') -> Path:
    """A run of ``analysis``' topics, sample k stamped k ms (``override``: other types or
    values for some topics, ``drop``: topics left out, ``empty``: topics without messages)."""
    topics = {**RUNS[analysis], **(override or {})}
    topics = {topic: spec for topic, spec in topics.items() if topic not in drop}
    store = typestore(*(msgtype for msgtype, _factory in topics.values()))
    sink = BagSink(path, storage, typestore=store)
    handles = {topic: sink.add_topic(topic, msgtype) for topic, (msgtype, _) in topics.items()}
    for k in range(samples):
        for topic, (msgtype, factory) in topics.items():
            if topic in empty:
                continue
            message = make_message(store, msgtype, **factory(store, k))
            sink.write(handles[topic], k * 1_000_000, bytes(store.serialize_cdr(message,
                                                                                 msgtype)))
    sink.close()
    return path


# --- damage ---------------------------------------------------------------------------------

def storage_file(bag: Path) -> Path:
    return next(p for p in bag.iterdir() if '.mcap' in p.name or p.suffix == '.db3')


def _copy(good: Path, out: Path, name: str) -> Path:
    target = out / name
    shutil.copytree(good, target)
    return target


def _rewrite(path: Path, change: Callable[[bytes], bytes]) -> None:
    path.write_bytes(change(path.read_bytes()))


def _flip(data: bytes, positions) -> bytes:
    raw = bytearray(data)
    for position in positions:
        raw[position] ^= 0xFF
    return bytes(raw)


def broken_bags(good: Path, out: Path, seed: int = 0) -> dict[str, Path]:
    """Every structural damage of ``good`` (a bag directory), each a new bag under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    bags: dict[str, Path] = {}

    def variant(name: str, change: Callable[[Path], None]) -> None:
        bag = _copy(good, out, name)
        change(bag)
        bags[name] = bag

    size = storage_file(good).stat().st_size
    variant('truncated_half', lambda b: _rewrite(storage_file(b), lambda d: d[:size // 2]))
    variant('truncated_tail', lambda b: _rewrite(storage_file(b), lambda d: d[:-100]))
    variant('truncated_to_magic', lambda b: _rewrite(storage_file(b), lambda d: d[:8]))
    variant('head_zeroed', lambda b: _rewrite(storage_file(b),
                                              lambda d: bytes(4096) + d[4096:]))
    variant('summary_flipped', lambda b: _rewrite(storage_file(b),
                                                  lambda d: _flip(d, range(size - 600,
                                                                           size - 40))))
    variant('storage_file_empty', lambda b: storage_file(b).write_bytes(b''))
    variant('storage_file_missing', lambda b: storage_file(b).unlink())
    variant('no_metadata', lambda b: (b / 'metadata.yaml').unlink())
    variant('metadata_empty', lambda b: (b / 'metadata.yaml').write_text(''))
    variant('metadata_garbage', lambda b: (b / 'metadata.yaml').write_text(':: [not yaml\n'))
    variant('metadata_truncated', lambda b: _rewrite(b / 'metadata.yaml',
                                                     lambda d: d[:len(d) // 2]))
    variant('metadata_flipped', lambda b: _rewrite(b / 'metadata.yaml',
                                                   lambda d: _flip(d, range(0, len(d), 7))))
    empty_dir = out / 'empty_dir'
    empty_dir.mkdir()
    bags['empty_dir'] = empty_dir
    empty_file = out / 'empty_file.mcap'
    empty_file.write_bytes(b'')
    bags['empty_file'] = empty_file
    not_a_bag = out / 'notes.txt'
    not_a_bag.write_text('not a bag\n')
    bags['text_file'] = not_a_bag
    bags['missing_path'] = out / 'no_such_bag'
    variant('chunk_flipped', lambda b: flip_in_chunk(storage_file(b), 0.5))
    # Random bytes flipped through the file: a length, a value, an index - the CRCs of the
    # chunks, of the data section and of the summary find each.
    for trial in range(3):
        positions = rng.integers(8, size - 8, size=64)
        variant(f'random_flips_{trial}',
                lambda b, p=positions: _rewrite(storage_file(b), lambda d: _flip(d, p)))
    return bags


RANDOM_FLIPS = tuple(f'random_flips_{trial}' for trial in range(3))
#: Damage a reader may not see: none, now that every chunk, the data section and the summary
#: carry a CRC (a flipped byte in a CRC-less, uncompressed chunk was just another value).
MAY_READ: frozenset[str] = frozenset()


def chunk_data_span(storage: Path, index: int = 0) -> tuple[int, int]:
    """Byte offsets [start, end) of the compressed data of chunk ``index`` of an MCAP file."""
    from mcap.reader import make_reader

    with storage.open('rb') as stream:
        chunk = make_reader(stream).get_summary().chunk_indexes[index]
    start = chunk.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4 + 4 + len(chunk.compression) + 8
    return start, start + chunk.compressed_size


def flip_in_chunk(storage: Path, fraction: float, index: int = 0) -> int:
    """Flip the byte ``fraction`` of the way through chunk ``index``'s compressed data."""
    start, end = chunk_data_span(storage, index)
    position = min(end - 1, start + int(fraction * (end - start)))
    _rewrite(storage, lambda d: _flip(d, [position]))
    return position


def content_variants(analysis: str, out: Path, samples: int = 400) -> dict[str, Path]:
    """Sound files, wrong content: a topic of another type, missing, empty; a NaN value."""
    out.mkdir(parents=True, exist_ok=True)
    topics = list(RUNS[analysis])
    first, last = topics[0], topics[-1]
    string = ('std_msgs/msg/String', lambda s, k: {'data': f'sample {k}'})
    msgtype, factory = RUNS[analysis][first]

    def poisoned(s, k, factory=factory):
        values = factory(s, k)
        for key, value in values.items():
            if isinstance(value, float):
                values[key] = math.nan if k == samples // 2 else value
            elif isinstance(value, np.ndarray) and value.dtype == np.float64:
                values[key] = np.full(len(value), math.nan) if k == samples // 2 else value
        return values

    return {
        'wrong_topic_type': write_run_bag(out / 'wrong_topic_type', analysis, samples,
                                          override={first: string}),
        'missing_topic': write_run_bag(out / 'missing_topic', analysis, samples, drop=(last,)),
        'empty_topic': write_run_bag(out / 'empty_topic', analysis, samples, empty=(first,)),
        'non_finite': write_run_bag(out / 'non_finite', analysis, samples,
                                    override={first: (msgtype, poisoned)}),
    }
