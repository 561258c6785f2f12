"""Message <-> array conversions of the Stewart platform packages."""

from __future__ import annotations

import math

import numpy as np
from hydraulic_interfaces.msg import PlatformPoseEstimate

from stewart_observer.core.kinematics import angular_velocity_matrix

__all__ = ['fill_pose_estimate', 'pose_estimate_message', 'observer_estimate_message',
           'quaternion_from_posture']


def quaternion_from_posture(roll: float, pitch: float, yaw: float):
    """(x, y, z, w) of ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def fill_pose_estimate(message: PlatformPoseEstimate, posture, posture_rate,
                       angular_velocity) -> None:
    """Posture, its rate, the pose (quaternion) and the twist (base axes)."""
    message.posture = [float(v) for v in posture]
    message.posture_rate = [float(v) for v in posture_rate]
    pose = message.pose.pose
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in posture[:3])
    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
     pose.orientation.w) = quaternion_from_posture(*(float(v) for v in posture[3:]))
    twist = message.twist.twist
    twist.linear.x, twist.linear.y, twist.linear.z = (float(v) for v in posture_rate[:3])
    twist.angular.x, twist.angular.y, twist.angular.z = (float(v) for v in angular_velocity)


def pose_estimate_message(stamp, sequence: int, method: int, posture, posture_rate,
                          valid: bool, residual: float, iterations: int = 0
                          ) -> PlatformPoseEstimate:
    """A PlatformPoseEstimate (frame ``base``) answering sensor sample ``sequence``.

    ``posture`` x y z [m] roll pitch yaw [rad] and its rate; the twist's angular velocity is
    the Euler rates mapped to base axes. A non-finite ``residual`` is sent as NaN.
    """
    message = PlatformPoseEstimate()
    message.header.stamp = stamp
    message.header.frame_id = 'base'
    message.sensor_sequence = sequence
    message.method = method
    posture_rate = np.asarray(posture_rate, dtype=float)
    fill_pose_estimate(message, posture, posture_rate,
                       angular_velocity_matrix(posture[4], posture[5]) @ posture_rate[3:])
    message.valid = bool(valid)
    message.iterations = int(iterations)
    message.residual = float(residual) if math.isfinite(residual) else float('nan')
    return message


def observer_estimate_message(stamp, sequence: int, estimate) -> PlatformPoseEstimate:
    """The message of one nonlinear-observer estimate (``valid``: healthy and converged;
    ``residual``: the leg-length innovation [m])."""
    return pose_estimate_message(stamp, sequence, PlatformPoseEstimate.METHOD_OBSERVER,
                                 estimate.posture, estimate.posture_rate,
                                 estimate.healthy and estimate.converged, estimate.innovation_m)
