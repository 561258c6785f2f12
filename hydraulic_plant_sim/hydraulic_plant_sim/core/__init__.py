"""ROS-free plant models and the simulator's schedules: commands, realtime, lockstep; the
contract of its step drivers."""

from hydraulic_plant_sim.core.command_schedule import CommandSchedule, Segment
from hydraulic_plant_sim.core.force_actuator import (ForceActuatorConfig, ForceActuatorMeasurement,
                                                     ForceActuatorModel,
                                                     ForceActuatorOperatingPoint,
                                                     steady_operating_point)
from hydraulic_plant_sim.core.lockstep import LockstepStepper, command_effect_s
from hydraulic_plant_sim.core.realtime_schedule import (OverrunOutcome, RealtimeConfig,
                                                        RealtimeSchedule)
from hydraulic_plant_sim.core.step_driver import DriverCounters, StepDriver

__all__ = ['CommandSchedule', 'Segment', 'ForceActuatorConfig', 'ForceActuatorMeasurement',
           'ForceActuatorModel', 'ForceActuatorOperatingPoint', 'steady_operating_point',
           'LockstepStepper', 'command_effect_s', 'OverrunOutcome', 'RealtimeConfig',
           'RealtimeSchedule', 'DriverCounters', 'StepDriver']
