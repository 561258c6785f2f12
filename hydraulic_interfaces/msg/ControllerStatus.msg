# What a controller did on one cycle. One entry per controlled channel (1 for single-axis).

std_msgs/Header header           # stamp: time of the sensor sample the cycle answered
uint64 sensor_sequence           # sequence of that sensor sample
string strategy                  # active control strategy (e.g. "force_feedback")
string state                     # "waiting_for_sensor", "running", "stale_sensor", "stale_reference"
float64[] reference              # reference per channel (controller unit)
float64[] measured               # measured value per channel (controller unit)
float64[] error                  # reference - measured per channel (controller unit)
float64[] command                # valve command sent per valve (unit of the ValveCommand)
