"""``pose_observer``: real-time posture of the Stewart platform from its leg lengths and forces.

Subscribes ``stewart_sensors`` (hydraulic_interfaces/StewartSensors); for every sample runs the
nonlinear observer (4.16) (:mod:`stewart_observer.core.observer`) and publishes
``platform_pose_estimate`` (PlatformPoseEstimate, ``method = OBSERVER``; ``valid`` = healthy
and converged, ``residual`` the leg-length innovation). With ``publish_newton_raphson`` it
also solves Newton-Raphson forward kinematics from the same leg lengths (warm-started from its
previous solution) and publishes ``platform_pose_newton_raphson`` (``method =
NEWTON_RAPHSON``, ``iterations``, ``residual``; ``valid = false`` on non-convergence or a
near-singular posture - never a silent wrong answer; its rate is the backward difference of
successive valid solutions). Compute time per step of both is logged at shutdown.

Inputs (:mod:`hydraulic_common.guarded_controller`, as the controllers): a sample without six
finite leg lengths and forces, or stamped in the future or older than ``sensor_timeout_s`` on
the node clock (default 60 s: a lockstep backlog is still estimated), is rejected (counted,
logged at most once per second) and never reaches the observer - one NaN would stay in its
state for good; a sample with bad values is answered by the current estimate marked
``valid = false``, one with a bad stamp by nothing. Samples
missing for ``sensor_timeout_s`` are logged as stale (there is no valve to close here).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from rclpy.qos import HistoryPolicy, QoSProfile

from hydraulic_common.core.controller_guard import InputRejected, require_finite, require_positive
from hydraulic_common.conversions import (observer_estimate_message, pose_estimate_message,
                                          stamp_to_seconds)
from hydraulic_common.guarded_controller import InputGuard, guard_config, guard_parameter_rows
from hydraulic_common.core.log_throttle import LogThrottle
from hydraulic_common.node_runtime import StoppableNode, run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable, declare_table
from hydraulic_common.qos import control_subscriber_qos, stream_qos
from hydraulic_interfaces.msg import PlatformPoseEstimate, StewartSensors

from hydraulic_models.stewart.kinematics import forward_kinematics
from stewart_observer.core.observer import ObserverConfig, PoseObserver
from stewart_observer.observer_parameters import build_observer_config, observer_parameter_rows

__all__ = ['POSE_OBSERVER_PARAMETERS', 'PoseObserverNode', 'main']


POSE_OBSERVER_PARAMETERS = ParameterTable(observer_parameter_rows() + [
    ParameterSpec('publish_newton_raphson', True,
                  'Also publish Newton-Raphson forward kinematics for comparison.'),
    ParameterSpec('newton_raphson_tolerance_m', 1e-10,
                  'Newton-Raphson converged below this leg-length residual (2-norm).', 'm',
                  1e-14, 1e-3),
    ParameterSpec('sensor_queue_depth', 5,
                  'Depth of the sensor subscription: keep it short when running in real time '
                  '(a late estimate is a wrong one); deep (e.g. 10000) in lockstep, where this '
                  'node is not what the plant waits for and must not drop samples.', '',
                  1, 100000, read_only=True),
    ParameterSpec('newton_raphson_max_iterations', 10,
                  'Newton-Raphson gives up (valid = false) after this many iterations.', '',
                  1, 100),
] + guard_parameter_rows(
    sensor_timeout_s=60.0,
    sensor_timeout_text='Samples older than this on arrival are not estimated, and none for this '
                        'long is logged as stale (node clock). Long by default: in lockstep the '
                        'plant does not wait for this node, which may work through a backlog '
                        '(sensor_queue_depth); in real time a short queue bounds the age.'))


@dataclass(frozen=True)
class PoseObserverConfig:
    observer: ObserverConfig
    initial_posture: tuple
    max_sample_interval_s: float
    publish_newton_raphson: bool
    newton_raphson_tolerance_m: float
    newton_raphson_max_iterations: int
    sensor_queue_depth: int
    guard: Any


def _build(values: Mapping[str, Any]) -> PoseObserverConfig:
    return PoseObserverConfig(
        observer=build_observer_config(values),
        initial_posture=tuple(float(v) for v in values['initial_posture']),
        max_sample_interval_s=float(values['max_sample_interval_s']),
        publish_newton_raphson=bool(values['publish_newton_raphson']),
        newton_raphson_tolerance_m=float(values['newton_raphson_tolerance_m']),
        newton_raphson_max_iterations=int(values['newton_raphson_max_iterations']),
        sensor_queue_depth=int(values['sensor_queue_depth']),
        guard=guard_config(values))


class PoseObserverNode(StoppableNode):
    def __init__(self, **kwargs) -> None:
        super().__init__('pose_observer', **kwargs)
        self._config = declare_table(self, POSE_OBSERVER_PARAMETERS, _build, self._apply)
        self._observer = PoseObserver(self._config.observer, self._config.initial_posture)
        self._geometry = self._config.observer.geometry
        self._last_stamp_s: float | None = None
        self._nr_posture = np.array(self._config.initial_posture)
        self._nr_previous: tuple[float, np.ndarray] | None = None
        self._samples = self._nr_failures = self._unhealthy = 0
        self._unhealthy_log = LogThrottle(1.0)     # one warning a second each
        self._nr_log = LogThrottle(1.0)
        self._observer_time_s = self._nr_time_s = 0.0
        self._guard = InputGuard(self, self._config.guard, lambda: None)
        realtime = self.streams_realtime()
        self._estimate_pub = self.create_publisher(PlatformPoseEstimate, 'platform_pose_estimate',
                                                   stream_qos(realtime))
        self._nr_pub = self.create_publisher(PlatformPoseEstimate, 'platform_pose_newton_raphson',
                                             stream_qos(realtime))
        control = control_subscriber_qos(realtime)
        queue = QoSProfile(history=HistoryPolicy.KEEP_LAST,
                           depth=self._config.sensor_queue_depth,
                           reliability=control.reliability, durability=control.durability)
        self.create_subscription(StewartSensors, 'stewart_sensors', self._on_sensors, queue)

    def _apply(self, config: PoseObserverConfig, changed: frozenset[str]) -> None:
        self._observer.reconfigure(config.observer)
        self._guard.config = config.guard
        self._config = config

    def _on_sensors(self, message: StewartSensors) -> None:
        stamp_s = stamp_to_seconds(message.header.stamp)
        if self._last_stamp_s is not None and stamp_s == self._last_stamp_s:
            return                                      # a repeated sample: answered already
        try:
            require_finite('leg_length [m]', message.leg_length, 6)
            require_finite('actuator_force [N]', message.actuator_force, 6)
            require_positive('leg_length [m]', message.leg_length)   # zero: no kinematics
        except InputRejected as error:
            if self._guard.admit_sample(message.header.stamp) is not None:
                self._publish_invalid(message)
            self._guard.reject_sample(error.kind, str(error))
            return
        if self._guard.admit_sample(message.header.stamp) is None:
            return
        if self._last_stamp_s is not None and stamp_s < self._last_stamp_s:
            self._last_stamp_s = None                   # the sample clock went back: restart
        lengths = np.array(message.leg_length, dtype=float)
        forces = np.array(message.actuator_force, dtype=float)
        started = time.perf_counter()
        if self._last_stamp_s is None:
            estimate = self._observer.estimate(lengths)
        else:
            dt_s = min(stamp_s - self._last_stamp_s, self._config.max_sample_interval_s)
            estimate = self._observer.step(lengths, forces, dt_s)
        self._observer_time_s += time.perf_counter() - started
        self._last_stamp_s = stamp_s
        self._samples += 1
        if not estimate.healthy:
            self._unhealthy += 1
            if self._unhealthy_log.due():
                self.get_logger().warn(f'observer: {estimate.message}')
        self._estimate_pub.publish(observer_estimate_message(message.header.stamp,
                                                             message.sequence, estimate))
        if self._config.publish_newton_raphson:
            self._publish_newton_raphson(message, stamp_s, lengths)

    def _publish_invalid(self, message: StewartSensors) -> None:
        """Answer a sample with bad values: the current estimate, marked invalid."""
        out = observer_estimate_message(message.header.stamp, message.sequence,
                                        self._observer.estimate())
        out.valid = False
        self._estimate_pub.publish(out)

    def _publish_newton_raphson(self, message: StewartSensors, stamp_s: float,
                                lengths: np.ndarray) -> None:
        started = time.perf_counter()
        result = forward_kinematics(self._geometry, lengths, self._nr_posture,
                                    tolerance_m=self._config.newton_raphson_tolerance_m,
                                    max_iterations=self._config.newton_raphson_max_iterations)
        self._nr_time_s += time.perf_counter() - started
        rate = np.zeros(6)
        if result.success:
            if self._nr_previous is not None and stamp_s > self._nr_previous[0]:
                rate = (result.posture - self._nr_previous[1]) / (stamp_s - self._nr_previous[0])
            self._nr_previous = (stamp_s, result.posture)
            self._nr_posture = result.posture          # warm start of the next solve
        else:
            self._nr_failures += 1
            if self._nr_log.due():
                self.get_logger().warn(f'Newton-Raphson: {result.message}')
        self._nr_pub.publish(pose_estimate_message(
            message.header.stamp, message.sequence, PlatformPoseEstimate.METHOD_NEWTON_RAPHSON,
            result.posture, rate, result.success, result.residual_m, result.iterations))

    def on_shutdown(self) -> None:
        samples = max(self._samples, 1)
        self.get_logger().info(
            f'{self._samples} samples; observer {self._observer_time_s / samples * 1e6:.0f} us '
            f'per step, {self._unhealthy} unhealthy; Newton-Raphson '
            f'{self._nr_time_s / samples * 1e6:.0f} us per step, {self._nr_failures} failures; '
            f'rejected samples: {self._guard.samples_rejected.summary()}')


def main(args: list[str] | None = None) -> int:
    return run_node(PoseObserverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
