# State of the task manager.
std_msgs/Header header
# IDLE, JOG, JOYSTICK, AWAIT_CONFIRM, GOTO
string mode
string last_gesture
string last_command
# Command waiting for a confirmation gesture ("" when none).
string pending
string[] saved_targets
