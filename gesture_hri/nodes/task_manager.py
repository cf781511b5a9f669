"""Task manager: gesture decisions -> jog twists, gripper commands and saved targets.

Subscribes
  ``gesture/decision`` (gesture_hri_msgs/GestureDecision, reliable);
  ``hand/frame`` (gesture_hri_msgs/HandFrame, sensor QoS): channels 0-2 = hand position (cm),
  for joystick mode; ``tool_pose`` (geometry_msgs/PoseStamped, sensor QoS): for saving and
  going to targets; ``servo/status`` (gesture_hri_msgs/ServoStatus, reliable): why the servo
  halted the robot, passed on in the task state (``robot_halt``).
Publishes
  ``servo/twist_cmd`` (geometry_msgs/TwistStamped, reliable) at ``command_rate`` while a motion
  gesture is active (and at once on each decision); ``gripper/command`` (std_msgs/Bool,
  reliable); ``task/state`` (gesture_hri_msgs/TaskState, latched) on every change and at 1 Hz.
Calls
  ``servo/release_contact_stop`` (std_srvs/Trigger) on each stop gesture acted on within
  ``decision_timeout``: the stop is the operator's deliberate release of a latched contact stop (the
  zero twists that end a motion are not; a late stop halts but releases nothing).
A decision acted on later than ``decision_timeout`` after it was published (its ``decided_at``:
e.g. queued by the reliable transport while a link was down, and delivered when it came back) is
dropped and counted, never executed late (docs/deployment.md) - except a stop, which is always
safe to execute, late or not.
The mapping is the ``gestures.<command>`` parameters (lists of labels); see
:mod:`gesture_hri.robot.task_logic` for the commands and the state machine.
Parameters: :func:`schema` (one table); the writable ones are validated when set and apply at
once. The frame names and speed limits are the servo's: read at start-up from ``servo_node``'s
parameters (:mod:`gesture_hri.robot.servo_interface`); the node refuses to start when its
speeds exceed them.
"""
import time

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, TwistStamped
from gesture_hri_msgs.msg import GestureDecision, HandFrame, ServoStatus, TaskState
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import GetParameters
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from gesture_hri.channels import POSITION
from gesture_hri.robot.rejections import RejectionCounter
from gesture_hri.robot.servo_interface import SHARED_NAMES, ServoInterface, from_parameters
from gesture_hri.robot.status import halt_reason
from gesture_hri.robot.task_logic import COMMANDS, DEFAULT_GESTURES, TaskConfig, TaskLogic
from gesture_hri.ros import qos
from gesture_hri.ros.bad_input import subscribe_checked
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import Param, declare_schema, parameter_values
from gesture_hri.ros.time import from_ns, to_ns, to_sec

_TASK = TaskConfig()
# Writable parameters: each a TaskConfig field, validated by TaskConfig when set and applied at once.
_CONFIG_PARAMS = (
    ("linear_frame", "'base' or 'tool': frame of the jog_* translations", None),
    ("angular_frame", "'base' or 'tool': frame of the rotate_* rotations", None),
    ("linear_speed", "m/s; speed of a translation jog (and top speed of go-to); <= the servo's max_linear_speed",
     (1e-4, 5.0)),
    ("angular_speed", "rad/s; speed of a rotation jog (and top speed of go-to); <= the servo's max_angular_speed",
     (1e-4, 10.0)),
    ("jog_hold_time", "s; a jog decision stays active this long (renewed by the same decision)", (0.01, 60.0)),
    ("stop_messages", "zero twists sent when a motion ends (immediate halt)", (0, 100)),
    ("confirm_commands", "commands that wait for the confirm gesture", None),
    ("confirm_timeout", "s; a pending command is dropped after this long without confirmation", (0.1, 600.0)),
    ("joystick_gain", "m/s per cm of hand displacement in joystick mode", (1e-6, 10.0)),
    ("joystick_deadband", "cm; hand displacements below this give no motion", (0.0, 100.0)),
    ("joystick_max_speed", "m/s; joystick speed limit; <= the servo's max_linear_speed", (1e-4, 5.0)),
    ("joystick_axes", "row-major 3x3 matrix from hand (tracker) axes to robot base axes", None),
    ("hand_timeout", "s; an older hand frame pauses joystick motion", (1e-3, 10.0)),
    ("goto_gain", "1/s; proportional gain of go-to on the position error", (1e-3, 100.0)),
    ("goto_angular_gain", "1/s; proportional gain of go-to on the orientation error", (1e-3, 100.0)),
    ("goto_tolerance", "m; go-to ends within this distance", (1e-5, 1.0)),
    ("goto_angular_tolerance", "rad; go-to ends within this angle", (1e-5, 3.2)),
    ("goto_timeout", "s; go-to gives up after this long", (0.1, 3600.0)),
)
_GESTURE_PREFIX = "gestures."


def schema() -> tuple:
    """Every parameter of task_manager, in one table."""
    def default(name):
        value = getattr(_TASK, name)
        return list(value) if isinstance(value, tuple) else value

    return (
        Param("servo_node", "iiwa_sim", "the servo node whose frames and speed limits this node reads at start-up",
              read_only=True),
        Param("servo_timeout", 60.0, "s to wait at start-up for the servo node's parameters", (0.1, 3600.0),
              read_only=True),
        Param("command_rate", 50.0, "Hz; rate of jog twists while a gesture is active", (1.0, 1000.0), read_only=True),
        Param("decision_timeout", 0.5, "s; a decision acted on later than this after it was published (its "
              "decided_at; the hosts' clocks must agree) is dropped and counted, a stop excepted", (0.01, 60.0)),
        *(Param(name, default(name), description, range_) for name, description, range_ in _CONFIG_PARAMS),
        *(Param(f"{_GESTURE_PREFIX}{command}", list(DEFAULT_GESTURES[command]), f"gesture labels that trigger {command}")
          for command in COMMANDS),
    )


def task_config(values: dict, servo: ServoInterface) -> TaskConfig:
    """TaskConfig from parameter values and the servo's interface (raises ValueError with the reason)."""
    config = {name: values[name] for name, _, _ in _CONFIG_PARAMS}
    config["confirm_commands"] = tuple(c for c in config["confirm_commands"] if c)
    config["joystick_axes"] = tuple(config["joystick_axes"])
    config["gestures"] = {command: tuple(label for label in values[f"{_GESTURE_PREFIX}{command}"] if label)
                          for command in COMMANDS}
    return TaskConfig(**config, base_frame=servo.base_frame, tool_frame=servo.tool_frame,
                      max_linear_speed=servo.max_linear_speed, max_angular_speed=servo.max_angular_speed)


class TaskManager(Node):
    def __init__(self):
        super().__init__("task_manager")
        values = declare_schema(self, schema())
        self.servo = self.read_servo_interface(values["servo_node"], values["servo_timeout"])
        try:
            self.config = task_config(values, self.servo)
        except ValueError as exc:
            raise ValueError(f"task_manager refuses to start: {exc} (servo {values['servo_node']!r}: "
                             f"{self.servo})") from None
        self.logic = TaskLogic(self.config)
        self.decision_timeout = values["decision_timeout"]
        self.late = RejectionCounter()
        self.unreleased = RejectionCounter()
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.twist_pub = self.create_publisher(TwistStamped, "servo/twist_cmd", qos.RELIABLE)
        self.gripper_pub = self.create_publisher(Bool, "gripper/command", qos.RELIABLE)
        self.state_pub = self.create_publisher(TaskState, "task/state", qos.LATCHED)
        self.release_client = self.create_client(Trigger, "servo/release_contact_stop")
        self._release_until = None  # a release asked for by a stop gesture, pending until then (monotonic s)
        self.create_subscription(GestureDecision, "gesture/decision", self.on_decision, qos.RELIABLE)
        subscribe_checked(self, HandFrame, "hand/frame", self.on_hand_frame, qos.SENSOR,
                          lambda exc: self.get_logger().warning(f"dropped a hand frame that does not deserialize: "
                                                                f"{exc}", throttle_duration_sec=5.0))
        self.create_subscription(PoseStamped, "tool_pose", self.on_tool_pose, qos.SENSOR)
        self.robot_halt = ""
        self.create_subscription(ServoStatus, "servo/status", self.on_servo_status, qos.RELIABLE)
        self.create_timer(1.0 / values["command_rate"], self.on_tick)
        self.create_timer(1.0, self.publish_state)
        self._published_state = None
        self.publish_state()
        mapped = {label: command for label, command in self.logic.labels.items()}
        self.get_logger().info(f"servo {values['servo_node']!r}: {self.servo}; gesture mapping: {mapped}; "
                               f"confirmation for {list(self.config.confirm_commands)}")

    def read_servo_interface(self, servo_node: str, timeout: float) -> ServoInterface:
        """The servo's frame names and speed limits, from its parameter service (the one source)."""
        client = self.create_client(GetParameters, f"{servo_node}/get_parameters")
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise RuntimeError(f"task_manager: no servo node {servo_node!r} (service {client.srv_name}) within "
                                   f"servo_timeout {timeout:g} s: start iiwa_sim first or set servo_node")
            future = client.call_async(GetParameters.Request(names=list(SHARED_NAMES)))
            rclpy.spin_until_future_complete(self, future, timeout_sec=timeout)
            if not future.done() or future.result() is None:
                raise RuntimeError(f"task_manager: servo node {servo_node!r} did not answer within {timeout:g} s")
            values = [parameter_value_to_python(v) for v in future.result().values]
        finally:
            self.destroy_client(client)
        return from_parameters(dict(zip(SHARED_NAMES, values)), f"servo node {servo_node!r}")

    def on_set_parameters(self, params):
        """Validate a change (ranges, types and read-only are checked by the descriptors first)."""
        try:
            task_config(parameter_values(self, params), self.servo)
        except (TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def on_parameters_set(self, params):
        """Apply an accepted change at once (the next decision and the next twist)."""
        values = parameter_values(self)
        self.config = task_config(values, self.servo)
        self.decision_timeout = values["decision_timeout"]
        self.logic.configure(self.config)
        self.get_logger().info("parameters now: " + ", ".join(f"{p.name}={p.value!r}" for p in params))

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_decision(self, msg: GestureDecision):
        # decided_at rather than the DDS source timestamp: rclpy's EventsExecutor gives no message info
        decided_ns = to_ns(msg.decided_at)
        age = (self.get_clock().now().nanoseconds - decided_ns) * 1e-9 if decided_ns else 0.0
        if age > self.decision_timeout and self.logic.labels.get(msg.label) != "stop":
            since_line = self.late.add("late_decision", time.monotonic())
            if since_line is not None:
                self.get_logger().warning(f"dropped decision {msg.label} x{since_line}: acted on {age:.3f} s after it "
                                          f"was published (decision_timeout {self.decision_timeout:g}); dropped so "
                                          f"far: {self.late.summary()}")
            return
        now = self.now()
        result = self.logic.on_decision(msg.label, now)
        if result.gripper_close is not None:
            self.gripper_pub.publish(Bool(data=result.gripper_close))
        if result.command == "stop" and age <= self.decision_timeout:  # a late stop halts, it releases nothing
            self._release_until = time.monotonic() + self.decision_timeout
            self.release_contact_stop()
        self.send_twist(now)
        if result.command not in (None, "confirm") or result.message:
            self.get_logger().info(f"{msg.label}: {result.message}")
        self.publish_state(changed_only=True)

    def release_contact_stop(self):
        """Ask the servo to release a latched contact stop (answered asynchronously; nothing waits on it).
        Until the service is there, tried again each tick for ``decision_timeout`` after the stop, then dropped."""
        if self._release_until is None:
            return
        if self.release_client.service_is_ready():
            self._release_until = None
            self.release_client.call_async(Trigger.Request()).add_done_callback(self.on_release_answer)
        elif time.monotonic() > self._release_until:
            self._release_until = None
            since_line = self.unreleased.add("no_release_service", time.monotonic())
            if since_line is not None:
                self.get_logger().warning(f"stop: no service {self.release_client.srv_name} to release a contact "
                                          f"stop within decision_timeout (x{since_line})")

    def on_release_answer(self, future):
        response = future.result()
        if response is not None and response.success:
            self.get_logger().info(f"stop: {response.message}")

    def on_hand_frame(self, msg: HandFrame):
        self.logic.on_hand_frame(np.asarray(msg.channels[POSITION], float), to_sec(msg.header.stamp))

    def on_tool_pose(self, msg: PoseStamped):
        p, o = msg.pose.position, msg.pose.orientation
        self.logic.on_tool_pose((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))

    def on_servo_status(self, msg: ServoStatus):
        self.robot_halt = halt_reason(msg.code, msg.message, self.robot_halt)
        self.publish_state(changed_only=True)

    def on_tick(self):
        self.release_contact_stop()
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
        state = {**self.logic.state(), "robot_halt": self.robot_halt}
        if changed_only and state == self._published_state:
            return
        msg = TaskState(mode=state["mode"], last_gesture=state["last_gesture"], last_command=state["last_command"],
                        pending=state["pending"], saved_targets=state["saved_targets"],
                        robot_halt=state["robot_halt"])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.state_pub.publish(msg)
        self._published_state = state


main = node_entry(TaskManager)
