<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf_core</name>
  <version>0.1.0</version>
  <description>
    TrafficFluid model core: the lane-free nudging movement strategy, bounds, kinematics,
    scenario generator, safety check, detector and the in-process batch engine. numpy, and
    numba for the compiled kernels; no rclpy: shared by the ROS 2 nodes and the batch sweeps.
  </description>
  <maintainer email="dev@trafficfluid.invalid">TrafficFluid developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
