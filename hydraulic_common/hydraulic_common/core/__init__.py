"""The ROS-free part of hydraulic_common (no rclpy, no message packages): numerics and decisions
(the valve-command gate, the controllers' input guard, diagnostics rules, zero-order-hold
sampling, topic names, delivery between composed nodes) and process helpers (command lines,
atomic files, log throttling, SCHED_FIFO, step timing, the DDS profile's environment, headless
plotting)."""
