cmake_minimum_required(VERSION 3.8)
project(hydraulic_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ActuatorState.msg"
  "msg/ControllerStatus.msg"
  "msg/CraneJointMeasurement.msg"
  "msg/ForceActuatorModel.msg"
  "msg/ForceControllerDesign.msg"
  "msg/ForceSensorState.msg"
  "msg/MinimalModel.msg"
  "msg/PlantStatus.msg"
  "msg/PlatformPoseEstimate.msg"
  "msg/Reference.msg"
  "msg/StewartSensors.msg"
  "msg/ValveCommand.msg"
  "srv/IdentifyForceModel.srv"
  "srv/IdentifyMinimalModel.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
