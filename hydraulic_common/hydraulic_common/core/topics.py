"""The names of the project's topics, written once (ROS-free).

Nodes use the relative names, so that ``-r __ns:=...`` moves a whole loop; a bag of the default
namespace holds them under :func:`recorded` (a leading ``/``), which is what the analyses read.
A controller's own topics are ``~/status`` etc., recorded as ``/<node name>/status``
(:func:`node_topic`).
"""

from __future__ import annotations

__all__ = ['VALVE_COMMAND', 'PLANT_STATUS', 'ACTUATOR_STATE', 'FORCE_SENSOR_STATE',
           'CRANE_JOINT_MEASUREMENT', 'STEWART_SENSORS', 'recorded', 'node_topic']

VALVE_COMMAND = 'valve_command'                      # every controller -> the plant / driver
PLANT_STATUS = 'plant_status'                        # the plant's counters, 10 Hz
ACTUATOR_STATE = 'actuator_state'                    # force actuator (Conrad & Jensen)
FORCE_SENSOR_STATE = 'force_sensor_state'            # PWM spring force sensor (Yaman)
CRANE_JOINT_MEASUREMENT = 'crane_joint_measurement'  # loader-crane joint
STEWART_SENSORS = 'stewart_sensors'                  # Stewart platform legs


def recorded(name: str) -> str:
    """``name`` as a bag of the default namespace holds it (``'valve_command'`` ->
    ``'/valve_command'``)."""
    return name if name.startswith('/') else '/' + name


def node_topic(node: str, topic: str) -> str:
    """A node's private topic in the default namespace (``('force_controller', 'status')`` ->
    ``'/force_controller/status'``)."""
    return f'/{node}/{topic}'
