"""Crane-joint experiments from rosbag2 bags (ROS-free: ``rosbags`` only).

The valve input comes from the ``ValveCommand`` topic: each command holds from the stamp of
the sample it answers (``header.stamp``) until the next one - what the plant applies, up to
the loop's own answer delay, which the identification then counts into ``Td`` as it would on
the machine. The stroke comes from ``CraneJointMeasurement``: one sample per encoder update
(``stroke_update_count``), timed by the encoder's own ``stroke_stamp``.

Every way a bag can be unusable ends in one :class:`BagError` from the shared reader
:func:`~hydraulic_recording.bag.read_bag` (through
:func:`~hydraulic_recording.bag.read_bag_columns`, which decodes only the fields
used, with numpy; the same checks) (missing, not a bag, never closed,
truncated, corrupt, topic missing - listing the topics present, wrong type, empty) or
:class:`~hydraulic_identification.core.minimal_model.IdentificationError` (too little data in
the window), with a message that says what to do.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hydraulic_common.core.topics import VALVE_COMMAND, recorded
from hydraulic_recording.bag import read_bag_columns, require_finite
from hydraulic_identification.core.fit_quality import IdentificationError
from hydraulic_identification.core.minimal_model import IdentificationData, segment_by_command_gaps

__all__ = ['DEFAULT_COMMAND_TOPIC', 'DEFAULT_MEASUREMENT_TOPIC', 'SAMPLE_TIMES',
           'load_crane_experiment']

#: How the samples are timed (see :func:`load_crane_experiment`): the encoder's own
#: ``stroke_stamp`` (default, exact), the publish time of the first message carrying each
#: encoder value (what a host sees, without the encoder's update stamps), or the bag's
#: receive times.
SAMPLE_TIMES = ('encoder', 'publish', 'receive')

DEFAULT_COMMAND_TOPIC = recorded(VALVE_COMMAND)
DEFAULT_MEASUREMENT_TOPIC = '/crane_joint_measurement'
_COMMAND_TYPE = 'hydraulic_interfaces/msg/ValveCommand'
_MEASUREMENT_TYPE = 'hydraulic_interfaces/msg/CraneJointMeasurement'


def load_crane_experiment(path: Path | str, command_topic: str = DEFAULT_COMMAND_TOPIC,
                          measurement_topic: str = DEFAULT_MEASUREMENT_TOPIC,
                          valve_index: int = 0, start_s: float = 0.0,
                          end_s: float = 0.0, sample_times: str = 'encoder') -> IdentificationData:
    """The held input and the encoder samples of one joint from a bag.

    Parameters
    ----------
    path : path
        rosbag2 directory (MCAP or sqlite3) or a single storage file.
    command_topic, measurement_topic : str
        ``ValveCommand`` and ``CraneJointMeasurement`` topics (``""``: the defaults).
    valve_index : int
        Entry of ``ValveCommand.current`` driving this joint.
    start_s, end_s : float
        Window of encoder samples, seconds after the first command or sample (``end_s = 0``:
        to the end). Inputs before the window still count (the stroke integrates them).
    sample_times : {'encoder', 'publish', 'receive'}
        ``encoder`` (default): each encoder value at its ``stroke_stamp``, each command from
        the stamp of the sample it answers. ``publish``: as a host without the encoder's
        update stamps sees them - each encoder value at the ``header.stamp`` (publish time)
        of the first message that carries it, so 0-1 ms after the first 1 kHz tick after the
        update (a real host adds its transport latency, which counts into Td). ``receive``:
        values and commands at the bag's receive times; meaningful only for a recording of
        a real-time loop (under lockstep the recorder's clock runs up to seconds ahead of the
        messages it takes late).
    """
    command_topic = command_topic or DEFAULT_COMMAND_TOPIC
    measurement_topic = measurement_topic or DEFAULT_MEASUREMENT_TOPIC
    if sample_times not in SAMPLE_TIMES:
        raise IdentificationError(f'sample_times must be one of {", ".join(SAMPLE_TIMES)}, got '
                                  f'{sample_times!r}')
    if start_s < 0.0 or end_s < 0.0 or (end_s and end_s <= start_s):
        raise IdentificationError(f'window [{start_s:g}, {end_s:g}] s is empty or negative')
    command_fields = ('header.stamp.sec', 'header.stamp.nanosec', 'sensor_sequence', 'current')
    sample_fields = ('stroke_update_count', 'stroke_stamp.sec', 'stroke_stamp.nanosec', 'stroke',
                     'header.stamp.sec', 'header.stamp.nanosec')
    columns, timestamps, _start_ns = read_bag_columns(
        path, {command_topic: _COMMAND_TYPE, measurement_topic: _MEASUREMENT_TYPE},
        {command_topic: command_fields, measurement_topic: sample_fields})
    receive = sample_times != 'encoder'
    if valve_index < 0:
        raise IdentificationError(f'valve_index must be >= 0, got {valve_index}')
    answers = columns[command_topic]
    currents = answers['current']
    if valve_index >= currents.shape[1]:
        raise IdentificationError(
            f'valve_index {valve_index} is beyond the {currents.shape[1]} valve(s) of '
            f'{command_topic}')
    # The first answer to a sample counts (a node's final 0 repeats the last sequence); the
    # first message of each encoder update carries its value.
    _, first = np.unique(answers['sensor_sequence'], return_index=True)
    command_time = (answers['header.stamp.sec'][first]
                    + answers['header.stamp.nanosec'][first] * 1e-9)
    command_received = (timestamps[command_topic][first] * 1e-9 if sample_times == 'receive'
                        else command_time)
    command = currents[first, valve_index].astype(float)
    samples = columns[measurement_topic]
    _, first = np.unique(samples['stroke_update_count'], return_index=True)
    sample_time = (samples['stroke_stamp.sec'][first]
                   + samples['stroke_stamp.nanosec'][first] * 1e-9)
    sample_received = (timestamps[measurement_topic][first] * 1e-9
                       if sample_times == 'receive' else
                       samples['header.stamp.sec'][first]
                       + samples['header.stamp.nanosec'][first] * 1e-9)
    stroke = samples['stroke'][first].astype(float)
    order = np.lexsort((command, command_time))
    command_time, command = (require_finite(path, f'{command_topic} (stamp, current)', v[order])
                             for v in (command_time, command))
    command_received = command_received[order]
    order = np.lexsort((stroke, sample_time))
    sample_time, stroke = (require_finite(path, f'{measurement_topic} (stroke_stamp, stroke)',
                                          v[order]) for v in (sample_time, stroke))
    sample_received = sample_received[order]
    # Repeated stamps (a restarted plant, a duplicated answer): keep the first of each.
    command_keep = np.concatenate([[True], np.diff(command_time) > 0.0])
    sample_keep = np.concatenate([[True], np.diff(sample_time) > 0.0])
    command_time, command = command_time[command_keep], command[command_keep]
    sample_time, stroke = sample_time[sample_keep], stroke[sample_keep]
    command_received = command_received[command_keep]
    sample_received = sample_received[sample_keep]
    # Beyond the last command the input is unknown (the bag lost the end, or the commanding
    # node stopped): only samples up to one encoder interval after it are used.
    covered = sample_time <= command_time[-1] + 0.012
    sample_time, stroke = sample_time[covered], stroke[covered]
    sample_received = sample_received[covered]
    # Where commands are missing (a recorder that fell behind drops messages), the input is
    # unknown: samples that depend on it are left out, and those later than the longest dead
    # time after the gap start a new segment with a stroke offset of its own. (Gaps are found
    # from the stamps also with receive times: a recorder receives in bursts, so the receive
    # times' steps say nothing about lost messages.)
    segment, usable, gaps = segment_by_command_gaps(command_time, sample_time)
    if receive:
        # As a host sees them: the same samples and commands at their receive times; one
        # received no later than an earlier one (same burst) is left out.
        command_keep = command_received > np.maximum.accumulate(
            np.concatenate([[-np.inf], command_received[:-1]]))
        command_time, command = command_received[command_keep], command[command_keep]
        sample_keep = sample_received > np.maximum.accumulate(
            np.concatenate([[-np.inf], sample_received[:-1]]))
        sample_time, stroke = sample_received[sample_keep], stroke[sample_keep]
        segment, usable = segment[sample_keep], usable[sample_keep]
    # Window relative to the first command or sample, on the time base of the samples: not
    # the bag's first receive time, which under use_sim_time is the recorder's clock when it
    # took its first message and so depends on how far behind the recorder ran (two runs of
    # the same lockstep experiment would cut their windows differently).
    origin_s = min(float(command_time[0]), float(sample_time[0]))
    relative = sample_time - origin_s
    inside = relative >= start_s
    if end_s:
        inside &= relative <= end_s
    inside &= usable
    if np.count_nonzero(inside) < 10:
        raise IdentificationError(
            f'only {np.count_nonzero(inside)} encoder samples in the window [{start_s:g}, '
            f'{end_s or relative[-1]:g}] s of {path} (it holds {relative[0]:.3g} .. '
            f'{relative[-1]:.3g} s)')
    kept = segment[inside]
    kept = np.concatenate([[0], np.cumsum(np.diff(kept) > 0)])   # renumber 0, 1, ...
    note = f'; {gaps} gap(s) in the commands' if gaps else ''
    return IdentificationData(command_time, command, sample_time[inside], stroke[inside],
                              source=f'{path} ({command_topic}[{valve_index}], '
                                     f'{measurement_topic}{note}'
                                     + (f'; {sample_times} times' if receive else '') + ')',
                              segment=kept)
