# Status of the simulated robot's jog controller (iiwa_sim, /servo/status).
# Our own codes, NOT MoveIt Servo's StatusCode numbering: only 0-2 mean the same there;
# gesture_hri/robot/status.py has the text of each code and the nearest MoveIt Servo code.
int8 NO_WARNING = 0                  # tracking the command
int8 DECELERATE_FOR_SINGULARITY = 1  # moving toward a singularity above the lower threshold: slowed
int8 HALT_FOR_SINGULARITY = 2        # at the hard singularity threshold: motion toward it halted
int8 DECELERATE_FOR_JOINT_LIMIT = 3  # a joint in its braking zone: slowed
int8 HALT_FOR_JOINT_LIMIT = 4        # a joint at its margin and the other joints cannot track: halted
int8 HALT_FOR_WORKSPACE = 5          # the tool at the workspace box: outward motion halted
int8 STALE_COMMAND = 6               # no fresh command (none yet, timed out, old stamp): halting
int8 INVALID_COMMAND = 7             # command rejected (NaN/inf, unknown frame, too fast, future stamp): halting
int8 DECELERATE_FOR_COLLISION = 8    # a link closing on the scene or the arm inside the proximity threshold: slowed
int8 HALT_FOR_COLLISION = 9          # a link at the collision stop distance: motion toward it halted
int8 CONTACT_STOP = 10               # contact force above the threshold: held until a stop command or motion away
std_msgs/Header header
int8 code
string message                       # what happened; for 6 and 7 also the rejected commands so far, by cause
