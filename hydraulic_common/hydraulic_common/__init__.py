"""Shared plumbing of the hydraulic control packages: node runtime, parameter tables, QoS.

``hydraulic_common.core`` is ROS-free (numpy only): the source papers' constants and models that
more than one package needs.
"""
