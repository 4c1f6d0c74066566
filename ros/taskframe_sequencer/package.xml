<?xml version="1.0"?>
<package format="3">
  <name>taskframe_sequencer</name>
  <version>0.1.0</version>
  <description>Runs a taskframe/sequence/1 file (taskframe export --target ros2-admittance or cartesian-controllers): per phase the controller's parameters, the force reference, and the exits decided as taskframe's simulator decides them.</description>
  <maintainer email="taskframe@example.com">taskframe</maintainer>
  <license>MIT OR Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
