"""Recording topics into rosbag2 bags, and the bags themselves: writing, verifying, reading,
salvaging (``bag``, ROS-free). Knows no plant, controller or experiment.
"""
