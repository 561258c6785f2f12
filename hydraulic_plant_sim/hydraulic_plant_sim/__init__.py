"""Hydraulic plant simulator node: Conrad & Jensen force actuator (and later crane joint, PWM force
sensor, Stewart platform), realtime or lockstep at 1 kHz.
"""
