<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd"
  schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf_vehicle</name>
  <version>0.1.0</version>
  <description>TrafficFluid vehicle nodes: BeaconFrame in, AccelCommand out.</description>
  <maintainer email="dev@trafficfluid.invalid">TrafficFluid developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>tf_msgs</exec_depend>
  <exec_depend>tf_core</exec_depend>
  <exec_depend>tf_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
