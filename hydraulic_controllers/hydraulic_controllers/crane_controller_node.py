"""``crane_controller``: feed-forward + P stroke control of a loader-crane joint (minimal model).

Answers every ``crane_joint_measurement`` sample with one ``valve_command`` (normalised input,
``UNIT_NORMALIZED``) and one ``~/status``::

    u = sat(Psi(F dx_ref/dt + P (x_ref - x)))        (paper Fig. 6, eq. (4))

With ``direction_dependent`` the feed-forward and the inverse dead zone use the extended
model's K+/K- and W+/W- (:mod:`hydraulic_controllers.core.crane_feedforward`); off (default)
the law is the paper's, bit for bit.

All of K, Td, W, P, F, alpha, ``feedforward_enabled`` and the tuning can be changed at run
time (``ros2 param set``, or the ``identifier`` pushing an identified model). With ``tuning``
``crossover`` or ``phase_margin`` P is derived from K (and Td); with ``feedforward_from_gain``
F = 1/K. Every change logs the tuning and publishes the phase margin ``pi/2 - wc Td`` of the
minimal-model loop on ``~/phase_margin`` (std_msgs/Float64 [rad], latched).

Reference (``trajectory``): ``hold`` (the stroke at the start), ``A`` (0.02 Hz, 0.12 m) or ``B``
(0.04 Hz, 0.04 m) about the stroke at the start, or ``topic``: ``~/reference``
(hydraulic_interfaces/Reference, ``value[0]`` [m], ``first_derivative[0]`` [m/s]); a reference
older than ``reference_timeout_s`` gives u = 0 (the valve closed holds the joint). The start is
the first sample after start-up, after ``enabled`` becomes true, after ``trajectory`` is set, or
after the sample time jumps back (a restarted plant). With ``enabled`` false the node commands
nothing (another node, e.g. ``crane_excitation``, may drive the valve). A non-finite stroke
gives u = 0.

Inputs as every controller (:mod:`hydraulic_common.controller_node`): nothing commanded
before the first fresh sample; samples stamped in the future or older than
``sensor_timeout_s`` rejected, not answered; no fresh sample for ``sensor_timeout_s`` -> one
u = 0 command (if enabled), ``stale_sensor``; the first fresh sample after that is a new start
(the trajectory restarts about the stroke then, so the loop resumes without a jump).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from rclpy.duration import Duration
from std_msgs.msg import Float64

from hydraulic_common.diagnostics import diagnostics_parameter_rows
from hydraulic_common.output_readers import reader_wait_parameter_rows
from hydraulic_common.core.controller_guard import (RUNNING, STALE_REFERENCE, GuardConfig,
                                                    InputRejected)
from hydraulic_common.controller_node import ControllerNode, Cycle
from hydraulic_common.guarded_controller import guard_config, guard_parameter_rows
from hydraulic_common.node_runtime import run_node
from hydraulic_common.parameters import ParameterSpec, ParameterTable
from hydraulic_common.qos import LATCHED_QOS
from hydraulic_common.valve_output import ValveCommandOutput
from hydraulic_interfaces.msg import (ControllerStatus, CraneJointMeasurement, Reference,
                                      ValveCommand)

# The core's config of the law; this module's CraneControllerConfig is the node's.
from hydraulic_controllers.core.crane_feedforward import CraneControllerConfig as CraneLawConfig
from hydraulic_controllers.core.crane_feedforward import (PAPER_TUNING, TRAJECTORIES, TUNINGS,
                                                          CraneController)

__all__ = ['CRANE_CONTROLLER_PARAMETERS', 'CraneControllerNode', 'main']

TRAJECTORY_CHOICES = ('hold', 'A', 'B', 'topic')
_ACK_TIMEOUT_S = 5.0  # wall time to let readers take the last messages at shutdown [s]

CRANE_CONTROLLER_PARAMETERS = ParameterTable([
    ParameterSpec('enabled', True, 'Command the valve (false: status only, no commands).'),
    ParameterSpec('gain_m_per_s', PAPER_TUNING['gain'],
                  'K of the minimal model (default: paper Table I, 0.2 Hz).', 'm/s', 1e-6, 10.0),
    ParameterSpec('dead_time_s', PAPER_TUNING['dead_time_s'], 'Td of the minimal model.', 's',
                  0.0, 1.0),
    ParameterSpec('dead_zone_width', PAPER_TUNING['dead_zone_width'],
                  'W of the minimal model (width of the inverse dead zone).', '', 0.0, 1.99),
    ParameterSpec('proportional_gain_per_m', PAPER_TUNING['proportional_gain'],
                  'P (tuning manual; paper: 50).', '1/m', 0.0, 1e5),
    ParameterSpec('feedforward_gain_s_per_m', PAPER_TUNING['feedforward_gain'],
                  'F on the reference velocity (paper: 1/K = 30).', 's/m', 0.0, 1e5),
    ParameterSpec('alpha', PAPER_TUNING['alpha'],
                  'Sharpness of the sigmoid inverse dead zone, eq. (4) (paper: 400).', '',
                  1e-3, 1e6),
    ParameterSpec('feedforward_enabled', True, 'Use the velocity feed-forward (false: FB only).'),
    ParameterSpec('feedforward_from_gain', False, 'Derive F = 1/K from gain_m_per_s.'),
    ParameterSpec('tuning', 'manual',
                  'P as given (manual), from crossover_hz (P = 2 pi fc / K) or from '
                  'phase_margin_deg (P = (pi/2 - margin) / (Td K)).', choices=TUNINGS),
    ParameterSpec('crossover_hz', 0.2, 'Target crossover for tuning crossover.', 'Hz',
                  1e-3, 100.0),
    ParameterSpec('phase_margin_deg', 80.0, 'Target phase margin for tuning phase_margin.',
                  'deg', 1.0, 89.0),
    ParameterSpec('direction_dependent', False,
                  'Use K+/K- and W+/W- below (the identifier\'s extended model) instead of K and '
                  'W for the feed-forward and the inverse dead zone (false: the paper\'s '
                  'symmetric law exactly).'),
    ParameterSpec('gain_extending_m_per_s', PAPER_TUNING['gain'],
                  'K+ of the extended model (u > 0; direction_dependent).', 'm/s', 1e-6, 10.0),
    ParameterSpec('gain_retracting_m_per_s', PAPER_TUNING['gain'],
                  'K- of the extended model (u < 0; direction_dependent).', 'm/s', 1e-6, 10.0),
    ParameterSpec('dead_zone_width_extending', PAPER_TUNING['dead_zone_width'],
                  'W+: inverse dead zone for u* >= 0, edge at W+/2 (direction_dependent).', '',
                  0.0, 1.99),
    ParameterSpec('dead_zone_width_retracting', PAPER_TUNING['dead_zone_width'],
                  'W-: inverse dead zone for u* < 0, edge at -W-/2 (direction_dependent).', '',
                  0.0, 1.99),
    ParameterSpec('trajectory', 'hold',
                  'Reference: hold the start stroke, trajectory A or B about it, or ~/reference.',
                  choices=TRAJECTORY_CHOICES),
    ParameterSpec('reference_timeout_s', 0.5,
                  'trajectory topic: a reference older than this gives u = 0.', 's', 1e-3, 1e3),
] + guard_parameter_rows() + diagnostics_parameter_rows()
    + reader_wait_parameter_rows())


@dataclass(frozen=True)
class CraneControllerConfig:
    enabled: bool
    trajectory: str
    reference_timeout_s: float
    control: CraneLawConfig
    guard: GuardConfig


class CraneControllerNode(ControllerNode):
    parameters = CRANE_CONTROLLER_PARAMETERS
    sample_type, sample_topic = CraneJointMeasurement, 'crane_joint_measurement'
    unit = ValveCommand.UNIT_NORMALIZED
    shutdown_ack_timeout_s = _ACK_TIMEOUT_S

    def __init__(self, **kwargs) -> None:
        super().__init__('crane_controller', **kwargs)

    @staticmethod
    def build_config(values: Mapping[str, Any]) -> CraneControllerConfig:
        return CraneControllerConfig(
            enabled=bool(values['enabled']), trajectory=values['trajectory'],
            reference_timeout_s=float(values['reference_timeout_s']),
            control=CraneLawConfig(
                gain=float(values['gain_m_per_s']), dead_time_s=float(values['dead_time_s']),
                dead_zone_width=float(values['dead_zone_width']),
                proportional_gain=float(values['proportional_gain_per_m']),
                feedforward_gain=float(values['feedforward_gain_s_per_m']),
                alpha=float(values['alpha']),
                feedforward_enabled=bool(values['feedforward_enabled']),
                feedforward_from_gain=bool(values['feedforward_from_gain']),
                tuning=values['tuning'], crossover_hz=float(values['crossover_hz']),
                phase_margin_deg=float(values['phase_margin_deg']),
                direction_dependent=bool(values['direction_dependent']),
                gain_extending=float(values['gain_extending_m_per_s']),
                gain_retracting=float(values['gain_retracting_m_per_s']),
                dead_zone_width_extending=float(values['dead_zone_width_extending']),
                dead_zone_width_retracting=float(values['dead_zone_width_retracting'])),
            guard=guard_config(values))

    # --- parameters ------------------------------------------------------------------------
    def on_configure(self, config: CraneControllerConfig) -> None:
        self._controller = CraneController(config.control)
        self._anchor_s: float | None = None      # trajectory start (sample time)
        self._center_m = 0.0                     # stroke at the trajectory start
        self._last_stamp_s = -math.inf
        self._topic_reference: tuple | None = None  # (x [m], v [m/s]); its age: the guard's
        self._margin_pub = self.create_noncritical_publisher(Float64, '~/phase_margin', LATCHED_QOS)
        self._report_tuning()

    def on_reconfigure(self, config: CraneControllerConfig, previous: CraneControllerConfig,
                       changed: frozenset[str]) -> None:
        self._controller.config = config.control
        if 'trajectory' in changed or (config.enabled and not previous.enabled):
            self._anchor_s = None
        self._report_tuning()

    def _report_tuning(self) -> None:
        control = self._config.control
        margin = control.phase_margin_rad
        self._margin_pub.publish(Float64(data=margin))
        self.get_logger().info(
            f'tuning: K = {control.gain:.4g} m/s, Td = {control.dead_time_s:.3g} s, '
            f'W = {control.dead_zone_width:.3g}'
            + (f' (direction dependent: K+ {control.gain_extending:.4g}, K- '
               f'{control.gain_retracting:.4g} m/s, W+ {control.dead_zone_width_extending:.3g}, '
               f'W- {control.dead_zone_width_retracting:.3g})'
               if control.direction_dependent else '')
            + f'; P = {control.effective_proportional_gain:.4g} '
            f'1/m ({control.tuning}), F = {control.effective_feedforward_gain:.4g} s/m; '
            f'crossover {control.crossover_rad_s:.3g} rad/s, phase margin '
            f'{math.degrees(margin):.1f} deg' + ('' if margin > 0 else ' (UNSTABLE model loop)'))

    # --- inputs ------------------------------------------------------------------------------
    def strategy(self) -> str:
        return 'ff_fb' if self._config.control.feedforward_enabled else 'fb'

    def command_limit(self) -> float:
        return 1.0                                # normalised: the valve's rated range

    def commanding(self) -> bool:
        return self._config.enabled

    def _on_reference(self, message: Reference) -> None:
        admitted = self._guard.admit_scalar_fields(
            message.header.stamp, self._config.reference_timeout_s,
            ('value [m]', list(message.value)),
            ('first_derivative [m/s]', list(message.first_derivative) or [0.0]))
        if admitted is not None:
            self._topic_reference = admitted

    def _reference_at(self, stamp_s: float, measured_m: float):
        """(x_ref, v_ref, state) for the sample at ``stamp_s``."""
        config = self._config
        if self._anchor_s is None:
            self._anchor_s = stamp_s
            self._center_m = measured_m
        if config.trajectory == 'topic':
            if self._topic_reference is None:
                return None, None, 'waiting_for_reference'
            x_ref, v_ref = self._topic_reference
            if self.reference_stale(stamp_s):
                return None, None, STALE_REFERENCE
            return x_ref, v_ref, RUNNING
        if config.trajectory == 'hold':
            return self._center_m, 0.0, RUNNING
        x_ref, v_ref = TRAJECTORIES[config.trajectory].at(stamp_s - self._anchor_s,
                                                          self._center_m)
        return x_ref, v_ref, RUNNING

    def on_resume(self, sample: CraneJointMeasurement, stamp_s: float) -> None:
        self._anchor_s = None                     # a new start about this stroke

    def compute(self, sample: CraneJointMeasurement, stamp_s: float) -> Cycle:
        """Cycle.detail: the stroke reference x_ref [m] (NaN if none)."""
        measured = sample.stroke
        if stamp_s < self._last_stamp_s:
            # The plant restarted: start the trajectory again; an old reference is void.
            self._anchor_s = None
            self._topic_reference = None
            self._guard.reference.clear()
        self._last_stamp_s = stamp_s
        if not self._config.enabled:
            self._anchor_s = None
            return Cycle((0.0,), 'disabled', math.nan)
        if not math.isfinite(measured):
            raise InputRejected('non_finite', f'non-finite stroke {measured}: commanding 0')
        x_ref, v_ref, state = self._reference_at(stamp_s, measured)
        if x_ref is None:
            return Cycle((0.0,), state, math.nan)
        u, _u_star = self._controller.update(x_ref, v_ref, measured)
        return Cycle((u,), state, x_ref)

    def fill_status(self, status: ControllerStatus, sample: CraneJointMeasurement,
                    cycle: Cycle) -> None:
        x_ref = math.nan if cycle.detail is None else cycle.detail
        status.reference[0] = x_ref
        status.measured[0] = sample.stroke
        status.error[0] = x_ref - sample.stroke

    def on_stop(self, acked: bool, plant_gone: bool) -> None:
        # Let readers (a recorder behind by a few hundred samples) take every status before
        # the writers go: a destroyed reliable writer drops the rest.
        self._status_pub.wait_for_all_acked(
            Duration(seconds=ValveCommandOutput.ack_timeout_s(_ACK_TIMEOUT_S, plant_gone)))
        self.get_logger().info(f'answered {self._cycles} samples; final command 0')


def main(args: list[str] | None = None) -> int:
    return run_node(CraneControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
