<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hydraulic_common</name>
  <version>0.1.0</version>
  <description>Shared plumbing of the hydraulic control packages: parameter tables, node runtime with clean signal handling, QoS, valve-command sanitising and message conversions.</description>
  <maintainer email="maintainers@users.noreply.hydraulicforce.example">Hydraulic control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>hydraulic_interfaces</exec_depend>
  <exec_depend>hydraulic_models</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>  <!-- core/plotting.py, imported only to plot -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
