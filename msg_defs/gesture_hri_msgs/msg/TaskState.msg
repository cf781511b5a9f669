# State of the task manager.
std_msgs/Header header
# IDLE, JOG, JOYSTICK, AWAIT_CONFIRM, GOTO
string mode
string last_gesture
string last_command
# Command waiting for a confirmation gesture ("" when none).
string pending
string[] saved_targets
# Why the servo last halted the robot ("" when it moves normally): the status name and message,
# e.g. "CONTACT_STOP: contact force 35.2 N between lbr_iiwa_link_4 and hand ...".
string robot_halt
