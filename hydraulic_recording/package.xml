<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hydraulic_recording</name>
  <version>0.1.0</version>
  <description>Recording topics into rosbag2 bags (MCAP or sqlite3, without rosbag2), and writing, verifying, reading and salvaging those bags.</description>
  <maintainer email="maintainers@users.noreply.hydraulicforce.example">Hydraulic control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <!-- the recorded types: the project's messages, found through the ament index -->
  <exec_depend>hydraulic_interfaces</exec_depend>
  <exec_depend>hydraulic_common</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <!-- mcap (and zstandard, its chunk compression) has no rosdep key: requirements.txt
       installs it (pip install -r requirements.txt, which make build does). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
