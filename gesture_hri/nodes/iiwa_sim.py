"""Simulated KUKA iiwa: Cartesian jog controller (Pinocchio) driving a pybullet breakfast scene.

Subscribes
  ``/servo/twist_cmd`` (geometry_msgs/TwistStamped, reliable): jog command of the tool frame
  origin; ``header.frame_id`` = ``base_frame_id`` or ``tool_frame_id``; stamp checked against
  ``incoming_command_timeout``.
  ``/gripper/command`` (std_msgs/Bool, reliable): True closes, False opens.
Publishes
  ``/joint_states`` (sensor_msgs/JointState, sensor QoS) and ``/tool_pose``
  (geometry_msgs/PoseStamped, sensor QoS) every control period;
  ``/servo/status`` (gesture_hri_msgs/ServoStatus, reliable) on every change and at ``status_rate``;
  ``/gripper/grasped`` (std_msgs/String, latched): the held object, "" when none;
  ``/scene/<object>/pose`` (geometry_msgs/PoseStamped, sensor QoS) at ``object_pose_rate``.
Service
  ``/save_image`` (gesture_hri_msgs/SaveImage): a PNG of the scene (TINY renderer).
Status codes: see :mod:`gesture_hri.robot.status`.
"""
import time
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from gesture_hri_msgs.msg import ServoStatus
from gesture_hri_msgs.srv import SaveImage
from rclpy.node import Node
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String

from gesture_hri.robot.jog_controller import JogCommand, JogController, JogParameters, validate_command
from gesture_hri.robot.model import ROBOTS, load_robot
from gesture_hri.robot.simulation import BreakfastSim
from gesture_hri.robot.status import ServoCode
from gesture_hri.ros import qos
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import from_ns, to_sec

_JOG_DESCRIPTIONS = {
    "max_linear_speed": "m/s; commands faster than this are scaled down to it",
    "max_angular_speed": "rad/s; commands faster than this are scaled down to it",
    "reject_linear_speed": "m/s; commands faster than this are rejected (INVALID_COMMAND)",
    "reject_angular_speed": "rad/s; commands faster than this are rejected (INVALID_COMMAND)",
    "linear_acceleration": "m/s^2; smoothing: largest change of the tool's linear velocity",
    "angular_acceleration": "rad/s^2; smoothing: largest change of the tool's angular velocity",
    "incoming_command_timeout": "s; a command whose stamp is older than this is stale: the robot halts",
    "lower_singularity_threshold": "Jacobian condition number above which motion toward a singularity slows",
    "hard_stop_singularity_threshold": "Jacobian condition number at which motion toward a singularity stops",
    "singular_value_threshold": "smallest singular value below which the IK damping grows",
    "max_damping": "largest damping factor of the damped least-squares IK",
    "joint_limit_margin": "rad; a joint stops this far from its limit",
    "joint_braking_distance": "rad; a joint slows down over this distance before the margin",
    "workspace_braking_distance": "m; the tool slows down over this distance before a workspace wall",
    "nullspace_gain": "gain of the joint-centring motion in the null space (while jogging)",
}


class IiwaSim(Node):
    def __init__(self):
        super().__init__("iiwa_sim")
        robot = declare(self, "robot", "kuka_iiwa", f"robot model: one of {sorted(ROBOTS)}")
        tool_offset = declare(self, "tool_offset", list(ROBOTS.get(robot, ROBOTS["kuka_iiwa"]).tool_offset),
                              "m; tool frame origin in the flange frame")
        self.model = load_robot(robot, tool_offset=tuple(tool_offset))
        initial = declare(self, "initial_positions", [float(v) for v in self.model.home],
                          "rad; initial joint positions")
        self.rate = declare(self, "control_rate", 250.0, "Hz; control loop and physics rate", range_=(10.0, 2000.0))
        gui = declare(self, "gui", False, "open the pybullet GUI (only when a display exists)")
        grasp_distance = declare(self, "grasp_distance", 0.03,
                                 "m; closing grasps an object whose grasp point is this close to the tool")
        self.status_period = 1.0 / declare(self, "status_rate", 10.0, "Hz; status republished at least this often")
        self.object_period = 1.0 / declare(self, "object_pose_rate", 20.0, "Hz; rate of /scene/<object>/pose")
        self.image_size = (declare(self, "image_width", 320, "px; saved image width"),
                           declare(self, "image_height", 240, "px; saved image height"))
        defaults = JogParameters(base_frame=self.model.base_link)
        values = {"base_frame": declare(self, "base_frame_id", defaults.base_frame, "frame_id of base-frame commands"),
                  "tool_frame": declare(self, "tool_frame_id", defaults.tool_frame, "frame_id of tool-frame commands")}
        for name, description in _JOG_DESCRIPTIONS.items():
            values[name] = declare(self, name, float(getattr(defaults, name)), description)
        values["workspace_min"] = tuple(declare(self, "workspace_min", list(defaults.workspace_min),
                                                "m; lower corner of the tool's workspace box (base frame)"))
        values["workspace_max"] = tuple(declare(self, "workspace_max", list(defaults.workspace_max),
                                                "m; upper corner of the tool's workspace box (base frame)"))
        self.params = JogParameters(**values)
        self.controller = JogController(self.model, self.params, q0=np.asarray(initial, float))
        self.sim = BreakfastSim(self.model, gui=gui, time_step=1.0 / self.rate, grasp_distance=grasp_distance,
                                q0=self.controller.q)
        if gui and not self.sim.gui:
            self.get_logger().warning("gui requested but no DISPLAY: running headless")

        self.joint_pub = self.create_publisher(JointState, "joint_states", qos.SENSOR)
        self.pose_pub = self.create_publisher(PoseStamped, "tool_pose", qos.SENSOR)
        self.status_pub = self.create_publisher(ServoStatus, "servo/status", qos.RELIABLE)
        self.grasped_pub = self.create_publisher(String, "gripper/grasped", qos.LATCHED)
        self.object_pubs = {name: self.create_publisher(PoseStamped, f"scene/{name}/pose", qos.SENSOR)
                            for name in self.sim.bodies}
        self.create_subscription(TwistStamped, "servo/twist_cmd", self.on_twist, qos.RELIABLE)
        self.create_subscription(Bool, "gripper/command", self.on_gripper, qos.RELIABLE)
        self.create_service(SaveImage, "save_image", self.on_save_image)
        self.command = None
        self._last_status = (None, "")
        self._last_status_time = 0.0
        self._last_object_time = -np.inf
        self._ticks = 0
        self._last_tick = None
        self._last_rejection = (None, 0.0)
        self._started = time.monotonic()
        self.publish_grasped()
        self.create_timer(1.0 / self.rate, self.on_tick)
        self.get_logger().info(
            f"{robot} ready: {self.model.nq} joints, base {self.params.base_frame!r}, tool {self.params.tool_frame!r}, "
            f"{self.rate:.0f} Hz, {'GUI' if self.sim.gui else 'headless'}")

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_twist(self, msg: TwistStamped):
        t, w = msg.twist.linear, msg.twist.angular
        command = JogCommand(np.array([t.x, t.y, t.z]), np.array([w.x, w.y, w.z]), msg.header.frame_id,
                             to_sec(msg.header.stamp))
        code, message = validate_command(command, self.params, self.now())
        if code == ServoCode.INVALID_COMMAND:
            self.log_rejection(message)
            self.publish_status(code, message, force=True)
        self.command = command

    def log_rejection(self, message: str):
        """One log line per distinct reason, repeated at most once a second."""
        now = time.monotonic()
        reason = message.split(" ")[0:3]
        if reason != self._last_rejection[0] or now - self._last_rejection[1] >= 1.0:
            self.get_logger().warning(f"rejected jog command: {message}")
            self._last_rejection = (reason, now)

    def on_gripper(self, msg: Bool):
        if msg.data:
            grasped = self.sim.close_gripper()
            self.get_logger().info(f"gripper closed on {grasped!r}" if grasped else "gripper closed on nothing")
        else:
            self.sim.open_gripper()
            self.get_logger().info("gripper opened")
        self.publish_grasped()

    def publish_grasped(self):
        self.grasped_pub.publish(String(data=self.sim.grasped or ""))

    def on_save_image(self, request, response):
        try:
            path = Path(request.path)
            path.parent.mkdir(parents=True, exist_ok=True)
            self.sim.save_image(path, *self.image_size)
            response.success, response.message = True, f"saved {path}"
        except (OSError, ValueError) as exc:
            response.success, response.message = False, f"could not save {request.path!r}: {exc}"
        return response

    def on_tick(self):
        now = self.now()
        tick = time.monotonic()
        # integrate over the measured period (timer jitter must not slow the tool down), bounded
        nominal = 1.0 / self.rate
        dt = nominal if self._last_tick is None else min(max(tick - self._last_tick, 0.5 * nominal), 2.5 * nominal)
        self._last_tick = tick
        step = self.controller.step(self.command, now, dt)
        self.sim.step(step.q, step.qdot)
        stamp = from_ns(int(now * 1e9))
        joints = JointState()
        joints.header.stamp = stamp
        joints.header.frame_id = self.params.base_frame
        joints.name = self.model.joint_names
        joints.position = step.q.tolist()
        joints.velocity = step.qdot.tolist()
        self.joint_pub.publish(joints)
        self.pose_pub.publish(self.pose_message(stamp, self.controller.tool_pose.translation,
                                                Rotation.from_matrix(self.controller.tool_pose.rotation).as_quat()))
        self.publish_status(step.code, step.message)
        if now - self._last_object_time >= self.object_period:
            self._last_object_time = now
            for name, (position, quaternion) in self.sim.object_poses().items():
                self.object_pubs[name].publish(self.pose_message(stamp, position, quaternion))
        self._ticks += 1

    def pose_message(self, stamp, position, quaternion) -> PoseStamped:
        msg = PoseStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = self.params.base_frame
        p, o = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z = (float(v) for v in position)
        o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
        return msg

    def publish_status(self, code, message, force=False):
        now = time.monotonic()
        if not force and int(code) == self._last_status[0] and now - self._last_status_time < self.status_period:
            return
        msg = ServoStatus(code=int(code), message=message)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)
        self._last_status, self._last_status_time = (int(code), message), now

    def close(self):
        elapsed = time.monotonic() - self._started
        self.get_logger().info(f"{self._ticks} control periods in {elapsed:.1f} s "
                               f"({self._ticks / max(elapsed, 1e-9):.1f} Hz)")
        self.sim.close()


main = node_entry(IiwaSim)
