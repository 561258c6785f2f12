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
