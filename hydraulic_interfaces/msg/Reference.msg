# A set point for a controller, with its time derivatives for feed-forward. One entry per
# controlled channel; the unit is the controller's (force [N], stroke [m], posture [m, rad]).
# Empty derivative arrays mean zero.

# A receiving controller rejects the whole message on a wrong size or a non-finite entry, and a
# stamped one (stamp != 0) issued more than stamp_tolerance_s in the future of its clock or
# already older than its reference_timeout_s; a zero stamp counts as "issued on arrival".

std_msgs/Header header           # stamp: when the reference was issued (0: not stamped)
float64[] value                  # set point per channel
float64[] first_derivative       # d(value)/dt per channel, per second
float64[] second_derivative      # d2(value)/dt2 per channel, per second squared
