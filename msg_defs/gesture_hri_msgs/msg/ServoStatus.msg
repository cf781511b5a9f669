# Status of the simulated robot's jog controller (codes like MoveIt Servo's).
int8 NO_WARNING = 0
int8 DECELERATE_FOR_SINGULARITY = 1
int8 HALT_FOR_SINGULARITY = 2
int8 DECELERATE_FOR_JOINT_LIMIT = 3
int8 HALT_FOR_JOINT_LIMIT = 4
int8 HALT_FOR_WORKSPACE = 5
int8 STALE_COMMAND = 6
int8 INVALID_COMMAND = 7
std_msgs/Header header
int8 code
string message
