"""rclpy helpers shared by the nodes and tools (the only place, with nodes/ and cli/, that imports ROS)."""
