<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dr_ugv_base</name>
  <version>0.1.0</version>
  <description>The ROS-free base of dr-ugv: errors, physical limits, installed-data lookup, the strict YAML reader.</description>
  <maintainer email="dev@dr-ugv.invalid">dr-ugv developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>ament_index_python</exec_depend>

  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
