# Sensors of a single hydraulic cylinder driven by one servovalve (e.g. the Conrad & Jensen
# force actuator), published by the plant once per sample.

std_msgs/Header header     # stamp: sample time
uint64 sequence            # sample counter, 0 at the first sample, +1 per sample
float64 position           # rod position [m]
float64 velocity           # rod velocity [m/s]
float64 pressure_a         # chamber A (cap side) pressure [Pa]
float64 pressure_b         # chamber B (rod side) pressure [Pa]
float64 force              # rod force on the load, as a load cell measures it [N]
float64 valve_current      # valve current applied over the step that ended at this sample [A]
bool command_timed_out     # true while the command watchdog holds the valve at 0
# Physical limits of the plant model (one scheme in ActuatorState, ForceSensorState,
# CraneJointMeasurement and StewartSensors; hydraulic_plant_sim/core/limits.py is the source):
# the bits of the limits that were active at any instant of the step that ended at this sample.
uint16 LIMIT_CAVITATION=1          # a chamber pressure held at the cavitation floor (0 Pa, tank)
uint16 LIMIT_RELIEF=2              # a chamber pressure held at the relief valve setting
uint16 LIMIT_END_STOP_RETRACTED=4  # piston on (or pressed into) its retracted end stop
uint16 LIMIT_END_STOP_EXTENDED=8   # piston on (or pressed into) its extended end stop
uint16 LIMIT_VALVE_SATURATED=16    # valve input at its rated limit (current or |u| = 1)
uint16 LIMIT_SPOOL_SATURATED=32    # spool beyond full opening: flow saturated
uint16 limits_active          # bitmask of the LIMIT_* above (0: no limit active)
