"""``stewart_controller``: observer-based task-space backstepping of the hydraulic Stewart platform.

Answers every ``stewart_sensors`` sample with one ``valve_command`` (six currents,
``sensor_sequence`` = the sample's). The pose observer (4.16) runs *in-process* on the same
sample (no extra message hop, no extra sample of delay; its cost is part of this node's cycle,
logged at shutdown), then the platform law (4.14) and the actuator law (4.15) solved through
the orifice equation (:mod:`hydraulic_controllers.core.stewart_backstepping`).

Until the observer has converged (``start_when_converged``) the valves are held at 0 A (the
platform rests on its closed valves); control then starts, the reference is blended from the
estimate at that instant to the chosen reference over ``blend_s`` and the reference's time
starts there. References (``reference_source``): ``table_4_2`` (the thesis' simulation),
``pitch_oscillation`` (its observer experiment: up 0.1 m, then 0.0873 rad at 2 rad/s in pitch),
``topic`` (``~/reference``: 6 values x y z roll pitch yaw, optional first/second derivatives;
held if older than ``reference_timeout_s``), ``hold`` (stay at the start posture).

Outputs besides the command: ``~/status`` (ControllerStatus: reference, estimate, error per
axis; currents), ``~/estimate`` (PlatformPoseEstimate of the in-process observer) and
``~/desired_force`` (Reference: ``tau_d`` per leg [N]). Any non-finite sensor value or an
unhealthy estimate gives 0 A on all six valves. On SIGINT/SIGTERM a final 0 A command.

Inputs as every controller (:mod:`hydraulic_common.controller_node`): nothing commanded
before the first fresh sample; samples stamped in the future or older than
``sensor_timeout_s``, or without six values per array, are rejected, not answered (and never
reach the observer); no fresh sample for ``sensor_timeout_s`` -> one 0 A command,
``stale_sensor``; the first fresh sample after that is a new start: the observer steps over the
gap (at most ``observer_max_sample_interval_s``), control waits for convergence again and the
reference is blended from the estimate then (``blend_s``), so it resumes without a jump.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from hydraulic_common.core.controller_guard import (RUNNING, GuardConfig, InputRejected,
                                                    require_positive)
from hydraulic_common.diagnostics import diagnostics_parameter_rows
from hydraulic_common.output_readers import reader_wait_parameter_rows
from hydraulic_common.controller_node import ControllerNode, Cycle
from hydraulic_common.conversions import observer_estimate_message
from hydraulic_common.guarded_controller import guard_config, guard_parameter_rows
from hydraulic_common.node_runtime import run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable
from hydraulic_common.qos import stream_qos
from hydraulic_interfaces.msg import (ControllerStatus, PlatformPoseEstimate, Reference,
                                      StewartSensors)
from hydraulic_models.stewart.geometry import StewartGeometry
from stewart_observer.core.observer import ObserverConfig, PoseObserver
from stewart_observer.observer_parameters import build_observer_config, observer_parameter_rows

from hydraulic_controllers.core.stewart_backstepping import (BacksteppingConfig,
                                                             BacksteppingController,
                                                             ReferenceSample,
                                                             blended_reference, default_gains,
                                                             default_integral_limit,
                                                             pitch_oscillation_reference,
                                                             table_4_2_reference)

__all__ = ['STEWART_CONTROLLER_PARAMETERS', 'StewartControllerNode', 'main']

REFERENCES = ('table_4_2', 'pitch_oscillation', 'topic', 'hold')
_KP, _KD, _LAM = (list(map(float, gains)) for gains in default_gains(StewartGeometry()))
_INTEGRAL_LIMIT = list(default_integral_limit(StewartGeometry()))

STEWART_CONTROLLER_PARAMETERS = ParameterTable([
    ParameterSpec('reference_source', 'table_4_2', 'Posture reference.', choices=REFERENCES),
    ParameterSpec('blend_s', 1.0,
                  'Quintic blend from the posture at control start to the reference (0: jump).',
                  's', 0.0, 60.0),
    ParameterSpec('start_when_converged', True,
                  'Hold the valves at 0 A until the observer has converged (false: control '
                  'from the first sample, as the thesis\' simulation).', read_only=True),
    ParameterSpec('kp', _KP, 'Kp of (4.14), x y z roll pitch yaw (default: double pole at '
                  '-40 rad/s with lam = 20/s, home inertia).', 'N/m, N m/rad'),
    ParameterSpec('kd', _KD, 'Kd of (4.14) on s = e\' + lam e.', 'N s/m, N m s/rad'),
    ParameterSpec('lam', _LAM, 'Lambda of s = e\' + lam e (not printed in the source).', '1/s'),
    ParameterSpec('ki', [0.0] * 6,
                  'Ki of the integral action added to (4.14), - Ki integral(e) (not in the '
                  'thesis; 0: its law, gravity by the model\'s G only; the oil-column gain '
                  'rule gives omega^3 M).', 'N/(m s), N m/(rad s)'),
    ParameterSpec('integral_limit', _INTEGRAL_LIMIT,
                  'Largest |Ki integral(e)| per axis (default the model\'s weight m g, and '
                  'm g r_p per rotation).', 'N, N m'),
    ParameterSpec('k_tau', 150.0, 'K_tau of (4.15): rate of the force loop.', '1/s', 1.0, 5000.0),
    ParameterSpec('current_limit_a', 0.01, 'Largest valve current commanded.', 'A', 1e-5, 0.01),
    ParameterSpec('leg_rate_filter_hz', 0.0,
                  'Low-pass on the differenced LVDT lengths used by (4.15) (0: none). A filter '
                  'delays the oil-column compensation it feeds: check the tracking before '
                  'using one.', 'Hz', 0.0, 1000.0),
    ParameterSpec('reference_timeout_s', 0.1,
                  'Topic reference older than this is held (rates zeroed).', 's', 1e-3, 60.0),
    ParameterSpec('pitch_lift_m', 0.1, 'pitch_oscillation: heave lift before oscillating.', 'm',
                  0.0, 0.5),
    ParameterSpec('pitch_amplitude_rad', 0.0873, 'pitch_oscillation: amplitude.', 'rad',
                  0.0, 0.3),
    ParameterSpec('pitch_frequency_rad_s', 2.0, 'pitch_oscillation: angular frequency.',
                  'rad/s', 0.0, 50.0),
] + guard_parameter_rows() + observer_parameter_rows('observer_')
    + diagnostics_parameter_rows()
    + reader_wait_parameter_rows())


@dataclass(frozen=True)
class StewartControllerConfig:
    reference_source: str
    blend_s: float
    start_when_converged: bool
    reference_timeout_s: float
    pitch: tuple
    backstepping: BacksteppingConfig
    observer: ObserverConfig
    initial_posture: tuple
    max_sample_interval_s: float
    guard: GuardConfig


def _six(name: str, values) -> tuple:
    if len(values) != 6:
        raise ValueError(f'{name} needs 6 values (x y z roll pitch yaw), got {len(values)}')
    return tuple(float(v) for v in values)


class StewartControllerNode(ControllerNode):
    parameters = STEWART_CONTROLLER_PARAMETERS
    sample_type, sample_topic = StewartSensors, 'stewart_sensors'
    valve_count = channels = 6

    def __init__(self, **kwargs) -> None:
        super().__init__('stewart_controller', **kwargs)

    @staticmethod
    def build_config(values: Mapping[str, Any]) -> StewartControllerConfig:
        backstepping = BacksteppingConfig(
            kp=_six('kp', values['kp']), kd=_six('kd', values['kd']),
            lam=_six('lam', values['lam']), ki=_six('ki', values['ki']),
            integral_limit=_six('integral_limit', values['integral_limit']),
            k_tau=float(values['k_tau']), current_limit_a=float(values['current_limit_a']),
            leg_rate_filter_hz=float(values['leg_rate_filter_hz']))
        return StewartControllerConfig(
            reference_source=values['reference_source'], blend_s=float(values['blend_s']),
            start_when_converged=bool(values['start_when_converged']),
            reference_timeout_s=float(values['reference_timeout_s']),
            pitch=(float(values['pitch_lift_m']), float(values['pitch_amplitude_rad']),
                   float(values['pitch_frequency_rad_s'])),
            backstepping=backstepping,
            observer=build_observer_config(values, 'observer_'),
            initial_posture=_six('observer_initial_posture', values['observer_initial_posture']),
            max_sample_interval_s=float(values['observer_max_sample_interval_s']),
            guard=guard_config(values))

    def on_configure(self, config: StewartControllerConfig) -> None:
        self._observer = PoseObserver(config.observer, config.initial_posture)
        self._controller = BacksteppingController(config.backstepping)
        self._last_stamp_s: float | None = None     # of the latest sample the observer took
        self._legs: list[np.ndarray] = []           # this sample's arrays, from screen()
        self._resumed = False
        self._start: tuple[float, np.ndarray] | None = None
        self._topic_reference: tuple[float, ReferenceSample] | None = None
        # Reports, not the command: off the critical path (see ControllerNode's ~/status).
        qos = stream_qos(self.streams_realtime())
        self._estimate_pub = self.create_noncritical_publisher(PlatformPoseEstimate, '~/estimate',
                                                               qos)
        self._desired_pub = self.create_noncritical_publisher(Reference, '~/desired_force', qos)

    def on_reconfigure(self, config: StewartControllerConfig,
                       previous: StewartControllerConfig, changed: frozenset[str]) -> None:
        self._controller.reconfigure(config.backstepping)
        self._observer.reconfigure(config.observer)

    def strategy(self) -> str:
        return 'backstepping'

    def command_limit(self) -> float:
        return self._config.backstepping.current_limit_a

    def _on_reference(self, message: Reference) -> None:
        arrays = [np.array(message.value, float), np.array(message.first_derivative, float),
                  np.array(message.second_derivative, float)]
        arrays = [a if a.size else np.zeros(6) for a in arrays]
        if any(a.shape != (6,) or not np.all(np.isfinite(a)) for a in arrays):
            self._guard.reject_reference('need 6 finite values (and optionally 6 first and 6 '
                                         'second derivatives)')
            return
        if not self._guard.admit_reference(message.header.stamp,
                                           self._config.reference_timeout_s):
            return
        # Its age is counted in sensor time (the stamp of the latest sample when it arrived),
        # the clock every cycle runs on, whether or not the node uses sim time.
        received_s = self._last_stamp_s if self._last_stamp_s is not None else 0.0
        self._topic_reference = (received_s, ReferenceSample(*arrays))

    def _reference(self, stamp_s: float) -> ReferenceSample:
        config = self._config
        start_s, start_posture = self._start
        elapsed = stamp_s - start_s
        if config.reference_source == 'table_4_2':
            return blended_reference(table_4_2_reference(elapsed), start_posture, elapsed,
                                     config.blend_s)
        if config.reference_source == 'pitch_oscillation':
            lift, amplitude, omega = config.pitch
            return pitch_oscillation_reference(elapsed, start_posture, lift, amplitude, omega,
                                               max(config.blend_s, 1e-3))
        hold = ReferenceSample(start_posture, np.zeros(6), np.zeros(6))
        if config.reference_source == 'topic' and self._topic_reference is not None:
            received_s, sample = self._topic_reference
            if stamp_s - received_s > config.reference_timeout_s:
                return ReferenceSample(sample.value, np.zeros(6), np.zeros(6))
            return sample
        return hold

    def screen(self, sample: StewartSensors) -> bool:
        self._legs = [np.array(values, float) for values in (
            sample.leg_length, sample.actuator_force, sample.pressure_cap, sample.pressure_rod)]
        if any(array.shape != (6,) for array in self._legs):
            raise InputRejected('size', f'need 6 values per leg array, got '
                                        f'{[array.size for array in self._legs]}')
        return True

    def on_resume(self, sample: StewartSensors, stamp_s: float) -> None:
        # A new start after an outage: wait for the observer, blend from the estimate.
        self._start = None
        self._controller.reset()
        self._resumed = True

    def compute(self, sample: StewartSensors, stamp_s: float) -> Cycle:
        """Cycle.detail: (estimate, reference or None, desired leg forces [N])."""
        lengths, forces, cap, rod = self._legs
        resumed, self._resumed = self._resumed, False
        if self._last_stamp_s is not None and stamp_s < self._last_stamp_s:
            self._last_stamp_s = None                   # the sample clock went back: restart
            self._start = None
        if not all(np.all(np.isfinite(a)) for a in (lengths, forces, cap, rod)):
            # Never fed to the observer: one NaN would stay in its state for good.
            raise InputRejected('non_finite', 'non-finite sensor values: commanding 0 A')
        # A zero leg length has no kinematics (the observer's J is undefined there).
        require_positive('leg_length [m]', lengths.tolist())
        if self._last_stamp_s is None:
            estimate = self._observer.estimate(lengths)
        else:
            dt_s = min(stamp_s - self._last_stamp_s, self._config.max_sample_interval_s)
            estimate = self._observer.step(lengths, forces, dt_s)
        dt_s = 1e-3 if self._last_stamp_s is None or resumed \
            else stamp_s - self._last_stamp_s
        self._last_stamp_s = stamp_s
        current = np.zeros(6)
        reference = None
        desired = np.zeros(6)
        if not estimate.healthy:
            state = 'estimate_unhealthy'
            self._controller.reset()
        elif self._start is None and self._config.start_when_converged \
                and not estimate.converged:
            state = 'waiting_for_observer'
        else:
            if self._start is None:
                self._start = (stamp_s, estimate.posture.copy())
                self.get_logger().info(
                    f'control starts at t = {stamp_s:.3f} s from the estimate '
                    f'{np.round(estimate.posture, 4).tolist()}')
            state = RUNNING
            reference = self._reference(stamp_s)
            output = self._controller.step(estimate.posture, estimate.posture_rate, reference,
                                           lengths, forces, cap, rod, max(dt_s, 1e-6))
            current, desired = output.current_a, output.desired_force_n
        return Cycle(current, state, (estimate, reference, desired))

    def fill_status(self, status: ControllerStatus, sample: StewartSensors,
                    cycle: Cycle) -> None:
        if cycle.detail is None:                        # an invalid sample: no estimate
            status.measured, status.reference, status.error = [], [], []
            return
        estimate, reference, _desired = cycle.detail
        status.measured = estimate.posture.tolist()
        if reference is None:
            status.reference, status.error = [], []
        else:
            status.reference = reference.value.tolist()
            status.error = (reference.value - estimate.posture).tolist()

    def publish_extra(self, sample: StewartSensors, cycle: Cycle) -> None:
        if cycle.detail is None:
            return
        estimate, _reference, desired = cycle.detail
        stamp = sample.header.stamp
        self._estimate_pub.publish(observer_estimate_message(stamp, sample.sequence, estimate))
        force = Reference()
        force.header.stamp = stamp
        force.value = [float(v) for v in desired]
        self._desired_pub.publish(force)

    def on_stop(self, acked: bool, plant_gone: bool) -> None:
        cycles = max(self._cycles, 1)
        self.get_logger().info(
            f'answered {self._cycles} samples; cycle (observer + control) '
            f'{self.cycle_time_s / cycles * 1e6:.0f} us mean, '
            f'{self.cycle_time_max_s * 1e6:.0f} us max; final command 0 A')


def main(args: list[str] | None = None) -> int:
    return run_node(StewartControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
