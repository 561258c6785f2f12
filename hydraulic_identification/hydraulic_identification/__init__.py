"""Excitation and identification of hydraulic model parameters from bags (recorded and read with
``hydraulic_recording``).
"""
