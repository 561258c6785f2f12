"""Hydraulic controller nodes: Conrad & Jensen force control, crane minimal-model control, PWM
force sensor control, Stewart backstepping.
"""
