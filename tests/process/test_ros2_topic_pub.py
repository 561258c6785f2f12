"""``ros2 topic pub`` of the pip-only subset (tools/ros2_subset) as a user calls it.

A force controller runs on a realtime plant (100 Hz: a light load); ``ros2 topic pub --once``
sends it a reference on ``/force_controller/reference`` (a zero stamp: "issued on arrival",
which the controller's guard takes as fresh) and the controller's ``~/status`` must then carry
that reference. The other calls check the output, the loop options, stamping with ``auto``
and the one-line refusal of bad input, which needs no graph at all.

The controller subscribes best effort in realtime, and a best-effort reader drops what a
writer sends before the reader has matched it; ``ros2 topic pub --once`` publishes as soon as
*its* side has matched (the real one too). So a reference that the status does not show is
sent again, a few times at most: what is checked is what arrives, not when.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from hydraulic_scenarios.launch_free import ProcessGroup, child_environment, ros_args

REPO = Path(__file__).resolve().parents[2]
ROS2 = shutil.which('ros2')

pytestmark = pytest.mark.skipif(
    ROS2 is None or 'ros2_subset' not in Path(ROS2).read_text(errors='replace'),
    reason='the pip-only ros2 subset is installed in wheel mode only (scripts/setup_venv.sh)')

CALL_TIMEOUT_S = 120.0
REFERENCE_TYPE = 'hydraulic_interfaces/msg/Reference'
STATUS_TYPE = 'hydraulic_interfaces/msg/ControllerStatus'
UNHEARD = '/ros2_subset_pub_unheard'      # a topic nobody subscribes to
WAITING = 'Waiting for at least 1 matching subscription(s)...'
SENDS = 3                                 # tries of a --once reference, see the docstring


def ros2(*args: str, timeout_s: float = CALL_TIMEOUT_S) -> subprocess.CompletedProcess:
    return subprocess.run([ROS2, *args], capture_output=True, text=True, timeout=timeout_s,
                          env=child_environment(), cwd=REPO)


def status(deadline_s: float = 60.0, condition=lambda s: True) -> dict | None:
    """The controller's latest ``~/status`` for which ``condition`` holds (echoed until one
    does or ``deadline_s`` passed: then the last one seen, None if none)."""
    deadline = time.monotonic() + deadline_s
    seen = None
    while True:
        result = ros2('topic', 'echo', '/force_controller/status', STATUS_TYPE, '--once',
                      '--timeout', '10')
        if result.returncode == 0 and result.stdout.endswith('---\n'):
            seen = yaml.safe_load(result.stdout[:-len('---\n')])
            if condition(seen):
                return seen
        if time.monotonic() > deadline:
            return seen


@pytest.fixture(scope='module')
def controller(tmp_path_factory):
    with ProcessGroup(tmp_path_factory.mktemp('ros2_topic_pub') / 'logs') as group:
        group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim',
                    ros_args({'sample_rate_hz': 100.0}))
        group.start('force_controller', 'hydraulic_controllers', 'force_controller')
        running = status(condition=lambda s: s['state'] == 'running')
        group.check_alive()
        assert running is not None and running['state'] == 'running', running
        yield group


def send_reference(values: str, condition, *options: str) -> tuple[list, dict | None]:
    """Publish ``values`` with ``ros2 topic pub --once`` until the status meets ``condition``
    (at most SENDS times); the calls made and the status that met it."""
    calls = []
    for _ in range(SENDS):
        calls.append(ros2('topic', 'pub', '--once', *options, '/force_controller/reference',
                          REFERENCE_TYPE, values))
        assert calls[-1].returncode == 0, calls[-1]
        seen = status(deadline_s=15.0, condition=condition)
        if seen is not None and condition(seen):
            return calls, seen
    return calls, None


def test_pub_once_sets_the_force_controller_s_reference(controller) -> None:
    calls, seen = send_reference('{value: [321.0]}', lambda s: s['reference'] == [321.0])
    assert seen is not None, (calls, status())
    assert seen['state'] in ('running', 'stale_reference')   # held after reference_timeout_s
    lines = calls[0].stdout.splitlines()
    assert lines[-3:] == [
        'publisher: beginning loop',
        'publishing #1: hydraulic_interfaces.msg.Reference(header=std_msgs.msg.Header('
        "stamp=builtin_interfaces.msg.Time(sec=0, nanosec=0), frame_id=''), value=[321.0], "
        'first_derivative=[], second_derivative=[])',
        ''], calls[0].stdout
    assert set(lines[:-3]) <= {WAITING}           # --once waits for one subscription
    assert calls[0].stderr == ''
    controller.check_alive()


def test_pub_times_sends_a_reference_the_controller_rejects_and_counts(controller) -> None:
    before = status()
    assert before is not None
    # Two values for a one-channel controller: rejected (size), counted in references_rejected.
    result = ros2('topic', 'pub', '-t', '3', '-r', '10', '-p', '2',
                  '/force_controller/reference', REFERENCE_TYPE, '{value: [1.0, 2.0]}')
    assert result.returncode == 0, result
    published = [line for line in result.stdout.splitlines() if line.startswith('publishing')]
    assert published == ['publishing #2: hydraulic_interfaces.msg.Reference(header='
                         'std_msgs.msg.Header(stamp=builtin_interfaces.msg.Time(sec=0, '
                         "nanosec=0), frame_id=''), value=[1.0, 2.0], first_derivative=[], "
                         'second_derivative=[])'], result.stdout
    after = status(condition=lambda s: s['references_rejected'] > before['references_rejected'])
    assert after['references_rejected'] > before['references_rejected'], (before, after)
    assert after['references_rejected'] <= before['references_rejected'] + 3
    assert after['reference'] == before['reference']      # the rejected value was not taken


def test_pub_stamps_a_header_given_as_auto_at_each_publish() -> None:
    echo = subprocess.Popen([ROS2, 'topic', 'echo', '/ros2_subset_pub_stamped', REFERENCE_TYPE,
                             '--once'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=child_environment(), cwd=REPO,
                            start_new_session=True)
    # Until stopped (-t 0, the default): the echo may match after the first messages.
    pub = subprocess.Popen([ROS2, 'topic', 'pub', '-w', '1', '-r', '10',
                            '/ros2_subset_pub_stamped', REFERENCE_TYPE,
                            '{header: auto, value: [1.5]}'],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env=child_environment(), cwd=REPO, start_new_session=True)
    try:
        echoed, echo_errors = echo.communicate(timeout=CALL_TIMEOUT_S)
    finally:
        for process in (pub, echo):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGINT)
        published, _ = pub.communicate(timeout=60)
    assert echo.returncode == 0, echo_errors
    message = yaml.safe_load(echoed[:-len('---\n')])
    assert message['value'] == [1.5]
    assert message['header']['stamp']['sec'] > 0 and message['header']['frame_id'] == ''
    stamps = [line.split('stamp=builtin_interfaces.msg.Time(sec=')[1].split(')')[0]
              for line in published.splitlines() if line.startswith('publishing #')]
    assert len(stamps) >= 1 and len(set(stamps)) == len(stamps)   # a new stamp every time


def test_pub_loop_prints_every_nth_message_and_ends_after_times() -> None:
    result = ros2('topic', 'pub', '-w', '0', '-t', '3', '-r', '20', '-p', '2', UNHEARD,
                  'std_msgs/msg/String', 'data: hi')
    assert (result.returncode, result.stderr) == (0, ''), result
    assert result.stdout == "publisher: beginning loop\npublishing #2: std_msgs.msg.String(" \
        "data='hi')\n\n"


def test_pub_once_gives_up_waiting_after_max_wait_time() -> None:
    result = ros2('topic', 'pub', '-1', '--max-wait-time-secs', '0.5', UNHEARD,
                  'std_msgs/msg/String')
    assert result.returncode == 1
    assert result.stdout.splitlines()[0] == WAITING
    assert result.stderr.strip() == 'Timed out waiting for subscribers: Expected 1 subcribers ' \
        'but only got 0 subscribers'     # sic, ros2topic's text


@pytest.mark.parametrize(('message_type', 'values', 'error'), [
    (REFERENCE_TYPE, '{valeu: [1.0]}',
     "Failed to populate field: 'Reference' object has no attribute 'valeu'"),
    (REFERENCE_TYPE, '{value: high}',
     "Failed to populate field: cannot use a str to initialize an array with typecode 'd'"),
    ('std_msgs/msg/UInt8', '{data: 300}',
     "Failed to populate field: The 'data' field must be an unsigned integer in [0, 255]"),
    (REFERENCE_TYPE, '321.0', 'The passed value needs to be a dictionary in YAML format'),
    ('hydraulic_interfaces/msg/Referense', '{}', 'The passed message type is invalid'),
])
def test_bad_input_is_one_line_and_exit_1_before_any_wait(message_type, values, error) -> None:
    # --once waits for a subscription, and nobody listens on UNHEARD: the call ends only
    # because the values are judged first (ros2topic judges them after the wait).
    result = ros2('topic', 'pub', '--once', UNHEARD, message_type, values)
    assert (result.returncode, result.stdout, result.stderr) == (1, '', error + '\n'), result


def test_pub_option_errors_are_argparse_s() -> None:
    result = ros2('topic', 'pub', '--once', '--times', '2', UNHEARD, 'std_msgs/msg/String')
    assert result.returncode == 2
    assert 'argument -t/--times: not allowed with argument -1/--once' in result.stderr
