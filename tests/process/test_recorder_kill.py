"""bag_recorder as a process: SIGINT/SIGTERM at any moment leave a complete bag (many trials);
SIGKILL loses at most about one flush period (0.5 s), and salvage_bag makes the rest readable.

Two figures per kill: the age at the kill of the newest message in the file (by its receive
time: the flush bound), and the samples a live subscriber in this process had received that the
salvaged bag lacks (adds what the recorder had not yet taken from DDS: its lag, load-dependent).
"""

from __future__ import annotations

import json
import random
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from ruamel.yaml import YAML

from hydraulic_common.core.topics import ACTUATOR_STATE, PLANT_STATUS, recorded
from hydraulic_scenarios.launch_free import (GraphProbe, ProcessGroup, child_environment,
                                             executable_command, ros_args)
from hydraulic_recording.bag import COUNTS_FILE, BagError, read_bag
from plant_parameters import EVERY_SAMPLE

STATE = recorded(ACTUATOR_STATE)
FLUSH_PERIOD_S = 0.5
RATE_HZ = 1000.0   # plant_sim's default sample rate


def _follow(probe: GraphProbe) -> list[int]:
    """Sequence numbers of the plant's samples as a live subscriber receives them."""
    from hydraulic_common.qos import stream_subscriber_qos
    from hydraulic_interfaces.msg import ActuatorState

    seen: list[int] = []
    probe.node.create_subscription(ActuatorState, STATE, lambda m: seen.append(m.sequence),
                                   stream_subscriber_qos(realtime=True))   # as the stream
    return seen


def _recorder(group: ProcessGroup, name: str, bag: Path, storage: str):
    return group.start(name, 'hydraulic_recording', 'bag_recorder', ros_args({
        'topics': [STATE, recorded(PLANT_STATUS)], 'output_path': str(bag), 'storage': storage,
        'flush_period_s': FLUSH_PERIOD_S}) + ['-r', f'__node:={name}'])


def _sequences(bag: Path) -> np.ndarray:
    return np.array([m.sequence for m in read_bag(bag, [STATE]).messages[STATE]])


@pytest.mark.parametrize('storage, seed', [('mcap', 1), ('sqlite3', 2), ('mcap', 3)])
def test_sigkill_loses_at_most_about_one_flush_period(tmp_path, storage, seed):
    bag = tmp_path / 'bag'
    with ProcessGroup(tmp_path / 'logs') as group:
        probe = GraphProbe()
        try:
            seen = _follow(probe)
            recorder = _recorder(group, 'bag_recorder', bag, storage)
            group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim',
                        ros_args(EVERY_SAMPLE))
            probe.wait_until(probe.latched_flag('/bag_recorder/ready'), 60.0,
                             'the recorder to be ready', group)
            probe.wait_until(lambda: seen, 60.0, 'samples at the live subscriber', group)
            probe.spin_for(random.Random(seed).uniform(1.6, 2.6))
            seen_at_kill = seen[-1]
            killed_at_ns = time.time_ns()   # the recorder's clock: system time (no sim time)
            recorder.kill()
            assert recorder.process.wait(10.0) == -signal.SIGKILL
        finally:
            probe.close()
        # The plant is stopped on leaving the group; its exit code is not this test's subject
        # (a reliable reader killed under it slows its exit by seconds: see the note).

    with pytest.raises(BagError, match='salvage_bag'):
        read_bag(bag, [STATE])
    # The supported read-back: the installed CLI, as a user would run it.
    salvaged = tmp_path / 'salvaged'
    result = subprocess.run(executable_command('hydraulic_recording', 'salvage_bag')
                            + [str(bag), '--out', str(salvaged)], env=child_environment(),
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    contents = read_bag(salvaged, [STATE])
    sequences = np.array([m.sequence for m in contents.messages[STATE]])
    assert len(sequences) > 500
    assert np.array_equal(sequences, np.arange(sequences[0], sequences[0] + len(sequences)))
    # The flush bound: the newest message in the file was received (bag time = receive time)
    # at most flush_period_s + one timer tick (0.1 s) before the kill (the exact bound is
    # tests/core/test_bag_salvage.py's, on a fake clock); the tolerance here is for a loaded
    # machine's scheduling (one kill of 15 here saw the recorder stalled for 3.8 s).
    horizon_s = (killed_at_ns - contents.timestamps[STATE][-1]) * 1e-9
    # Against the live subscriber: also what the recorder had not yet taken from DDS (its lag
    # behind this process, which depends on the machine's load: reported, not asserted).
    lost_s = (seen_at_kill - sequences[-1]) / RATE_HZ
    print(f'{storage}: killed at sample {seen_at_kill}, salvaged up to {sequences[-1]}: '
          f'{lost_s * 1e3:.0f} ms lost against a live subscriber, newest message in the file '
          f'received {horizon_s * 1e3:.0f} ms before the kill ({len(sequences)} samples kept)')
    assert horizon_s <= FLUSH_PERIOD_S + 1.5
    # The sidecar holds the counts of the last flush: no more than the file holds.
    counts = json.loads((bag / COUNTS_FILE).read_text())
    assert counts['complete'] is False
    assert 0 < counts['topics'][STATE]['written'] <= len(sequences)


def _metadata_counts(bag: Path) -> dict:
    metadata = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())
    return json.loads(metadata['rosbag2_bagfile_information']['custom_data']['recorder_counts'])


TRIALS_AT_ONCE = 4    # recorders started together: one start-up's wait instead of four


def _stop_each_at_its_moment(probe: GraphProbe, group: ProcessGroup, trials: dict) -> dict:
    """Signal each of ``trials`` (``number: (signal, storage, when, recorder)``) at its moment
    (as soon as it is in the graph, or ``when`` s after it is ready), without waiting for one
    to exit before the next is due; then the exit code of each."""
    ready = {number: probe.latched_flag(f'/{recorder.name}/ready')
             for number, (_, _, _, recorder) in trials.items()}
    due: dict[int, float] = {}
    pending = set(trials)
    deadline = time.monotonic() + 60.0
    while pending:
        if time.monotonic() > deadline:
            raise AssertionError(f'trials {sorted(pending)} never got to their moment')
        group.check_alive()
        probe.spin_for(0.005)
        names = probe.node.get_node_names()
        now = time.monotonic()
        for number in sorted(pending):
            stop_signal, _storage, when, recorder = trials[number]
            if number not in due:
                if when == 'started' and recorder.name in names:
                    due[number] = now
                elif when != 'started' and ready[number]():
                    due[number] = now + when
            if number in due and now >= due[number]:
                recorder.signal(stop_signal)      # its group: ros2 run and the node
                pending.discard(number)
    codes = {}
    for number, (_, _, _, recorder) in trials.items():
        try:
            codes[number] = recorder.process.wait(group.stop_timeout_s)
        except subprocess.TimeoutExpired:
            codes[number] = None      # reported below with its log; the group kills it
        group.stop(recorder)
    return codes


def test_sigint_and_sigterm_at_any_moment_leave_a_complete_bag(tmp_path):
    rng = random.Random(8)
    # (signal, storage, when): 'started' = as soon as the node is in the graph (before it is
    # ready, maybe before it has subscribed), else seconds after it is ready.
    trials = [(signal.SIGINT, 'mcap', 'started'), (signal.SIGTERM, 'sqlite3', 'started')] + [
        (rng.choice([signal.SIGINT, signal.SIGTERM]), rng.choice(['mcap', 'sqlite3']),
         rng.uniform(0.0, 1.5)) for _ in range(6)]
    probe = GraphProbe()
    outcomes = []
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            plant = group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim',
                                ros_args(EVERY_SAMPLE))
            for first in range(0, len(trials), TRIALS_AT_ONCE):
                batch = {}
                for number in range(first, min(first + TRIALS_AT_ONCE, len(trials))):
                    stop_signal, storage, when = trials[number]
                    recorder = _recorder(group, f'recorder_{number}', tmp_path / f'bag_{number}',
                                         storage)
                    batch[number] = (stop_signal, storage, when, recorder)
                codes = _stop_each_at_its_moment(probe, group, batch)
                for number, (stop_signal, storage, when, recorder) in batch.items():
                    outcomes.append((number, stop_signal, storage, when, codes[number],
                                     tmp_path / f'bag_{number}', recorder.log_path.read_text()))
            assert group.stop(plant, signal.SIGINT) == 0
    finally:
        probe.close()
    for number, stop_signal, storage, when, code, bag, log in outcomes:
        trial = f'trial {number} ({signal.Signals(stop_signal).name}, {storage}, {when})'
        assert code == 0, f'{trial}: exit {code}\n{log[-2000:]}'
        assert (bag / 'metadata.yaml').is_file(), trial
        counts = json.loads((bag / COUNTS_FILE).read_text())
        assert counts['complete'] is True, trial
        subscribed = read_bag(bag, [], require_messages=False)    # opens: a complete bag
        assert subscribed.messages == {}
        sequences = np.array([], dtype=np.int64)
        if STATE in counts['topics']:   # a stop before discovery leaves a bag without topics
            messages = read_bag(bag, [STATE], require_messages=False).messages[STATE]
            sequences = np.array([m.sequence for m in messages], dtype=np.int64)
            if len(sequences):
                assert np.array_equal(sequences, np.arange(
                    sequences[0], sequences[0] + len(sequences))), trial
            assert counts['topics'][STATE]['received'] == len(sequences), trial
            assert counts['topics'][STATE]['written'] == len(sequences), trial
            assert _metadata_counts(bag)[STATE] == {'received': len(sequences),
                                                    'written': len(sequences)}, trial
            assert f'{STATE} [hydraulic_interfaces/msg/ActuatorState]: received ' \
                   f'{len(sequences)}, written {len(sequences)}' in log, trial
        if when != 'started':
            assert len(sequences) > 0, trial
