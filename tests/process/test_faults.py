"""Dead and signalled processes (issue 8, part 3), in realtime mode as on a rig.

* SIGINT/SIGTERM to any node: exit code 0, and a final all-zero valve command from every node
  that owns a valve.
* ``kill -9`` of the controller mid-run: the plant's watchdog puts the valve at 0 A within
  ``command_timeout_s`` + 1 ms, the plant keeps publishing, the recorder keeps recording; a
  restarted controller resumes the loop.
* ``kill -9`` of the plant: every controller notices (state ``stale_sensor``) and stops
  commanding after one zero command.

Realtime on a loaded machine is late by tens of ms at times, so no assertion is on wall-clock
latency. The watchdog counts simulated time from the last command the plant took, which is
what the bound uses (hydraulic_scenarios.core.watchdog_analysis); the wall-clock figure,
kill -> 0 A, is printed (and measured by ``make bench``).
"""

from __future__ import annotations

import dataclasses
import signal
import time
from dataclasses import dataclass, field

import numpy as np
import pytest

from hydraulic_common.conversions import stamp_to_seconds
from hydraulic_common.core.topics import (ACTUATOR_STATE, CRANE_JOINT_MEASUREMENT,
                                          FORCE_SENSOR_STATE, PLANT_STATUS, STEWART_SENSORS,
                                          VALVE_COMMAND, recorded)
from hydraulic_scenarios.launch_free import GraphProbe, ProcessGroup, ros_args
from hydraulic_recording.bag import read_messages
from watchdog_readoff import plant_run
from plant_parameters import EVERY_SAMPLE

PERIOD_S = 1e-3              # plant sample period (1 kHz default)
COMMAND_TIMEOUT_S = 0.02     # plant watchdog default
STARTUP_TIMEOUT_S = 60.0     # discovery on a loaded 2-core machine
# The environment moves the rod (3 mm at 1 Hz), so successive force-loop commands differ: the
# last command the plant took is then visible as the last change of the applied current (in a
# still steady state two answers can be equal to the last bit, which would hide it).
MOVING_LOAD = {'disturbance_enabled': True, 'disturbance_amplitude_m': 0.003,
               'disturbance_frequency_hz': 1.0}


@dataclass(frozen=True)
class Loop:
    """A plant model and the node that drives its valves."""

    name: str
    package: str
    executable: str
    model: str
    state_topic: str
    parameters: dict = field(default_factory=dict)
    has_status: bool = True

    def __str__(self) -> str:
        return self.name


LOOPS = [
    Loop('force', 'hydraulic_controllers', 'force_controller', 'force_actuator',
         ACTUATOR_STATE, {'reference_force_n': 500.0}),
    Loop('pwm', 'hydraulic_controllers', 'pwm_force_controller', 'pwm_force_sensor',
         FORCE_SENSOR_STATE, {}),
    Loop('stewart', 'hydraulic_controllers', 'stewart_controller', 'stewart_platform',
         STEWART_SENSORS, {}),
    Loop('crane', 'hydraulic_controllers', 'crane_controller', 'crane_joint',
         CRANE_JOINT_MEASUREMENT, {}),
    Loop('excitation', 'hydraulic_identification', 'crane_excitation', 'crane_joint',
         CRANE_JOINT_MEASUREMENT, {'exit_when_done': False, 'duration_s': 600.0},
         has_status=False),
]


class CommandTap:
    """Every ValveCommand the probe sees, with the probe's wall-clock receive time."""

    def __init__(self, probe: GraphProbe, topic: str = recorded(VALVE_COMMAND)) -> None:
        from hydraulic_common.qos import stream_subscriber_qos
        from hydraulic_interfaces.msg import ValveCommand

        self.received: list[tuple[float, tuple[float, ...]]] = []
        self.stamps_s: list[float] = []     # header stamp of each (the sample it answers)

        def on_command(message) -> None:
            self.received.append((time.time(), tuple(message.current)))
            self.stamps_s.append(stamp_to_seconds(message.header.stamp))

        # Best effort: the realtime streams are (hydraulic_common.qos).
        probe.node.create_subscription(ValveCommand, topic, on_command,
                                       stream_subscriber_qos(realtime=True))

    def count(self) -> int:
        return len(self.received)

    def nonzero(self) -> int:
        return sum(1 for _t, current in self.received if any(current))


class StatusTap:
    """The ``state`` of every ControllerStatus on ``topic``, with receive times."""

    def __init__(self, probe: GraphProbe, topic: str) -> None:
        from hydraulic_common.qos import stream_subscriber_qos
        from hydraulic_interfaces.msg import ControllerStatus

        self.states: list[tuple[float, str]] = []
        probe.node.create_subscription(
            ControllerStatus, topic,
            lambda message: self.states.append((time.time(), message.state)),
            stream_subscriber_qos(realtime=True))


def _start_loop(group: ProcessGroup, loop: Loop, name: str | None = None):
    # A restart keeps the node's name (``name`` only labels the process and its log).
    return group.start(name or loop.executable, loop.package, loop.executable,
                       ros_args(loop.parameters))


def _start_plant(group: ProcessGroup, model: str, **parameters):
    return group.start('plant_sim', 'hydraulic_plant_sim', 'plant_sim',
                       ros_args({'model': model, **EVERY_SAMPLE, **parameters}))


def _start_commanding(group: ProcessGroup, probe: GraphProbe, tap, loop: Loop):
    """plant_sim and ``loop``'s node started and 300 commands seen: ``(plant, node)``."""
    plant = _start_plant(group, loop.model)
    node = _start_loop(group, loop)
    probe.wait_until(lambda: tap.count() >= 300, STARTUP_TIMEOUT_S,
                     f'300 commands from {loop.executable}', group)
    return plant, node


def _kill_9(node) -> None:
    """SIGKILL ``node`` and wait; its exit is expected, so the group does not report it."""
    node.kill()
    node.returncode = node.process.wait()
    assert node.returncode == -signal.SIGKILL


# --- SIGINT / SIGTERM ----------------------------------------------------------------------

@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM],
                         ids=['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('loop', LOOPS, ids=str)
def test_a_signal_stops_a_valve_owner_with_a_final_zero_command(tmp_path, loop, stop_signal):
    probe = GraphProbe()
    try:
        tap = CommandTap(probe)
        with ProcessGroup(tmp_path / 'logs') as group:
            plant, node = _start_commanding(group, probe, tap, loop)
            assert group.stop(node, stop_signal) == 0, node.log_tail()
            # The node has exited: what it sent last is on its way to the probe, which may
            # lag the 1 kHz stream on a loaded machine. Wait for it, not a fixed time.
            probe.wait_until(lambda: tap.received and not any(tap.received[-1][1]), 30.0,
                             f'the final zero command of {loop.executable}')
            assert group.stop(plant, signal.SIGINT) == 0, plant.log_tail()
        assert tap.received[-1][1] == (0.0,) * len(tap.received[-1][1]), \
            f'last command of {loop.executable} was {tap.received[-1][1]}, not 0'
        if loop.name in ('force', 'pwm', 'excitation'):
            # These drive the valve off zero during the run: the final 0 is a real change.
            assert tap.nonzero() > 100
    finally:
        probe.close()


@pytest.mark.parametrize('stop_signal', ['SIGINT', 'SIGTERM'])
def test_a_signal_stops_every_other_node_with_exit_code_0(tmp_path, stop_signal):
    # plant_sim and force_controller alone: tests/process/test_recording_and_signals.py.
    # The three started together (one start-up wait instead of three), stopped one by one.
    nodes = {'bag_recorder': ('hydraulic_recording',
                              {'topics': [recorded(ACTUATOR_STATE)],
                               'output_path': str(tmp_path / 'bag')}),
             'identifier': ('hydraulic_identification', {}),
             'pose_observer': ('stewart_observer', {})}
    probe = GraphProbe()
    try:
        with ProcessGroup(tmp_path / 'logs') as group:
            started = {executable: group.start(executable, package, executable,
                                               ros_args(parameters))
                       for executable, (package, parameters) in nodes.items()}
            probe.wait_until(lambda: set(nodes) <= set(probe.node.get_node_names()),
                             STARTUP_TIMEOUT_S, f'{", ".join(nodes)} to appear', group)
            codes = {executable: group.stop(node, getattr(signal, stop_signal))
                     for executable, node in started.items()}
            assert codes == dict.fromkeys(nodes, 0), \
                '\n'.join(node.log_tail() for node in started.values())
        assert (tmp_path / 'bag' / 'metadata.yaml').is_file()
    finally:
        probe.close()


# --- kill -9 of the controller ---------------------------------------------------------------

def _longest_pause_s(stamps_s: np.ndarray, killed_at: float) -> float:
    """The longest pause between two publications of the plant from 0.1 s before to 3 s after
    the kill [s] (printed: with Fast DDS's shared-memory transport it was up to 1 s here)."""
    near = stamps_s[(stamps_s > killed_at - 0.1) & (stamps_s < killed_at + 3.0)]
    return float(np.diff(near).max()) if near.size > 1 else 0.0


def _kill_and_restart(out_dir):
    """The plant commanded by a controller that is killed (-9) and, 1 s later, restarted; the
    recorded run and the wall times of the kill, the restart and the end."""
    bag = out_dir / 'bag'
    loop = LOOPS[0]
    probe = GraphProbe()
    try:
        tap = CommandTap(probe)
        with ProcessGroup(out_dir / 'logs') as group:
            recorder = group.start('bag_recorder', 'hydraulic_recording', 'bag_recorder',
                                   ros_args({'topics': [recorded(ACTUATOR_STATE),
                                                        recorded(VALVE_COMMAND),
                                                        recorded(PLANT_STATUS)],
                                             'output_path': str(bag)}))
            plant = _start_plant(group, loop.model, start_paused=True, **MOVING_LOAD)
            controller = _start_loop(group, loop)
            probe.wait_until(probe.latched_flag('/bag_recorder/ready'), STARTUP_TIMEOUT_S,
                             'the recorder to be ready', group)
            probe.call_trigger('/plant_sim/start', 30.0)
            probe.wait_until(lambda: tap.count() >= 1500, STARTUP_TIMEOUT_S,
                             '1.5 s of commands', group)
            killed_at = time.time()
            _kill_9(controller)
            probe.spin_for(1.0)
            before_restart = tap.count()
            restarted_at = time.time()
            restarted = _start_loop(group, loop, name='force_controller_restarted')
            probe.wait_until(lambda: tap.count() >= before_restart + 1500, STARTUP_TIMEOUT_S,
                             '1.5 s of commands from the restarted controller', group)
            restart_stopped_at = time.time()
            assert group.stop(restarted, signal.SIGINT) == 0, restarted.log_tail()
            assert group.stop(plant, signal.SIGINT) == 0, plant.log_tail()
            assert group.stop(recorder, signal.SIGINT) == 0, recorder.log_tail()
    finally:
        probe.close()
    run = plant_run(message for _t, message in read_messages(bag, [recorded(ACTUATOR_STATE)])
                    [recorded(ACTUATOR_STATE)])
    return run, killed_at, restarted_at, restart_stopped_at


def test_kill_9_of_the_controller_closes_the_valve_and_a_restart_resumes(tmp_path):
    # One kill, no second chance: on the loopback-UDP transport a dead reader cannot hold the
    # plant's publish() (docs/safety.md, "A dead peer"), so the release shows on the wall clock.
    run, killed_at, restarted_at, restart_stopped_at = _kill_and_restart(tmp_path)
    print(f'longest pause of the plant around the kill: '
          f'{_longest_pause_s(run.stamps_s, killed_at) * 1e3:.1f} ms')
    forces_n = np.array([m.force for m in run.samples])

    # The release still in place when the controller was restarted, the valve at 0 until the
    # restarted controller answers.
    run.check_release(killed_at, restarted_at, PERIOD_S, COMMAND_TIMEOUT_S, 'kill -9',
                      'the kill', 200,
                      'the plant stopped publishing while the controller was dead')
    # The restarted controller took over: its commands are applied and release the watchdog.
    resumed = (run.stamps_s > restarted_at) & (run.stamps_s < restart_stopped_at)
    assert run.commanded(resumed)
    print(f'after the restart: mean force {np.mean(forces_n[resumed]):.0f} N, '
          f'watchdog active in {np.mean(run.timed_out[resumed]) * 100:.1f} % of the samples')


@pytest.mark.parametrize('reliable', [False, True], ids=['best_effort', 'reliable'])
def test_the_plant_stops_promptly_after_its_controller_was_killed(tmp_path, reliable):
    # Best effort (realtime's default): nothing to acknowledge, the plant's shutdown waits for
    # no reader. Reliable (both QoS overrides): a killed reader stays matched until its DDS
    # lease ends (Fast DDS: 20 s) and never acknowledges; the shutdown waits for it only within
    # its budget (0.25 s once the commands have stopped; before, 5 s per writer), says so, and
    # exits with 0.
    loop = LOOPS[0]
    if reliable:
        loop = dataclasses.replace(loop, parameters={
            **loop.parameters, f'qos_overrides./{ACTUATOR_STATE}.subscription.reliability':
            'reliable'})
    probe = GraphProbe()
    try:
        tap = CommandTap(probe)
        with ProcessGroup(tmp_path / 'logs') as group:
            plant = _start_plant(group, loop.model, **({
                f'qos_overrides./{ACTUATOR_STATE}.publisher.reliability': 'reliable'}
                if reliable else {}))
            controller = _start_loop(group, loop)
            probe.wait_until(lambda: tap.count() >= 300, STARTUP_TIMEOUT_S,
                             f'300 commands from {loop.executable}', group)
            _kill_9(controller)
            probe.spin_for(0.5)   # > realtime_max_lag_s + command_timeout_s: watchdog tripped
            assert group.stop(plant, signal.SIGINT) == 0, plant.log_tail()
    finally:
        probe.close()
    log = plant.log_path.read_text(errors='replace')
    waited = 'not acknowledged by every reader within 0.25 s: /actuator_state' in log
    assert waited == reliable, log[-2000:]


# --- kill -9 of the plant -------------------------------------------------------------------

@pytest.mark.parametrize('loop', LOOPS, ids=str)
def test_kill_9_of_the_plant_stops_the_commands(tmp_path, loop):
    probe = GraphProbe()
    try:
        tap = CommandTap(probe)
        status = StatusTap(probe, f'/{loop.executable}/status') if loop.has_status else None
        with ProcessGroup(tmp_path / 'logs') as group:
            plant, node = _start_commanding(group, probe, tap, loop)
            _kill_9(plant)
            # Once the kill has been waited for: a sample the plant published while the
            # signal was on its way (stamped after a time taken before the kill) is in flight,
            # not a command the controller made up.
            killed_at = time.time()
            probe.spin_for(2.0)
            assert node.running(), f'{loop.executable} died with the plant:\n{node.log_tail()}'
            assert group.stop(node, signal.SIGINT) == 0, node.log_tail()
    finally:
        probe.close()
    after = [current for t, current in tap.received if t > killed_at]
    # At most the commands in flight at the kill, then one zero, then silence (the final
    # zero of the SIGINT stop, if any, is zero too). Judged by the stamps - the time of the
    # sample a command answers; a zero is stamped when it is sent - not by when this probe got
    # round to a command: on a loaded machine it can lag a second behind its two 1 kHz streams.
    late = [(stamp - killed_at, current) for stamp, (_t, current)
            in zip(tap.stamps_s, tap.received) if stamp > killed_at and any(current)]
    assert not late, (f'{len(late)} non-zero commands answer samples after the kill '
                      f'(s after it, current): {late[:3]}')
    assert after and not any(after[-1]), f'no final zero after the plant died: {after[-3:]}'
    if status is not None:
        stale = [t for t, state in status.states if state == 'stale_sensor' and t > killed_at]
        assert stale, f'{loop.executable} never reported stale_sensor: ' \
                      f'{sorted({state for _t, state in status.states})}'
