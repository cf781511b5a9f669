"""Servo status codes of the jog controller: our own codes (values = gesture_hri_msgs/msg/ServoStatus constants).

They are not MoveIt Servo's ``moveit_servo::StatusCode`` numbering: 0-2 happen to mean the same
(no warning, slowing toward / halted at a singularity), 3-10 differ. ``MOVEIT_SERVO_NEAREST``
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
| 8 | DECELERATE_FOR_COLLISION | a link closing on the scene or the arm inside the proximity threshold: slowed |
| 9 | HALT_FOR_COLLISION | a link at the stop distance: motion toward it halted (motion away allowed) |
| 10 | CONTACT_STOP | contact force above ``contact_force_threshold``: held until released (the stop gesture) or motion away |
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
    DECELERATE_FOR_COLLISION = 8
    HALT_FOR_COLLISION = 9
    CONTACT_STOP = 10


STATUS_TEXT = {
    ServoCode.NO_WARNING: "No warnings",
    ServoCode.DECELERATE_FOR_SINGULARITY: "Moving closer to a singularity, decelerating",
    ServoCode.HALT_FOR_SINGULARITY: "At the hard singularity threshold, motion toward it halted",
    ServoCode.DECELERATE_FOR_JOINT_LIMIT: "A joint in its braking zone, decelerating",
    ServoCode.HALT_FOR_JOINT_LIMIT: "A joint at its limit margin and the other joints cannot track, halted",
    ServoCode.HALT_FOR_WORKSPACE: "Tool at the workspace box, outward motion halted",
    ServoCode.STALE_COMMAND: "No fresh command (none yet, timed out or an old stamp), halting",
    ServoCode.INVALID_COMMAND: "Command rejected (not finite, unknown frame, too fast or stamped in the future), halting",
    ServoCode.DECELERATE_FOR_COLLISION: "Close to a collision with the scene or the arm itself, decelerating",
    ServoCode.HALT_FOR_COLLISION: "At the collision stop distance, motion toward it halted",
    ServoCode.CONTACT_STOP: "Contact force above the threshold, stopped until released (the stop gesture) or motion away",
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
    ServoCode.DECELERATE_FOR_COLLISION: ("DECELERATE_FOR_COLLISION", 4),
    ServoCode.HALT_FOR_COLLISION: ("HALT_FOR_COLLISION", 5),
    ServoCode.CONTACT_STOP: ("HALT_FOR_COLLISION", 5),
}


# Codes with which the servo holds the robot (the operator is told why, in the task state).
HALT_CODES = (ServoCode.HALT_FOR_SINGULARITY, ServoCode.HALT_FOR_JOINT_LIMIT, ServoCode.HALT_FOR_WORKSPACE,
              ServoCode.HALT_FOR_COLLISION, ServoCode.CONTACT_STOP)
# Codes after which the robot moves normally again: the last halt reason no longer holds.
_MOVING_CODES = (ServoCode.NO_WARNING, ServoCode.DECELERATE_FOR_SINGULARITY, ServoCode.DECELERATE_FOR_JOINT_LIMIT,
                 ServoCode.DECELERATE_FOR_COLLISION)


def halt_reason(code: int, message: str, previous: str = "") -> str:
    """Why the servo holds the robot, as ``"NAME: message"``; ``previous`` is kept while the robot
    is only idle (stale or rejected commands), cleared once it moves normally again."""
    try:
        code = ServoCode(code)
    except ValueError:
        return previous
    if code in HALT_CODES:
        return f"{code.name}: {message or STATUS_TEXT[code]}"
    return "" if code in _MOVING_CODES else previous
