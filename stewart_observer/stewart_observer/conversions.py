"""Message <-> array conversions of the Stewart platform packages."""

from __future__ import annotations

import math

from hydraulic_interfaces.msg import PlatformPoseEstimate

__all__ = ['fill_pose_estimate', 'quaternion_from_posture']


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
