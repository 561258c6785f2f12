"""ROS-free plant models and the simulator's command schedule (numpy/scipy only)."""

from hydraulic_plant_sim.core.command_schedule import CommandSchedule, Segment
from hydraulic_plant_sim.core.force_actuator import (ForceActuatorConfig, ForceActuatorMeasurement,
                                                     ForceActuatorModel,
                                                     ForceActuatorOperatingPoint,
                                                     steady_operating_point)

__all__ = ['CommandSchedule', 'Segment', 'ForceActuatorConfig', 'ForceActuatorMeasurement',
           'ForceActuatorModel', 'ForceActuatorOperatingPoint', 'steady_operating_point']
