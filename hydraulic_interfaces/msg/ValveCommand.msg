# Drive signal for one or more servovalves: one entry per valve, in the order the plant documents.
# Every consumer rejects the whole message if any entry is non-finite or the size is wrong, and
# clamps each entry to the valve's rated range. The plant also rejects a command that answers an
# older sample than the latest accepted one or a sample not yet published, and one stamped
# outside [now - command_timeout_s, now + stamp_tolerance_s] on its clock (lockstep: simulated
# time; realtime: its ROS clock), except an all-zero command (the fail-safe is always allowed).

uint8 UNIT_AMPERE = 0      # current into the valve coil [A]
uint8 UNIT_NORMALIZED = 1  # current as a fraction of the valve's rated current [-1, 1]

std_msgs/Header header     # stamp: that of the sensor sample answered (controller), else issue time
uint64 sensor_sequence     # sequence number of the sensor sample this command answers
uint8 unit                 # one of the UNIT_* constants above
float64[] current          # per-valve drive current in `unit` ([A] or [1])
