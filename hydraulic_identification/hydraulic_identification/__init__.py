"""Recording (rosbag2 via rosbags), excitation and identification of hydraulic model parameters
from bags.
"""
