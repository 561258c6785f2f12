"""Stewart platform kinematics, dynamics and a real-time nonlinear pose observer."""
