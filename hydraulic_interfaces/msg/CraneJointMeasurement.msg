# Stroke measurement of one cylinder-driven crane joint. The encoder updates irregularly
# (every 6-12 ms on the source machine) while the plant publishes every sample, so the time the
# encoder value was taken differs from the publish stamp; identification must use stroke_stamp.

std_msgs/Header header                 # stamp: publish (sample) time
uint64 sequence                        # sample counter, 0 at the first sample
float64 stroke                         # last encoder value of the cylinder stroke [m]
builtin_interfaces/Time stroke_stamp   # time at which `stroke` was measured by the encoder
uint64 stroke_update_count             # number of encoder updates so far (changes on each new value)
float64 valve_command                  # normalised valve input applied over the last step [-1, 1]
bool command_timed_out                 # true while the command watchdog holds the valve at 0
# Physical limits of the plant model (one scheme in ActuatorState, ForceSensorState,
# CraneJointMeasurement and StewartSensors; hydraulic_plant_sim/core/limits.py is the source):
# the bits of the limits that were active at any instant of the step that ended at this sample.
uint16 LIMIT_CAVITATION=1          # a chamber pressure held at the cavitation floor (0 Pa, tank)
uint16 LIMIT_RELIEF=2              # a chamber pressure held at the relief valve setting
uint16 LIMIT_END_STOP_RETRACTED=4  # piston on (or pressed into) its retracted end stop
uint16 LIMIT_END_STOP_EXTENDED=8   # piston on (or pressed into) its extended end stop
uint16 LIMIT_VALVE_SATURATED=16    # valve input at its rated limit (current or |u| = 1)
uint16 LIMIT_SPOOL_SATURATED=32    # spool beyond full opening: flow saturated
uint16 limits_active                  # bitmask of the LIMIT_* above (0: no limit active)
