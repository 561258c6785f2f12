<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hydraulic_controllers</name>
  <version>0.1.0</version>
  <description>Hydraulic controller nodes: Conrad and Jensen force control, crane minimal-model control, PWM force sensor control, Stewart backstepping.</description>
  <maintainer email="maintainers@users.noreply.hydraulicforce.example">Hydraulic control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>hydraulic_interfaces</exec_depend>
  <exec_depend>hydraulic_models</exec_depend>
  <exec_depend>hydraulic_common</exec_depend>
  <exec_depend>stewart_observer</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
