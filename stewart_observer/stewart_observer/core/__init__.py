"""ROS-free numerical core of the Stewart platform (numpy/scipy only).

``geometry`` (the one geometry and inertia definition), ``hydraulics`` (Table 4.1 actuators),
``kinematics`` (IK, Jacobian, Newton-Raphson FK), ``dynamics`` (M, C, G) and ``observer``
(the nonlinear observer, thesis eq. (4.16)).
"""

from stewart_observer.core.dynamics import coriolis_matrix, gravity_vector, inertia_matrix
from stewart_observer.core.geometry import HOME_POSTURE, StewartGeometry
from stewart_observer.core.hydraulics import StewartActuatorParameters
from stewart_observer.core.kinematics import (ForwardKinematicsResult, forward_kinematics,
                                              jacobian, leg_lengths)
from stewart_observer.core.observer import (ObserverConfig, ObserverEstimate, PoseObserver,
                                            observer_gains)

__all__ = ['HOME_POSTURE', 'ForwardKinematicsResult', 'ObserverConfig', 'ObserverEstimate',
           'PoseObserver', 'StewartActuatorParameters', 'StewartGeometry', 'coriolis_matrix',
           'forward_kinematics', 'gravity_vector', 'inertia_matrix', 'jacobian', 'leg_lengths',
           'observer_gains']
