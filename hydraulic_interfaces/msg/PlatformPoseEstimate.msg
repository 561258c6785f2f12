# Estimated pose of a Stewart platform (observer or Newton-Raphson forward kinematics).
# Posture order used throughout: x, y, z [m], roll, pitch, yaw [rad] (fixed-axis X-Y-Z).

uint8 METHOD_OBSERVER = 0
uint8 METHOD_NEWTON_RAPHSON = 1
uint8 METHOD_GROUND_TRUTH = 2

std_msgs/Header header                            # stamp: time of the sensor sample used
uint64 sensor_sequence                            # sequence of that sensor sample
uint8 method                                      # one of the METHOD_* constants
geometry_msgs/PoseWithCovariance pose             # platform frame in the base frame [m], quaternion
geometry_msgs/TwistWithCovariance twist           # platform twist in the base frame [m/s, rad/s]
float64[6] posture                                # x y z roll pitch yaw [m, m, m, rad, rad, rad]
float64[6] posture_rate                           # time derivative of `posture` [m/s, rad/s]
bool valid                                        # false: no trustworthy estimate (e.g. NR failed)
uint32 iterations                                 # Newton-Raphson iterations (0 for the observer)
float64 residual                                  # leg-length residual norm |l(q) - l_meas| [m]
