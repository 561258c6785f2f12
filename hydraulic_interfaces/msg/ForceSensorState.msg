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
