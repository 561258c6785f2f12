# What a hydraulic Stewart platform measures: six LVDT leg lengths and six actuator forces from
# chamber pressures. Leg i joins base joint i to platform joint i (geometry in stewart_observer).

std_msgs/Header header             # stamp: sample time
uint64 sequence                    # sample counter, 0 at the first sample
float64[6] leg_length              # leg lengths, joint centre to joint centre [m]
float64[6] actuator_force          # FL = P1*A1 - P2*A2 per leg [N]
float64[6] valve_current           # valve inputs applied over the last step [A]
bool command_timed_out             # true while the command watchdog holds the valves at 0
