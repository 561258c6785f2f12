<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hydraulic_scenarios</name>
  <version>0.1.0</version>
  <description>The source documents' experiments through the ROS graph in lockstep (force, PWM, Stewart, crane), the launch-free process runner, and the analyses and plots of the recorded bags.</description>
  <maintainer email="maintainers@users.noreply.hydraulicforce.example">Hydraulic control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>hydraulic_interfaces</exec_depend>
  <exec_depend>hydraulic_models</exec_depend>
  <exec_depend>hydraulic_common</exec_depend>
  <exec_depend>hydraulic_plant_sim</exec_depend>
  <exec_depend>hydraulic_controllers</exec_depend>
  <exec_depend>stewart_observer</exec_depend>
  <exec_depend>hydraulic_recording</exec_depend>
  <exec_depend>hydraulic_identification</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
