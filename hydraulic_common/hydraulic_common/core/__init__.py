"""ROS-free numerics shared by the hydraulic packages (numpy/scipy only, never rclpy)."""

from hydraulic_common.core.conrad_jensen import (
    ConradJensenParameters,
    LinearModel,
    dc_gain_force_per_current,
    linear_state_space,
)

__all__ = [
    'ConradJensenParameters',
    'LinearModel',
    'dc_gain_force_per_current',
    'linear_state_space',
]
