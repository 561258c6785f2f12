<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hydraulic_models</name>
  <version>0.1.0</version>
  <description>The source documents' constants and models (Conrad and Jensen force actuator, Yaman PWM force sensor, loader-crane Table I, Stewart platform geometry, kinematics, dynamics and actuators), ROS-free: numpy, and scipy for LAPACK solves.</description>
  <maintainer email="maintainers@users.noreply.hydraulicforce.example">Hydraulic control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
