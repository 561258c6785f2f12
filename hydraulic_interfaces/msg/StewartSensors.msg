# What a hydraulic Stewart platform measures: six LVDT leg lengths and six actuator forces from
# chamber pressures. Leg i joins base joint i to platform joint i (geometry in stewart_observer).

std_msgs/Header header             # stamp: sample time
uint64 sequence                    # sample counter, 0 at the first sample
float64[6] leg_length              # leg lengths, joint centre to joint centre [m]
float64[6] actuator_force          # FL = P1*A1 - P2*A2 per leg [N]
float64[6] valve_current           # valve inputs applied over the last step [A]
bool command_timed_out             # true while the command watchdog holds the valves at 0
# Added for the backstepping actuator law (4.15), whose orifice equation needs each chamber's
# pressure, not only their weighted difference FL (the rig's pressure sensors give both):
float64[6] pressure_cap            # cap-side chamber pressure P1 per leg [Pa]
float64[6] pressure_rod            # rod-side chamber pressure P2 per leg [Pa]
# Physical limits of the plant model (one scheme in ActuatorState, ForceSensorState,
# CraneJointMeasurement and StewartSensors; hydraulic_plant_sim/core/limits.py is the source):
# the bits of the limits that were active at any instant of the step that ended at this sample.
uint16 LIMIT_CAVITATION=1          # a chamber pressure held at the cavitation floor (0 Pa, tank)
uint16 LIMIT_RELIEF=2              # a chamber pressure held at the relief valve setting
uint16 LIMIT_END_STOP_RETRACTED=4  # piston on (or pressed into) its retracted end stop
uint16 LIMIT_END_STOP_EXTENDED=8   # piston on (or pressed into) its extended end stop
uint16 LIMIT_VALVE_SATURATED=16    # valve input at its rated limit (current or |u| = 1)
uint16 LIMIT_SPOOL_SATURATED=32    # spool beyond full opening: flow saturated
uint16[6] limits_active            # per leg: bitmask of the LIMIT_* above (0: none)
