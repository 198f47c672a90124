"""TrafficFluid model core: pure numpy, no rclpy (shared by the ROS 2 nodes and the engine)."""
