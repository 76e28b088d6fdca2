<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dr_ugv_experiments</name>
  <version>0.1.0</version>
  <description>dr-ugv experiments: scenarios, the node graph and its runner, the offline and batched runners, runs on Dask, the robustness study and the dr-ugv command line.</description>
  <maintainer email="dev@dr-ugv.invalid">dr-ugv developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>dr_ugv_analysis</exec_depend>
  <exec_depend>dr_ugv_bag</exec_depend>
  <exec_depend>dr_ugv_base</exec_depend>
  <exec_depend>dr_ugv_bringup</exec_depend>
  <exec_depend>dr_ugv_control</exec_depend>
  <exec_depend>dr_ugv_pursuit</exec_depend>
  <exec_depend>dr_ugv_ros</exec_depend>
  <exec_depend>dr_ugv_sim</exec_depend>
  <exec_depend>rclpy</exec_depend>

  <exec_depend>python3-dask-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
