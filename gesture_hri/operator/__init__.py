"""The simulated operator: task scripts, the person's policy and the live hand signal (no ROS import)."""
