<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ipb_bringup</name>
  <version>0.1.0</version>
  <description>Launch files, MCAP recorder, bag tools and the ipb command.</description>
  <maintainer email="ipb@example.org">ipb developers</maintainer>
  <license>MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ipb_msgs</exec_depend>
  <exec_depend>ipb_sim</exec_depend>
  <exec_depend>ipb_control</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- the viewer's Foxglove SDK: from PyPI (rosdep's pip key) -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
