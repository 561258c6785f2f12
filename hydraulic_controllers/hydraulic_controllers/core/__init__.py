"""ROS-free controller cores (numpy/scipy only)."""

from hydraulic_controllers.core.force_feedback import (ForceFeedbackConfig,
                                                       ForceFeedbackController)

__all__ = ['ForceFeedbackConfig', 'ForceFeedbackController']
