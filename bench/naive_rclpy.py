"""Baseline: the naive rclpy 1 kHz loop - a timer and ``rclpy.spin_once`` - as two processes.

``ping`` publishes an ``ActuatorState`` from a 1 ms timer callback; ``pong`` answers each with a
``ValveCommand`` carrying its sequence, from its subscription callback. Both spin with
``rclpy.spin_once(node, timeout_sec=...)`` in a ``while`` loop, default QoS (reliable, depth 10):
the loop of ``docs/ros2-from-pypi.md`` that the project's loop must beat. ``ping`` writes the
same timestamps as plant_sim's timing log (see :mod:`bench.stats`; a tick "takes" the answer
at the next tick) and exits after ``--duration``.

    python -m bench.naive_rclpy ping --duration 60 --out ping.npz
    python -m bench.naive_rclpy pong
"""

from __future__ import annotations

import signal
import time

from bench.loop_cli import loop_arguments

__all__ = ['main']


def _ping(duration_s: float, out: str, period_s: float, started_file: str | None) -> int:
    import rclpy
    from hydraulic_common.core.timing_log import StepTimingLog
    from hydraulic_interfaces.msg import ActuatorState, ValveCommand

    rclpy.init()
    node = rclpy.create_node('bench_naive_ping')
    log = StepTimingLog(out, period_s)
    publisher = node.create_publisher(ActuatorState, 'bench_ping', 10)
    state = {'sequence': 0, 'running': False}

    def on_answer(message: ValveCommand) -> None:
        log.command_s.append(time.monotonic())
        log.command_sequence.append(message.sensor_sequence)

    node.create_subscription(ValveCommand, 'bench_pong', on_answer, 10)
    message = ActuatorState()

    def on_tick() -> None:
        if not state['running']:
            return
        now = time.monotonic()
        sequence = state['sequence']
        if sequence > 0:
            log.step_s.append(now)          # the previous tick's answer is due now
            log.step_index.append(sequence - 1)
        else:
            log.start_s = now               # the timer's schedule: tick 0 + k period
        message.sequence = sequence
        message.header.stamp = node.get_clock().now().to_msg()
        log.publish_s.append(now)
        log.publish_sequence.append(sequence)
        publisher.publish(message)
        state['sequence'] = sequence + 1

    node.create_timer(period_s, on_tick)
    deadline = time.monotonic() + 30.0
    while publisher.get_subscription_count() < 1 or node.count_publishers('/bench_pong') < 1:
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() > deadline:
            print('ping: no pong within 30 s', flush=True)
            return 1
    time.sleep(0.5)                          # let the pong's reader match ours
    running_since_s = time.monotonic()
    state['running'] = True
    if started_file:
        open(started_file, 'w').close()
    while time.monotonic() - running_since_s < duration_s:
        rclpy.spin_once(node, timeout_sec=0.1)
    state['running'] = False
    log.save()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _pong() -> int:
    import rclpy
    from hydraulic_interfaces.msg import ActuatorState, ValveCommand

    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bench_naive_pong')
    publisher = node.create_publisher(ValveCommand, 'bench_pong', 10)
    answer = ValveCommand(current=[0.0])

    def on_ping(message: ActuatorState) -> None:
        answer.header.stamp = message.header.stamp
        answer.sensor_sequence = message.sequence
        publisher.publish(answer)

    node.create_subscription(ActuatorState, 'bench_ping', on_ping, 10)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    while not stop:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    args = loop_arguments(__doc__, argv, roles=('ping', 'pong'))
    if args.role == 'ping':
        return _ping(args.duration, args.out, 1.0 / args.rate, args.started_file)
    return _pong()


if __name__ == '__main__':
    raise SystemExit(main())
