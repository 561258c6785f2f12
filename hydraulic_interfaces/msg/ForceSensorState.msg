# Spring-and-LVDT active force sensor between a controlled and a disturbance piston (Yaman).

std_msgs/Header header          # stamp: sample time
uint64 sequence                 # sample counter, 0 at the first sample
float64 deflection              # spring deflection as the LVDT measures it, quantised [m]
float64 force                   # force derived from the deflection: spring rate * deflection [N]
float64 control_position        # controlled piston position [m]
float64 disturbance_position    # disturbance piston position [m]
float64 valve_current           # controlled valve coil current applied (PWM output) [A]
float64 valve_current_mean      # commanded (pre-PWM) mean current [A]
bool command_timed_out          # true while the command watchdog holds the valve at 0
# Physical limits of the plant model (one scheme in ActuatorState, ForceSensorState,
# CraneJointMeasurement and StewartSensors; hydraulic_plant_sim/core/limits.py is the source):
# the bits of the limits that were active at any instant of the step that ended at this sample.
uint16 LIMIT_CAVITATION=1          # a chamber pressure held at the cavitation floor (0 Pa, tank)
uint16 LIMIT_RELIEF=2              # a chamber pressure held at the relief valve setting
uint16 LIMIT_END_STOP_RETRACTED=4  # piston on (or pressed into) its retracted end stop
uint16 LIMIT_END_STOP_EXTENDED=8   # piston on (or pressed into) its extended end stop
uint16 LIMIT_VALVE_SATURATED=16    # valve input at its rated limit (current or |u| = 1)
uint16 LIMIT_SPOOL_SATURATED=32    # spool beyond full opening: flow saturated
uint16 limits_active            # either unit (controlled, disturbance): bitmask of the LIMIT_* above
