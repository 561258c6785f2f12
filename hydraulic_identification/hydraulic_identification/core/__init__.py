"""ROS-free cores: the crane's and the force actuator's model fits and their bag loaders
(numpy/scipy; bags through ``hydraulic_recording.bag``)."""
