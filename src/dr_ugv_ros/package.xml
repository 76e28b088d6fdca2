<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dr_ugv_ros</name>
  <version>0.1.0</version>
  <description>The ROS 2 layer every dr-ugv node shares: the interface table (topics, types, QoS, publishers, rates), the QoS profiles, validated parameters, period stamps, diagnostics counters, the executor and the stop and teardown rules.</description>
  <maintainer email="dev@dr-ugv.invalid">dr-ugv developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>dr_ugv_base</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
