"""``ros2 bag play`` of the pip-only ``ros2`` (tools/ros2_subset) without ROS: its options
and their checks, the topic selection, the QoS it offers from the recorded offers, and the
playback loop itself on a simulated clock (what is published when, /clock, delay, offset,
loop, rate, stop). The subset is imported from its source tree, not from the venv's copy.
tests/process/test_ros2_bag_play.py replays a shipped bag into a running graph.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SUBSET = Path(__file__).resolve().parents[2] / 'tools' / 'ros2_subset'
sys.path.insert(0, str(SUBSET))

from ros2_subset import bag_play, bag_qos, cli  # noqa: E402
from ros2_subset.bag_play import (BagMessage, PlayError, PlayOptions, Schedule,  # noqa: E402
                                  play, play_options, select_topics)
from ros2_subset.bag_qos import (DEFAULT_QOS, QosOverrideError, QosSpec,  # noqa: E402
                                 adapt_offer_to_recorded_offers, qos_overrides_from_yaml)

REPO = Path(__file__).resolve().parents[2]
FORCE_BAG = REPO / 'bags' / 'force_feedback_lockstep'
MS = 1_000_000


def parse(*words: str):
    return cli.command_parser('bag').parse_args(['play', *words])


def options(*words: str) -> PlayOptions:
    return play_options(parse(*words))


# --- options ---------------------------------------------------------------------------------

def test_defaults_are_rosbag2_s() -> None:
    assert options(str(FORCE_BAG)) == PlayOptions(FORCE_BAG, rate=1.0, topics=(), loop=False,
                                                  clock_hz=0.0, delay_s=0.0, start_offset_ns=0,
                                                  wait_acked_ms=-1, qos_overrides_path=None)


def test_every_option_is_read() -> None:
    got = options(str(FORCE_BAG), '-r', '2.5', '--topics', '/a', '/b', '-l', '--clock', '100',
                  '-d', '0.25', '--start-offset', '1.5', '--wait-for-all-acked', '0',
                  '--disable-keyboard-controls', '-s', 'mcap')
    assert got == PlayOptions(FORCE_BAG, 2.5, ('/a', '/b'), True, 100.0, 0.25, 1_500_000_000, 0)
    assert options(str(FORCE_BAG), '--rate', '0.5', '--loop', '--delay', '1').rate == 0.5


def test_clock_without_a_value_is_40_hz_as_rosbag2() -> None:
    assert options(str(FORCE_BAG), '--clock').clock_hz == 40.0
    assert options('--clock', '--', str(FORCE_BAG)).clock_hz == 40.0


@pytest.mark.parametrize(('words', 'line'), [
    (['-r', '0'], 'argument -r/--rate: 0 is not in the valid range (> 0.0)'),
    (['-r', '-1'], 'argument -r/--rate: -1 is not in the valid range (> 0.0)'),
    (['-r', 'fast'], 'argument -r/--rate: fast is not the valid type (float)'),
    (['-r', 'nan'], 'argument -r/--rate: nan is not a finite number'),
    (['--clock', '0'], 'argument --clock: 0 is not in the valid range (> 0.0)'),
    (['-d', '-1'], 'argument -d/--delay: Value -1.0 is less than zero.'),
    (['--start-offset', '-0.5'], 'argument --start-offset: Value -0.5 is less than zero.'),
    (['--wait-for-all-acked', '-3'], 'argument --wait-for-all-acked: Value -3 is less than '
                                     'zero.'),
    (['--wait-for-all-acked', '0.5'], 'argument --wait-for-all-acked: 0.5 is not the valid '
                                      'type (int)'),
    (['-p'], 'argument -p/--start-paused: not provided by this pip-only subset (no keyboard '
             'controls or player services could resume playback)'),
    (['--qos-profile-overrides-path', '/no/such/file.yaml'],
     "argument --qos-profile-overrides-path: can't open '/no/such/file.yaml': no such file"),
])
def test_bad_values_are_one_line(words, line) -> None:
    with pytest.raises(PlayError) as error:
        options(str(FORCE_BAG), *words)
    assert str(error.value) == line


def test_a_missing_bag_is_named() -> None:
    with pytest.raises(PlayError, match=r'^Bag path no_such_bag does not exist\.$'):
        options('no_such_bag')


def test_the_bag_parser_imports_nothing_heavy() -> None:
    probe = ('import sys, ros2_subset.cli as cli; cli.command_parser("bag"); '
             'print(sorted(m for m in sys.modules if m.split(".")[0] in '
             '("rclpy", "yaml", "rosbags", "numpy")))')
    result = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                            timeout=60, env={'PYTHONPATH': str(SUBSET)})
    assert result.stdout.strip() == '[]', result


def test_play_is_provided_and_no_longer_refused() -> None:
    assert 'play' in __import__('ros2_subset.bag', fromlist=['VERBS']).VERBS
    assert 'bag play' not in cli.WHY
    assert '| `ros2 bag play` | provided | |' in cli.verb_table()
    assert '(info, play, record)' in cli.COMMANDS['bag'][1]


# --- topics ----------------------------------------------------------------------------------

def test_topic_selection() -> None:
    bag = ['/actuator_state', '/clock', '/valve_command']
    assert select_topics(bag, [], clock=False) == bag
    assert select_topics(bag, [], clock=True) == ['/actuator_state', '/valve_command']
    assert select_topics(bag, ['/valve_command'], clock=False) == ['/valve_command']
    assert select_topics(bag, ['/clock'], clock=True) == []       # rosbag2 excludes it too
    with pytest.raises(PlayError) as error:
        select_topics(bag, ['/valve_command', '/nope'], clock=False)
    assert str(error.value) == 'topic /nope not in the bag (it has /actuator_state, /clock, ' \
                               '/valve_command)'


# --- QoS -------------------------------------------------------------------------------------

RELIABLE_VOLATILE = QosSpec(history=3, depth=0, reliability=1, durability=2,
                            deadline_ns=bag_qos.INFINITE_NS, lifespan_ns=bag_qos.INFINITE_NS,
                            liveliness=1, liveliness_lease_duration_ns=bag_qos.INFINITE_NS)


def test_offers_that_agree_give_the_first_with_rosbag2_s_history() -> None:
    other_history = QosSpec(**{**RELIABLE_VOLATILE.__dict__, 'history': 1, 'depth': 1000,
                               'lifespan_ns': 5})
    qos, warning = adapt_offer_to_recorded_offers('/t', [RELIABLE_VOLATILE, other_history])
    assert warning is None
    assert qos == QosSpec(**{**RELIABLE_VOLATILE.__dict__, 'history': 1, 'depth': 10})


@pytest.mark.parametrize('field', ['reliability', 'durability', 'deadline_ns', 'liveliness',
                                   'liveliness_lease_duration_ns'])
def test_offers_that_differ_in_compatibility_give_the_default_and_a_warning(field) -> None:
    changed = {'reliability': 2, 'durability': 1, 'deadline_ns': 10 * MS, 'liveliness': 3,
               'liveliness_lease_duration_ns': 10 * MS}[field]
    other = QosSpec(**{**RELIABLE_VOLATILE.__dict__, field: changed})
    qos, warning = adapt_offer_to_recorded_offers('/t', [RELIABLE_VOLATILE, other])
    assert qos == DEFAULT_QOS == QosSpec(1, 10, 1, 2, 0, 0, 0, 0, False)
    assert warning.startswith('Not all original publishers on topic /t offered the same QoS '
                              'profiles.')


def test_no_offers_give_the_default() -> None:
    assert adapt_offer_to_recorded_offers('/t', []) == (DEFAULT_QOS, None)


def test_the_shipped_bag_s_offers_are_read_and_adapted() -> None:
    bag = bag_play._open_bag(FORCE_BAG)
    try:
        offers = bag.offers('/actuator_state')
        start_ns = bag.start_ns
    finally:
        bag.close()
    # A lockstep run's stream: reliable, transient local (the live publishers' offer).
    assert offers == [QosSpec(**{**RELIABLE_VOLATILE.__dict__, 'durability': 1})]
    assert start_ns == 0
    qos, _ = adapt_offer_to_recorded_offers('/actuator_state', offers)
    assert (qos.history, qos.depth, qos.reliability, qos.durability) == (1, 10, 1, 1)


def test_qos_overrides_file_as_rosbag2_reads_it() -> None:
    profiles = qos_overrides_from_yaml({
        '/a': {'history': 'keep_all', 'reliability': 'reliable',
               'durability': 'transient_local', 'deadline': {'sec': 1, 'nsec': 5}},
        '/b': {'depth': 100, 'reliability': 'best_effort'}})
    assert profiles['/a'] == QosSpec(history=2, reliability=1, durability=1,
                                     deadline_ns=1_000_000_005)
    assert profiles['/b'] == QosSpec(history=1, depth=100, reliability=2)
    assert qos_overrides_from_yaml(None) == {}


@pytest.mark.parametrize(('document', 'line'), [
    ({'/a': {'colour': 'red'}}, 'Unexpected key `colour` for QoS profile.'),
    ({'/a': {'reliability': 'reliable'}}, 'History and/or depth settings are required.'),
    ({'/a': {'history': 'keep_last'}}, 'History set to KEEP_LAST without a depth setting.'),
    ({'/a': {'depth': -1}}, '`depth` may not be a negative value.'),
    ({'/a': {'depth': 1, 'deadline': {'sec': 1}}},
     'Time overrides must include both seconds (sec) and nanoseconds (nsec).'),
    ({'/a': {'depth': 1, 'reliability': 'sometimes'}},
     'Unknown reliability policy `sometimes` for QoS profile (one of system_default, '
     'reliable, best_effort).'),
])
def test_bad_qos_overrides_are_one_line(document, line) -> None:
    with pytest.raises(QosOverrideError) as error:
        qos_overrides_from_yaml(document)
    assert str(error.value) == line


# --- the schedule and the loop on a simulated clock -------------------------------------------

def test_schedule_scales_bag_time_by_the_rate_from_one_origin() -> None:
    schedule = Schedule(start_ns=2_000 * MS, rate=4.0, origin_s=10.0)
    assert schedule.due_s(2_000 * MS) == 10.0
    assert schedule.due_s(3_000 * MS) == 10.25
    assert schedule.bag_ns(10.25) == 3_000 * MS
    assert schedule.bag_ns(9.0) == 2_000 * MS        # before the origin: the start time


class SimulatedTime:
    """A monotonic clock that only moves when the player waits (or ``cost_s`` per publish)."""

    def __init__(self, start_s: float = 100.0, cost_s: float = 0.0, stop_at_s=None) -> None:
        self.now_s = start_s
        self.cost_s = cost_s
        self.stop_at_s = stop_at_s
        self.published: list[tuple[float, str, bytes]] = []
        self.clocks: list[tuple[float, int]] = []

    def now(self) -> float:
        return self.now_s

    def wait(self, seconds: float) -> bool:
        target = self.now_s + max(0.0, seconds)
        if self.stop_at_s is not None and target >= self.stop_at_s:
            self.now_s = self.stop_at_s
            return True
        self.now_s = target
        return False

    def publish(self, topic: str, data: bytes) -> None:
        self.published.append((self.now_s, topic, data))
        self.now_s += self.cost_s

    def publish_clock(self, bag_ns: int) -> None:
        self.clocks.append((self.now_s, bag_ns))


def bag_messages(times_ms, topic='/t', start_ns=0):
    """A ``messages()`` factory as the player gets it: those from ``start_ns`` on."""
    messages = [BagMessage(topic, t * MS, f'm{t}'.encode()) for t in times_ms]
    return lambda: (m for m in messages if m.bag_ns >= start_ns)


def run(times_ms, start_ns=0, time_=None, **option_values):
    time_ = time_ or SimulatedTime()
    stats = play(bag_messages(times_ms, start_ns=start_ns), start_ns,
                 PlayOptions(FORCE_BAG, **option_values), time_.publish,
                 publish_clock=time_.publish_clock, now=time_.now, wait=time_.wait)
    return stats, time_


def test_messages_go_out_at_their_bag_time_scaled_by_the_rate() -> None:
    stats, time_ = run([0, 10, 30, 1000], rate=2.0)
    assert [(round(t - 100.0, 9), d) for t, _, d in time_.published] == [
        (0.0, b'm0'), (0.005, b'm10'), (0.015, b'm30'), (0.5, b'm1000')]
    assert stats.published == {'/t': 4} and stats.passes == 1 and not stats.stopped
    assert time_.clocks == []                          # no --clock


def test_lateness_does_not_accumulate() -> None:
    # Each publish costs 0.6 ms of a 1 ms period: every message still leaves at its due time.
    _, time_ = run(range(0, 1000), time_=SimulatedTime(cost_s=0.0006))
    lateness = [t - (100.0 + k * 0.001) for k, (t, _, _) in enumerate(time_.published)]
    assert max(abs(x) for x in lateness) < 1e-9
    # Slower than the bag (1.5 ms each): late, but never later than the work itself makes it.
    _, slow = run(range(0, 100), time_=SimulatedTime(cost_s=0.0015))
    assert slow.published[-1][0] - 100.0 == pytest.approx(99 * 0.0015)


def test_start_offset_skips_the_start_and_plays_the_rest_at_once() -> None:
    _, time_ = run([0, 100, 200, 300], start_ns=150 * MS)
    assert [(round(t - 100.0, 9), d) for t, _, d in time_.published] == [
        (0.05, b'm200'), (0.15, b'm300')]


def test_clock_carries_the_bag_time_at_its_rate_and_holds_the_start_during_the_delay() -> None:
    _, time_ = run([0, 500, 1000], start_ns=0, rate=2.0, clock_hz=10.0, delay_s=0.25)
    # wall 100.0 .. 100.25: the delay (start time held), then 0.5 s of playback at rate 2
    assert [(round(t - 100.0, 9), ns) for t, ns in time_.clocks] == [
        (0.0, 0), (0.1, 0), (0.2, 0), (0.3, 100 * MS), (0.4, 300 * MS), (0.5, 500 * MS),
        (0.6, 700 * MS), (0.7, 900 * MS)]
    assert [round(t - 100.0, 9) for t, _, _ in time_.published] == [0.25, 0.5, 0.75]


def test_loop_plays_again_after_the_delay_until_stopped() -> None:
    time_ = SimulatedTime(stop_at_s=100.95)
    stats, _ = run([0, 100, 200], time_=time_, loop=True, delay_s=0.1)
    # passes of 0.1 s delay + 0.2 s messages; the stop comes in the 4th delay
    assert stats.stopped and stats.passes == 4 and stats.published == {'/t': 9}
    assert [round(t - 100.0, 9) for t, _, _ in time_.published] == [
        0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]


def test_a_stop_ends_playback_before_the_next_message() -> None:
    stats, time_ = run([0, 100, 200, 300], time_=SimulatedTime(stop_at_s=100.15))
    assert stats.stopped and stats.published == {'/t': 2}
