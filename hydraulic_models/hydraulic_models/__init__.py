"""The source documents' constants and models, ROS-free (numpy and scipy, never rclpy).

One home for what plant, controllers, observer and identification must agree on:

- :mod:`hydraulic_models.conrad_jensen`: the force actuator's constants and linear model;
- :mod:`hydraulic_models.yaman`: the PWM force sensor's constants (Table 1);
- :mod:`hydraulic_models.crane`: the loader crane's published Table I and tuning;
- :mod:`hydraulic_models.stewart`: the Stewart platform's geometry, kinematics, dynamics and
  actuators (Table 4.1);
- :mod:`hydraulic_models.orifice`: the regularised orifice root every valve model uses.

Full citations: ``docs/references.md``.
"""
