"""ROS 2 nodes: thin adapters around the gesture_hri core library."""
