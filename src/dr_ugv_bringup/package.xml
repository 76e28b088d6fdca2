<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dr_ugv_bringup</name>
  <version>0.1.0</version>
  <description>dr-ugv bring-up: the node table (stack), the launch file, the nodes' configuration, the scenarios and studies.</description>
  <maintainer email="dev@dr-ugv.invalid">dr-ugv developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>dr_ugv_base</exec_depend>
  <exec_depend>dr_ugv_ros</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
