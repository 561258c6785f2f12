"""Where the separate-process round trip goes, hop by hop (a measurement, not in `make bench`).

    python -m bench.hop_breakdown --duration 10 --out DIR [--record] [--composed]

Runs ``plant_sim`` (realtime) and ``force_controller`` (``state_feedback_integral``, 500 N) as
two processes, each the real node (on the ``EventsExecutor``, which passes no DDS
``MessageInfo``) with timestamp hooks. Per sample k it lines up, on the monotonic clock:

    plant publish k  (before / after the state topic's ``publish``)
    -> controller's callback entered      (DDS transit + waking the controller)
    -> command published  (``publish`` returned)       controller's callback left
    -> plant's callback entered           (DDS transit + the plant's wait/take: the "take")

and prints the median / p90 of each segment, the controller's callback CPU (thread time; of
it, the command's ``send``) and
the round trip (publish -> take) as the bench defines it. Nothing else subscribes to the
loop's topics unless ``--record`` adds ``bag_recorder`` of the bench's four topics;
``--composed`` runs both nodes in one process (``run_nodes``, as ``compose``). The hooks
cost a few clock reads and list appends per message, so the figures are a little above the
bench's.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ['main', 'segments']

_WARMUP_S = 2.0


def _plant_node(out: str, ros_args: list[str]):
    from hydraulic_plant_sim.plant_sim_node import PlantSimNode

    class TimedPlant(PlantSimNode):
        def __init__(self, **kwargs) -> None:
            self._hop = {name: [] for name in ('pub_seq', 'pub_before', 'pub_after', 'cmd_seq',
                                               'cmd_entry')}
            super().__init__(**kwargs)

        def _publish_sample(self) -> None:
            before = time.monotonic_ns()
            super()._publish_sample()
            hop = self._hop
            hop['pub_after'].append(time.monotonic_ns())
            hop['pub_before'].append(before)
            hop['pub_seq'].append(self._step)

        def _on_command_timed(self, message) -> None:
            entry = time.monotonic_ns()
            hop = self._hop
            hop['cmd_entry'].append(entry)
            hop['cmd_seq'].append(message.sensor_sequence)
            super()._on_command_timed(message)

        def on_shutdown(self) -> None:
            super().on_shutdown()
            np.savez(out, **{name: np.asarray(values, dtype=np.int64)
                             for name, values in self._hop.items()})

    return lambda: TimedPlant(cli_args=ros_args, use_global_arguments=False)


def _controller_node(out: str, ros_args: list[str]):
    from hydraulic_controllers.force_controller_node import ForceControllerNode

    class TimedController(ForceControllerNode):
        def __init__(self, **kwargs) -> None:
            self._hop = {name: [] for name in ('seq', 'entry', 'sent', 'exit', 'cpu',
                                               'send_cpu')}
            super().__init__(**kwargs)
            send = self._output.send

            def timed_send(*args, **kwargs):
                cpu = time.thread_time_ns()
                send(*args, **kwargs)
                self._sent_ns = time.monotonic_ns()
                self._send_cpu_ns = time.thread_time_ns() - cpu
            self._output.send = timed_send

        def _on_sample(self, sample) -> None:
            entry = time.monotonic_ns()
            cpu = time.thread_time_ns()
            self._sent_ns = self._send_cpu_ns = 0
            super()._on_sample(sample)
            hop = self._hop
            hop['send_cpu'].append(self._send_cpu_ns)
            hop['cpu'].append(time.thread_time_ns() - cpu)
            hop['exit'].append(time.monotonic_ns())
            hop['entry'].append(entry)
            hop['sent'].append(self._sent_ns)
            hop['seq'].append(sample.sequence)

        def on_shutdown(self) -> None:
            super().on_shutdown()
            np.savez(out, **{name: np.asarray(values, dtype=np.int64)
                             for name, values in self._hop.items()})

    return lambda: TimedController(cli_args=ros_args, use_global_arguments=False)


def _first_by_sequence(sequence: np.ndarray, *columns: np.ndarray):
    """The first row of each sequence number: (sequences, columns...)."""
    unique, index = np.unique(sequence, return_index=True)
    return (unique, *(column[index] for column in columns))


def segments(plant: dict[str, np.ndarray], controller: dict[str, np.ndarray],
             skip_samples: int) -> dict[str, np.ndarray]:
    """Per answered sample (sequence > ``skip_samples``), each segment of its round trip [us]."""
    p_seq, before, after = _first_by_sequence(plant['pub_seq'], plant['pub_before'],
                                              plant['pub_after'])
    c_seq, entry, sent, left, cpu, send_cpu = _first_by_sequence(
        controller['seq'], controller['entry'], controller['sent'], controller['exit'],
        controller['cpu'], controller['send_cpu'])
    k_seq, take = _first_by_sequence(plant['cmd_seq'], plant['cmd_entry'])
    common = np.intersect1d(np.intersect1d(p_seq, c_seq), k_seq)
    common = common[common > skip_samples]

    def at(seq, column):
        return column[np.searchsorted(seq, common)].astype(np.float64)

    pb, pa = at(p_seq, before), at(p_seq, after)
    ce, cs, cx = at(c_seq, entry), at(c_seq, sent), at(c_seq, left)
    kt = at(k_seq, take)
    us = 1e-3
    return {
        'plant publish call': (pa - pb) * us,
        'publish -> controller callback': (ce - pb) * us,
        'controller callback -> command sent': (cs - ce) * us,
        'command sent -> callback left': (cx - cs) * us,
        'command sent -> plant take': (kt - cs) * us,
        'round trip (publish -> take)': (kt - pb) * us,
        'controller callback CPU': at(c_seq, cpu) * us,
        'controller command send CPU': at(c_seq, send_cpu) * us,
    }


def _report(figures: dict[str, np.ndarray]) -> str:
    samples = len(next(iter(figures.values())))
    lines = [f'{"segment [us]":36s} {"p50":>8s} {"p90":>8s} {"p99":>8s}   ({samples} samples)']
    for name, values in figures.items():
        p50, p90, p99 = np.percentile(values, [50, 90, 99])
        lines.append(f'{name:36s} {p50:8.1f} {p90:8.1f} {p99:8.1f}')
    return '\n'.join(lines)


def _role(argv: list[str]) -> int:
    """``plant OUT --ros-args ...``, ``controller OUT --ros-args ...`` or ``composed PLANT_OUT
    CONTROLLER_OUT --ros-args <plant's> -- --ros-args <controller's>`` (one process)."""
    from hydraulic_common.node_runtime import run_nodes

    role, words = argv[0], argv[1:]
    first = words.index('--ros-args')
    if role == 'composed':
        split = words.index('--')
        factories = [_controller_node(words[1], words[split + 1:]),
                     _plant_node(words[0], words[first:split])]
    elif role == 'plant':
        factories = [_plant_node(words[0], words[first:])]
    else:
        factories = [_controller_node(words[0], words[first:])]
    return run_nodes(factories, ['hop_breakdown'])


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ('plant', 'controller', 'composed'):
        return _role(argv)
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=10.0, help='[s] measured')
    parser.add_argument('--out', type=Path, required=True)
    parser.add_argument('--record', action='store_true', help='with bag_recorder')
    parser.add_argument('--composed', action='store_true',
                        help='plant and controller in one process (as compose)')
    args = parser.parse_args(argv)
    from hydraulic_scenarios.launch_free import (child_environment, executable_command,
                                                 ros_args)

    from bench.graph import RECORDED_TOPICS, _controller_parameters, bench_pythonpath, output_paths

    args.out.mkdir(parents=True, exist_ok=True)
    plant_out, controller_out = args.out / 'hop_plant.npz', args.out / 'hop_controller.npz'
    for path in (plant_out, controller_out):
        path.unlink(missing_ok=True)
    env = child_environment({'PYTHONPATH': bench_pythonpath()})
    module = [sys.executable, '-m', 'bench.hop_breakdown']
    recorder = None
    if args.record:
        _timing, bag_path = output_paths(args.out)
        recorder = subprocess.Popen(
            executable_command('hydraulic_recording', 'bag_recorder')
            + ros_args({'topics': list(RECORDED_TOPICS), 'output_path': str(bag_path)}),
            env=env, stdin=subprocess.DEVNULL, start_new_session=True)
    plant_args = ros_args({'mode': 'realtime', 'start_paused': False,
                           'duration_s': _WARMUP_S + args.duration,
                           'timing_log_path': str(args.out / 'plant_timing.npz')})
    controller_args = ros_args(_controller_parameters())
    if args.composed:             # the controller stays once the plant has finished
        controller = plant = subprocess.Popen(
            module + ['composed', str(plant_out), str(controller_out)] + plant_args + ['--']
            + controller_args, env=env, stdin=subprocess.DEVNULL, start_new_session=True)
    else:
        controller = subprocess.Popen(module + ['controller', str(controller_out)]
                                      + controller_args, env=env, stdin=subprocess.DEVNULL,
                                      start_new_session=True)
        time.sleep(2.0)              # the controller up before the plant's first sample
        plant = subprocess.Popen(module + ['plant', str(plant_out)] + plant_args, env=env,
                                 stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline_s = time.monotonic() + args.duration + 120.0
        while not plant_out.exists() and plant.poll() is None and time.monotonic() < deadline_s:
            time.sleep(0.1)
        time.sleep(0.5)               # the plant's log written whole
    finally:
        for process in (controller, recorder):
            if process is not None:        # its session: a ``ros2 run`` wrapper's child too
                os.killpg(process.pid, signal.SIGINT)
                process.wait(timeout=30.0)
        if plant.poll() is None:
            plant.wait(timeout=30.0)
    with np.load(plant_out) as p, np.load(controller_out) as c:
        plant_log = {name: p[name] for name in p.files}
        controller_log = {name: c[name] for name in c.files}
    print(_report(segments(plant_log, controller_log, int(_WARMUP_S * 1000))))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
