# What a controller did on one cycle. One entry per controlled channel (1 for single-axis).
#
# state:
#   "waiting_for_sensor"  no fresh sample yet: nothing is commanded (published at most 1/s
#                         without a cycle, stamped with the node clock: sensor_sequence 0,
#                         reference/measured/error NaN, command 0)
#   "running"             a fresh sample was answered by the control law
#   "stale_sensor"        no fresh sample for sensor_timeout_s (node clock: simulated time
#                         under use_sim_time, else system time) or sensor_wall_timeout_s (wall
#                         clock; under use_sim_time a stopped plant also stops /clock): one
#                         zero command was sent, then nothing until a fresh sample, from which
#                         the controller restarts as at start-up (no jump); published once at
#                         the change, then at most 1/s, like "waiting_for_sensor"
#   "stale_reference"     the streamed ~/reference is older than reference_timeout_s (sample
#                         time); what the controller does then is in its README section
#   "invalid_sensor"      the sample held a non-finite value: answered with 0
#   others per controller ("holding", "disabled", "waiting_for_observer", ...)
# A sample is *fresh* if its stamp lies in [now - sensor_timeout_s, now + stamp_tolerance_s]
# on the node clock; other samples are rejected (not answered) and counted below.

std_msgs/Header header           # stamp: time of the sensor sample the cycle answered
uint64 sensor_sequence           # sequence of that sensor sample
string strategy                  # active control strategy (e.g. "force_feedback")
string state                     # see above
float64[] reference              # reference per channel (controller unit)
float64[] measured               # measured value per channel (controller unit)
float64[] error                  # reference - measured per channel (controller unit)
float64[] command                # valve command sent per valve (unit of the ValveCommand)
uint64 samples_rejected          # sensor samples rejected so far (stamp, size or value)
uint64 references_rejected       # ~/reference messages rejected so far (stamp, size or value)
uint64 stale_sensor_events       # times the state became "stale_sensor"
