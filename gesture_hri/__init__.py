"""gesture_hri: online hand-gesture teleoperation of a collaborative robot."""
