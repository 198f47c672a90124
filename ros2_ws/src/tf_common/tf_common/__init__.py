"""TrafficFluid plumbing shared by every ROS 2 node: topics, QoS, parameters, main, CDR."""
