# A set point for a controller, with its time derivatives for feed-forward. One entry per
# controlled channel; the unit is the controller's (force [N], stroke [m], posture [m, rad]).
# Empty derivative arrays mean zero.

std_msgs/Header header           # stamp: when the reference was issued
float64[] value                  # set point per channel
float64[] first_derivative       # d(value)/dt per channel, per second
float64[] second_derivative      # d2(value)/dt2 per channel, per second squared
