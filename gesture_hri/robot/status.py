"""Servo status codes of the jog controller; values equal gesture_hri_msgs/msg/ServoStatus constants.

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
