<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>loopdyn</name>
  <version>0.1.0</version>
  <description>Inverse dynamics and parameter sensitivities of robots with closed kinematic chains (a ROS 2 node over ros2-client).</description>
  <maintainer email="loopdyn@example.com">loopdyn developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
