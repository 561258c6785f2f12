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
