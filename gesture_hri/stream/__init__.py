"""Stream composition and rosbag2 (MCAP) I/O. No ROS import."""
