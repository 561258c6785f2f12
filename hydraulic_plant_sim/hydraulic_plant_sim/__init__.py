"""Hydraulic plant simulator node: Conrad & Jensen force actuator, crane joint, PWM force sensor
and Stewart platform, realtime or lockstep at 1 kHz.
"""
