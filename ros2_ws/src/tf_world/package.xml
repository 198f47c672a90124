<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd"
  schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf_world</name>
  <version>0.1.0</version>
  <description>TrafficFluid world node: steps the ring road, publishes BeaconFrame, WorldState.</description>
  <maintainer email="dev@trafficfluid.invalid">TrafficFluid developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf_msgs</exec_depend>
  <exec_depend>tf_core</exec_depend>
  <exec_depend>tf_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- launch/ring.launch.py and road.launch.py (ros2 launch tf_world ring.launch.py) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>tf_vehicle</exec_depend>
  <exec_depend>tf_metrics</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
