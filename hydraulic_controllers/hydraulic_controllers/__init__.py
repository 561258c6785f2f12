"""Hydraulic controller nodes: Conrad & Jensen force control (and later crane minimal-model, PWM
force sensor, Stewart backstepping).
"""
