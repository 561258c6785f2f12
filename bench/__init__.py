"""``make bench``: real-time performance of the ROS graph, measured against baselines in one run.

``python -m bench`` (or ``scripts/bench.sh``) runs every measurement, prints one table and
writes ``out/bench/latest.json``. The modules:

* :mod:`bench.stats` - the figures of one loop run from its timestamps (ROS-free);
* :mod:`bench.graph` - plant_sim + force_controller (+ bag_recorder) in realtime, as processes;
* :mod:`bench.naive_rclpy` / :mod:`bench.udp_pingpong` - the two baselines, as processes;
* :mod:`bench.cores` - step cost of every plant model and controller core, in-process;
* :mod:`bench.offline` - lockstep real-time factor of the scenarios, identification time;
* :mod:`bench.report` - the table and the JSON.
"""
