<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ipb_msgs</name>
  <version>0.1.0</version>
  <description>Interface contract of the inverted pendulum bench: topic names, joint names, conventions, JointState helpers, QoS, the loopback DDS profile and the rig description (schema, validation, presets).</description>
  <maintainer email="ipb@example.org">ipb developers</maintainer>
  <license>MIT</license>

  <!-- the tested range of the private fast paths (ipb_msgs/private_api.py: _rclpy.WaitSet, rcl's
       on-new-message callback); outside it the nodes fall back to the public executor path -->
  <exec_depend version_gte="7.1.0" version_lt="7.2.0">rclpy</exec_depend>
  <exec_depend version_gte="9.2.0" version_lt="9.3.0">rcl</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
