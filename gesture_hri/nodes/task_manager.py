"""Task manager: gesture decisions -> jog twists, gripper commands and saved targets.

Subscribes
  ``/gesture/decision`` (gesture_hri_msgs/GestureDecision, reliable);
  ``/hand/frame`` (gesture_hri_msgs/HandFrame, sensor QoS): channels 0-2 = hand position (cm),
  for joystick mode; ``/tool_pose`` (geometry_msgs/PoseStamped, sensor QoS): for saving and
  going to targets.
Publishes
  ``/servo/twist_cmd`` (geometry_msgs/TwistStamped, reliable) at ``command_rate`` while a motion
  gesture is active (and at once on each decision); ``/gripper/command`` (std_msgs/Bool,
  reliable); ``/task/state`` (gesture_hri_msgs/TaskState, latched) on every change and at 1 Hz.
The mapping is the ``gestures.<command>`` parameters (lists of labels); see
:mod:`gesture_hri.robot.task_logic` for the commands and the state machine.
"""
import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from gesture_hri_msgs.msg import GestureDecision, HandFrame, TaskState
from rclpy.node import Node
from std_msgs.msg import Bool

from gesture_hri.channels import POSITION
from gesture_hri.robot.task_logic import COMMANDS, DEFAULT_GESTURES, TaskConfig, TaskLogic
from gesture_hri.ros import qos
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import from_ns, to_sec

_DESCRIPTIONS = {
    "base_frame": "frame_id the robot accepts for base-frame commands",
    "tool_frame": "frame_id the robot accepts for tool-frame commands",
    "linear_frame": "'base' or 'tool': frame of the jog_* translations",
    "angular_frame": "'base' or 'tool': frame of the rotate_* rotations",
    "linear_speed": "m/s; speed of a translation jog (and top speed of go-to)",
    "angular_speed": "rad/s; speed of a rotation jog (and top speed of go-to)",
    "max_linear_speed": "m/s; the robot's max_linear_speed: no twist sent is faster",
    "max_angular_speed": "rad/s; the robot's max_angular_speed: no twist sent is faster",
    "jog_hold_time": "s; a jog decision stays active this long (renewed by the same decision)",
    "stop_messages": "zero twists sent when a motion ends (immediate halt)",
    "confirm_commands": "commands that wait for the confirm gesture",
    "confirm_timeout": "s; a pending command is dropped after this long without confirmation",
    "joystick_gain": "m/s per cm of hand displacement in joystick mode",
    "joystick_deadband": "cm; hand displacements below this give no motion",
    "joystick_max_speed": "m/s; joystick speed limit",
    "joystick_axes": "row-major 3x3 matrix from hand (tracker) axes to robot base axes",
    "hand_timeout": "s; an older hand frame pauses joystick motion",
    "goto_gain": "1/s; proportional gain of go-to on the position error",
    "goto_angular_gain": "1/s; proportional gain of go-to on the orientation error",
    "goto_tolerance": "m; go-to ends within this distance",
    "goto_angular_tolerance": "rad; go-to ends within this angle",
    "goto_timeout": "s; go-to gives up after this long",
}


class TaskManager(Node):
    def __init__(self):
        super().__init__("task_manager")
        defaults = TaskConfig()
        values = {}
        for name, description in _DESCRIPTIONS.items():
            default = getattr(defaults, name)
            if isinstance(default, tuple):
                default = list(default)
            values[name] = declare(self, name, default, description)
        values["confirm_commands"] = tuple(c for c in values["confirm_commands"] if c)
        values["joystick_axes"] = tuple(values["joystick_axes"])
        values["gestures"] = {
            command: tuple(label for label in declare(self, f"gestures.{command}", list(DEFAULT_GESTURES[command]),
                                                      f"gesture labels that trigger {command}") if label)
            for command in COMMANDS
        }
        self.config = TaskConfig(**values)
        self.logic = TaskLogic(self.config)
        rate = declare(self, "command_rate", 50.0, "Hz; rate of jog twists while a gesture is active", range_=(1.0, 1000.0))
        self.twist_pub = self.create_publisher(TwistStamped, "servo/twist_cmd", qos.RELIABLE)
        self.gripper_pub = self.create_publisher(Bool, "gripper/command", qos.RELIABLE)
        self.state_pub = self.create_publisher(TaskState, "task/state", qos.LATCHED)
        self.create_subscription(GestureDecision, "gesture/decision", self.on_decision, qos.RELIABLE)
        self.create_subscription(HandFrame, "hand/frame", self.on_hand_frame, qos.SENSOR)
        self.create_subscription(PoseStamped, "tool_pose", self.on_tool_pose, qos.SENSOR)
        self.create_timer(1.0 / rate, self.on_tick)
        self.create_timer(1.0, self.publish_state)
        self._published_state = None
        self.publish_state()
        mapped = {label: command for label, command in self.logic.labels.items()}
        self.get_logger().info(f"gesture mapping: {mapped}; confirmation for {list(self.config.confirm_commands)}")

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_decision(self, msg: GestureDecision):
        now = self.now()
        result = self.logic.on_decision(msg.label, now)
        if result.gripper_close is not None:
            self.gripper_pub.publish(Bool(data=result.gripper_close))
        self.send_twist(now)
        if result.command not in (None, "confirm") or result.message:
            self.get_logger().info(f"{msg.label}: {result.message}")
        self.publish_state(changed_only=True)

    def on_hand_frame(self, msg: HandFrame):
        self.logic.on_hand_frame(np.asarray(msg.channels[POSITION], float), to_sec(msg.header.stamp))

    def on_tool_pose(self, msg: PoseStamped):
        p, o = msg.pose.position, msg.pose.orientation
        self.logic.on_tool_pose((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))

    def on_tick(self):
        self.send_twist(self.now())
        self.publish_state(changed_only=True)

    def send_twist(self, now: float):
        twist = self.logic.twist(now)
        if twist is None:
            return
        msg = TwistStamped()
        msg.header.stamp = from_ns(int(now * 1e9))
        msg.header.frame_id = twist.frame
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(v) for v in twist.linear)
        msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z = (float(v) for v in twist.angular)
        self.twist_pub.publish(msg)

    def publish_state(self, changed_only: bool = False):
        state = self.logic.state()
        if changed_only and state == self._published_state:
            return
        msg = TaskState(mode=state["mode"], last_gesture=state["last_gesture"], last_command=state["last_command"],
                        pending=state["pending"], saved_targets=state["saved_targets"])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.state_pub.publish(msg)
        self._published_state = state


main = node_entry(TaskManager)
