"""Servo status codes of the jog controller: our own codes (values = gesture_hri_msgs/msg/ServoStatus constants).

They are not MoveIt Servo's ``moveit_servo::StatusCode`` numbering: 0-2 happen to mean the same
(no warning, slowing toward / halted at a singularity), 3-7 differ. ``MOVEIT_SERVO_NEAREST``
gives, for a reader of MoveIt Servo's status, the nearest of its codes (None: it has none).

| code | name | meaning |
|---|---|---|
| 0 | NO_WARNING | tracking the command |
| 1 | DECELERATE_FOR_SINGULARITY | condition number above ``lower_singularity_threshold``: speed scaled down |
| 2 | HALT_FOR_SINGULARITY | condition number at ``hard_stop_singularity_threshold``: motion toward it stopped |
| 3 | DECELERATE_FOR_JOINT_LIMIT | a joint inside its braking zone: speed scaled down |
| 4 | HALT_FOR_JOINT_LIMIT | a joint at ``joint_limit_margin`` from its limit: motion toward it stopped |
| 5 | HALT_FOR_WORKSPACE | the tool at the workspace box: outward motion stopped |
| 6 | STALE_COMMAND | no fresh command (none yet, none for ``incoming_command_timeout``, or an old stamp): halting |
| 7 | INVALID_COMMAND | command rejected (NaN/inf, unknown frame, absurd magnitude, stamp in the future): halting |
"""
from enum import IntEnum


class ServoCode(IntEnum):
    NO_WARNING = 0
    DECELERATE_FOR_SINGULARITY = 1
    HALT_FOR_SINGULARITY = 2
    DECELERATE_FOR_JOINT_LIMIT = 3
    HALT_FOR_JOINT_LIMIT = 4
    HALT_FOR_WORKSPACE = 5
    STALE_COMMAND = 6
    INVALID_COMMAND = 7


STATUS_TEXT = {
    ServoCode.NO_WARNING: "No warnings",
    ServoCode.DECELERATE_FOR_SINGULARITY: "Moving closer to a singularity, decelerating",
    ServoCode.HALT_FOR_SINGULARITY: "At the hard singularity threshold, motion toward it halted",
    ServoCode.DECELERATE_FOR_JOINT_LIMIT: "A joint in its braking zone, decelerating",
    ServoCode.HALT_FOR_JOINT_LIMIT: "A joint at its limit margin and the other joints cannot track, halted",
    ServoCode.HALT_FOR_WORKSPACE: "Tool at the workspace box, outward motion halted",
    ServoCode.STALE_COMMAND: "No fresh command (none yet, timed out or an old stamp), halting",
    ServoCode.INVALID_COMMAND: "Command rejected (not finite, unknown frame, too fast or stamped in the future), halting",
}

# moveit_servo::StatusCode (moveit_servo/utils/datatypes.hpp): INVALID -1, NO_WARNING 0,
# DECELERATE_FOR_APPROACHING_SINGULARITY 1, HALT_FOR_SINGULARITY 2, DECELERATE_FOR_LEAVING_SINGULARITY 3,
# DECELERATE_FOR_COLLISION 4, HALT_FOR_COLLISION 5, JOINT_BOUND 6, POSE_ACHIEVED 7.
MOVEIT_SERVO_NEAREST = {
    ServoCode.NO_WARNING: ("NO_WARNING", 0),
    ServoCode.DECELERATE_FOR_SINGULARITY: ("DECELERATE_FOR_APPROACHING_SINGULARITY", 1),
    ServoCode.HALT_FOR_SINGULARITY: ("HALT_FOR_SINGULARITY", 2),
    ServoCode.DECELERATE_FOR_JOINT_LIMIT: None,
    ServoCode.HALT_FOR_JOINT_LIMIT: ("JOINT_BOUND", 6),
    ServoCode.HALT_FOR_WORKSPACE: None,
    ServoCode.STALE_COMMAND: None,
    ServoCode.INVALID_COMMAND: ("INVALID", -1),
}
