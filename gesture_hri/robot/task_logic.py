"""Task manager logic: gesture decisions -> robot commands (pure state machine, no ROS).

The mapping from gesture labels to commands is configuration (:class:`TaskConfig.gestures`).
Commands:

- ``stop``: halt at once, cancel any pending command (never needs a confirmation);
- ``jog_{x,y,z}_{pos,neg}``: translate along a base-frame axis (``linear_frame``);
- ``rotate_{x,y,z}_{pos,neg}``: rotate about a tool-frame axis (``angular_frame``);
- ``gripper_open`` / ``gripper_close``;
- ``joystick``: the hand's displacement (cm) from where the mode began drives the linear velocity;
- ``save_target``: store the current tool pose; ``goto_target``: move to the last stored pose;
- ``confirm``: executes the pending risky command (those in ``confirm_commands``).

The robot is paused whenever no gesture is active: a jog decision lasts ``jog_hold_time``
(renewed by the same decision) or until another decision; at its end a few zero twists are
sent (an immediate smooth halt), then nothing (the robot side also halts on stale commands).
Every twist sent is finite, in a frame the robot knows, and within the robot's speed limits
(``base_frame``, ``tool_frame``, ``max_*_speed``: the servo's, :mod:`gesture_hri.robot.servo_interface`).
"""
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from gesture_hri.robot.servo_interface import DEFAULT as SHARED
from gesture_hri.robot.servo_interface import ServoInterface

JOG_AXES = {
    f"{kind}_{axis}_{sign}": (0 if kind == "jog" else 3) + i
    for kind in ("jog", "rotate") for i, axis in enumerate("xyz") for sign in ("pos", "neg")
}
COMMANDS = ("stop", *JOG_AXES, "gripper_open", "gripper_close", "joystick", "save_target", "goto_target", "confirm")

DEFAULT_GESTURES = {
    "stop": ("SG1",), "jog_x_pos": ("SG2",), "jog_x_neg": ("SG3",), "jog_y_pos": ("SG4",),
    "jog_y_neg": ("SG5",), "jog_z_pos": ("SG6",), "jog_z_neg": ("SG7",), "rotate_x_pos": ("SG8",),
    "rotate_x_neg": ("SG9",), "rotate_y_pos": ("SG10",), "rotate_y_neg": ("SG11",), "rotate_z_pos": ("SG12",),
    "rotate_z_neg": ("SG13",), "gripper_open": ("DG1",), "gripper_close": ("DG2",), "joystick": ("DG3",),
    "save_target": ("DG4",), "goto_target": ("DG5",), "confirm": ("SG14",),
}

IDLE, JOG, JOYSTICK, AWAIT_CONFIRM, GOTO = "IDLE", "JOG", "JOYSTICK", "AWAIT_CONFIRM", "GOTO"


@dataclass
class TaskConfig:
    """Gesture mapping and motion settings of the task manager (m, rad, s; hand positions in cm).

    ``base_frame``, ``tool_frame`` and ``max_*_speed`` are the servo's (the node reads them from it).
    """

    gestures: dict = field(default_factory=lambda: dict(DEFAULT_GESTURES))
    base_frame: str = SHARED.base_frame
    tool_frame: str = SHARED.tool_frame
    linear_frame: str = "base"
    angular_frame: str = "tool"
    linear_speed: float = 0.05
    angular_speed: float = 0.3
    max_linear_speed: float = SHARED.max_linear_speed
    max_angular_speed: float = SHARED.max_angular_speed
    jog_hold_time: float = 0.6
    stop_messages: int = 3
    confirm_commands: tuple = ("gripper_open", "gripper_close", "goto_target")
    confirm_timeout: float = 3.0
    joystick_gain: float = 0.01
    joystick_deadband: float = 1.0
    joystick_max_speed: float = 0.1
    joystick_axes: tuple = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    hand_timeout: float = 0.2
    goto_gain: float = 2.0
    goto_angular_gain: float = 2.0
    goto_tolerance: float = 0.005
    goto_angular_tolerance: float = 0.02
    goto_timeout: float = 30.0

    def __post_init__(self):
        ServoInterface(self.base_frame, self.tool_frame, self.max_linear_speed, self.max_angular_speed)
        for name in _POSITIVE + _NON_NEGATIVE:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
            if not (value >= 0 if name in _NON_NEGATIVE else value > 0):
                raise ValueError(f"{name} must be {'>= 0' if name in _NON_NEGATIVE else '> 0'}, got {value}")
        if isinstance(self.stop_messages, bool) or not isinstance(self.stop_messages, int) or self.stop_messages < 0:
            raise ValueError(f"stop_messages must be an integer >= 0, got {self.stop_messages!r}")
        unknown = set(self.gestures) - set(COMMANDS)
        if unknown:
            raise ValueError(f"gestures: unknown commands {sorted(unknown)}; known: {list(COMMANDS)}")
        unknown = set(self.confirm_commands) - set(COMMANDS)
        if unknown or "stop" in self.confirm_commands:
            raise ValueError(f"confirm_commands: {sorted(unknown) or 'stop'} not allowed (stop is always immediate)")
        for name in ("linear_frame", "angular_frame"):
            if getattr(self, name) not in ("base", "tool"):
                raise ValueError(f"{name} must be 'base' or 'tool', got {getattr(self, name)!r}")
        for name, limit in (("linear_speed", self.max_linear_speed), ("joystick_max_speed", self.max_linear_speed),
                            ("angular_speed", self.max_angular_speed)):
            if not 0 < getattr(self, name) <= limit:
                raise ValueError(f"{name} = {getattr(self, name)} must be in (0, {limit}] (the robot's limit)")
        if len(self.joystick_axes) != 9 or not np.all(np.isfinite(np.asarray(self.joystick_axes, float))):
            raise ValueError(f"joystick_axes must hold 9 finite values (row-major 3x3), got {list(self.joystick_axes)}")
        self.label_map()

    def label_map(self) -> dict:
        """label -> command; a label used by two commands is an error."""
        mapping = {}
        for command, labels in self.gestures.items():
            for label in ([labels] if isinstance(labels, str) else labels):
                if label in mapping and mapping[label] != command:
                    raise ValueError(f"gestures: label {label!r} mapped to both {mapping[label]!r} and {command!r}")
                mapping[label] = command
        return mapping

    def frame_id(self, which: str) -> str:
        return self.base_frame if which == "base" else self.tool_frame


_POSITIVE = ("linear_speed", "angular_speed", "jog_hold_time", "confirm_timeout", "joystick_gain",
             "joystick_max_speed", "hand_timeout", "goto_gain", "goto_angular_gain", "goto_tolerance",
             "goto_angular_tolerance", "goto_timeout")
_NON_NEGATIVE = ("joystick_deadband",)


@dataclass
class TwistCommand:
    """A twist to send now: linear (m/s), angular (rad/s), in ``frame``."""

    linear: np.ndarray
    angular: np.ndarray
    frame: str


@dataclass
class DecisionResult:
    """What one decision did: the command it mapped to (or None), a gripper action, a message."""

    command: str | None
    gripper_close: bool | None = None
    message: str = ""


class TaskLogic:
    """Gesture decisions in, twists / gripper actions out. Times are seconds on one clock."""

    def __init__(self, config: TaskConfig | None = None):
        self.configure(config or TaskConfig())
        self.mode = IDLE
        self.last_gesture = ""
        self.last_command = ""
        self.pending = ""
        self.targets = []
        self._jog = None
        self._until = 0.0
        self._pending_until = 0.0
        self._stops_left = 0
        self._hand = None
        self._hand_origin = None
        self._tool = None
        self._goto = None

    def configure(self, config: TaskConfig) -> None:
        """Use ``config`` from now on (the next decision and the next twist); the state is kept."""
        self.config = config
        self.labels = config.label_map()
        self.axes = np.asarray(config.joystick_axes, float).reshape(3, 3)

    # -- inputs ------------------------------------------------------------------------
    def on_hand_frame(self, position_cm, stamp: float) -> None:
        """Latest hand position (cm, tracker frame) and its time."""
        position = np.asarray(position_cm, float)
        self._hand = (position, float(stamp)) if np.isfinite(position).all() else None

    def on_tool_pose(self, position, quaternion_xyzw) -> None:
        """Latest tool pose in the base frame."""
        self._tool = (np.asarray(position, float), np.asarray(quaternion_xyzw, float))

    def on_decision(self, label: str, now: float) -> DecisionResult:
        """Handle one gesture decision at time ``now``."""
        self.last_gesture = label
        self._expire(now)
        command = self.labels.get(label)
        if command is None:
            self._halt()
            return DecisionResult(None, message=f"gesture {label!r} not mapped: pausing")
        if command == "stop":
            self.pending = ""
            self._halt()
            self.last_command = "stop"
            return DecisionResult("stop", message="stop")
        if command == "confirm":
            if not self.pending:
                return DecisionResult("confirm", message="nothing to confirm")
            command, self.pending = self.pending, ""
            return self._execute(command, now, confirmed=True)
        if command in JOG_AXES and self._jog == command and self.mode == JOG:
            self._until = now + self.config.jog_hold_time
            return DecisionResult(command, message="jog renewed")
        if command == "joystick" and self.mode == JOYSTICK:
            return DecisionResult(command, message="joystick continues")
        self.pending = ""
        if command in self.config.confirm_commands:
            self._halt()
            self.pending = command
            self.mode = AWAIT_CONFIRM
            self._pending_until = now + self.config.confirm_timeout
            return DecisionResult(command, message=f"{command} waits for confirmation")
        return self._execute(command, now)

    def _execute(self, command: str, now: float, confirmed: bool = False) -> DecisionResult:
        self._halt()
        self.last_command = command
        suffix = " (confirmed)" if confirmed else ""
        if command in JOG_AXES:
            self.mode, self._jog, self._until = JOG, command, now + self.config.jog_hold_time
            self._stops_left = 0
            return DecisionResult(command, message=command + suffix)
        if command in ("gripper_open", "gripper_close"):
            return DecisionResult(command, gripper_close=command == "gripper_close", message=command + suffix)
        if command == "joystick":
            self.mode, self._stops_left = JOYSTICK, 0
            fresh = self._hand is not None and now - self._hand[1] <= self.config.hand_timeout
            self._hand_origin = self._hand[0].copy() if fresh else None
            return DecisionResult(command, message="joystick mode")
        if command == "save_target":
            if self._tool is None:
                return DecisionResult(command, message="no tool pose yet: nothing saved")
            self.targets.append((f"target_{len(self.targets) + 1}", self._tool[0].copy(), self._tool[1].copy()))
            return DecisionResult(command, message=f"saved {self.targets[-1][0]}")
        if command == "goto_target":
            if not self.targets:
                return DecisionResult(command, message="no saved target")
            self.mode, self._goto, self._until, self._stops_left = GOTO, self.targets[-1], now + self.config.goto_timeout, 0
            return DecisionResult(command, message=f"going to {self._goto[0]}{suffix}")
        raise ValueError(f"command {command!r} has no action")

    def _halt(self) -> None:
        if self.mode in (JOG, JOYSTICK, GOTO):
            self._stops_left = self.config.stop_messages
        self.mode = AWAIT_CONFIRM if self.pending else IDLE
        self._jog = self._goto = self._hand_origin = None

    def _expire(self, now: float) -> None:
        if self.mode in (JOG, GOTO) and now > self._until:
            self._halt()
        if self.pending and now > self._pending_until:
            self.pending = ""
            if self.mode == AWAIT_CONFIRM:
                self.mode = IDLE

    # -- output ------------------------------------------------------------------------
    def twist(self, now: float) -> TwistCommand | None:
        """The twist to send at ``now``, or None (send nothing: the robot halts on stale commands)."""
        self._expire(now)
        c = self.config
        base = c.base_frame
        if self.mode == JOG:
            axis = JOG_AXES[self._jog]
            vector = np.zeros(6)
            vector[axis] = (c.linear_speed if axis < 3 else c.angular_speed) * (1 if self._jog.endswith("pos") else -1)
            frame = c.frame_id(c.linear_frame if axis < 3 else c.angular_frame)
            return self._safe(vector, frame)
        if self.mode == JOYSTICK:
            return self._safe(np.concatenate([self._joystick_velocity(now), np.zeros(3)]), base)
        if self.mode == GOTO:
            return self._goto_twist()
        if self._stops_left > 0:
            self._stops_left -= 1
            return TwistCommand(np.zeros(3), np.zeros(3), base)
        return None

    def _joystick_velocity(self, now: float) -> np.ndarray:
        c = self.config
        if self._hand is None or now - self._hand[1] > c.hand_timeout:
            return np.zeros(3)
        if self._hand_origin is None:
            self._hand_origin = self._hand[0].copy()
        displacement = self.axes @ (self._hand[0] - self._hand_origin)
        norm = np.linalg.norm(displacement)
        if norm <= c.joystick_deadband:
            return np.zeros(3)
        velocity = displacement * (c.joystick_gain * (norm - c.joystick_deadband) / norm)
        speed = np.linalg.norm(velocity)
        return velocity * (c.joystick_max_speed / speed) if speed > c.joystick_max_speed else velocity

    def _goto_twist(self) -> TwistCommand:
        c = self.config
        if self._tool is None:
            return TwistCommand(np.zeros(3), np.zeros(3), c.base_frame)
        _, target_p, target_q = self._goto
        position, quaternion = self._tool
        error = target_p - position
        rot_error = (Rotation.from_quat(target_q) * Rotation.from_quat(quaternion).inv()).as_rotvec()
        if np.linalg.norm(error) < c.goto_tolerance and np.linalg.norm(rot_error) < c.goto_angular_tolerance:
            self._halt()
            return TwistCommand(np.zeros(3), np.zeros(3), c.base_frame)
        return self._safe(np.concatenate([c.goto_gain * error, c.goto_angular_gain * rot_error]), c.base_frame,
                          c.linear_speed, c.angular_speed)

    def _safe(self, vector, frame, linear_limit=None, angular_limit=None) -> TwistCommand:
        c = self.config
        vector = np.where(np.isfinite(vector), vector, 0.0)
        linear, angular = vector[:3], vector[3:]
        for part, limit in ((linear, linear_limit or c.max_linear_speed), (angular, angular_limit or c.max_angular_speed)):
            norm = np.linalg.norm(part)
            if norm > limit:
                part *= limit / norm
        return TwistCommand(linear, angular, frame)

    def state(self) -> dict:
        """Mode, last gesture / command, pending command and saved target names."""
        return {"mode": self.mode, "last_gesture": self.last_gesture, "last_command": self.last_command,
                "pending": self.pending, "saved_targets": [t[0] for t in self.targets]}
