"""Simulated KUKA iiwa: Cartesian jog controller (Pinocchio) driving a pybullet breakfast scene.

Subscribes
  ``servo/twist_cmd`` (geometry_msgs/TwistStamped, reliable): jog command of the tool frame
  origin; ``header.frame_id`` = ``base_frame`` or ``tool_frame``; stamp checked against
  ``incoming_command_timeout``. A rejected command (invalid, or stale on arrival) halts the
  robot, is counted by cause and logged at most once a second per cause.
  ``gripper/command`` (std_msgs/Bool, reliable): True closes, False opens.
Collisions: the servo scales down motion that closes on the scene or the arm itself and halts
it at the stop distance, and latches a contact stop above ``contact_force_threshold``
(:mod:`gesture_hri.robot.collision`; parameters ``check_collisions`` ... in :func:`schema`).
Publishes
  ``joint_states`` (sensor_msgs/JointState, sensor QoS; built only while someone subscribes) and
  ``tool_pose`` (geometry_msgs/PoseStamped, sensor QoS) every control period while the arm moves
  and in the period it stops, at ``still_pose_rate`` while it is still (motion starts and stops
  are published when they happen);
  ``servo/status`` (gesture_hri_msgs/ServoStatus, reliable) on every change and at ``status_rate``;
  ``gripper/grasped`` (std_msgs/String, latched): the held object, "" when none;
  ``scene/<object>/pose`` (geometry_msgs/PoseStamped, sensor QoS) at ``object_pose_rate``.
Services
  ``save_image`` (gesture_hri_msgs/SaveImage): a PNG of the scene (TINY renderer);
  ``scene/set_obstacle`` (gesture_hri_msgs/SetObstacle): add (or replace) / remove a static box
  obstacle at run time (an intrusion, e.g. a person's hand); it counts from the next control period on;
  ``servo/release_contact_stop`` (std_srvs/Trigger): the deliberate release of a latched contact
  stop (the task manager calls it on the stop gesture); success False when none was latched.
Control loop: ``control_rate``, slowed to ``idle_rate`` once nothing has moved for a while and back
at once on any input (:mod:`gesture_hri.robot.idle_rate`).
Parameters: :func:`schema` (one table). The writable ones are validated when set and apply
from the next control period; what is read only at start-up is read-only.
Status codes: see :mod:`gesture_hri.robot.status`.
"""
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from geometry_msgs.msg import PoseStamped, TwistStamped
from gesture_hri_msgs.msg import ServoStatus
from gesture_hri_msgs.srv import SaveImage, SetObstacle
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from gesture_hri.robot.collision import SCALING_LAWS, CollisionGuard, CollisionParameters
from gesture_hri.robot.idle_rate import IDLE_AFTER_S, IdleRate
from gesture_hri.robot.jog_controller import JogCommand, JogController, JogParameters, validate_command
from gesture_hri.robot.model import ROBOTS, load_robot
from gesture_hri.robot.rejections import RejectionCounter
from gesture_hri.robot.simulation import BreakfastSim
from gesture_hri.robot.status import ServoCode
from gesture_hri.ros import qos
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import Param, declare, declare_schema, parameter_values
from gesture_hri.ros.time import from_ns, to_sec

_JOG = JogParameters()
_JOG_PARAMS = (  # name, description, range (all writable: validated by JogParameters, applied at once)
    ("max_linear_speed", "m/s; commands faster than this are scaled down to it", (1e-3, 5.0)),
    ("max_angular_speed", "rad/s; commands faster than this are scaled down to it", (1e-3, 10.0)),
    ("reject_linear_speed", "m/s; commands faster than this are rejected (INVALID_COMMAND); >= max_linear_speed",
     (1e-3, 50.0)),
    ("reject_angular_speed", "rad/s; commands faster than this are rejected (INVALID_COMMAND); >= max_angular_speed",
     (1e-3, 100.0)),
    ("linear_acceleration", "m/s^2; smoothing: largest change of the tool's linear velocity", (1e-3, 100.0)),
    ("angular_acceleration", "rad/s^2; smoothing: largest change of the tool's angular velocity", (1e-3, 500.0)),
    ("incoming_command_timeout", "s; a command older than this is stale (the robot halts), one stamped further "
                                 "ahead is invalid", (1e-3, 10.0)),
    ("lower_singularity_threshold", "Jacobian condition number above which motion toward a singularity slows; "
                                    "< hard_stop_singularity_threshold", (1.0, 1e4)),
    ("hard_stop_singularity_threshold", "Jacobian condition number at which motion toward a singularity stops",
     (1.0, 1e4)),
    ("singular_value_threshold", "smallest singular value below which the IK damping grows", (1e-6, 1.0)),
    ("max_damping", "largest damping factor of the damped least-squares IK", (0.0, 1.0)),
    ("joint_limit_margin", "rad; a joint stops this far from its limit", (0.0, 0.5)),
    ("joint_braking_distance", "rad; a joint slows down over this distance before the margin", (1e-3, 2.0)),
    ("workspace_braking_distance", "m; the tool slows down over this distance before a workspace wall", (1e-3, 1.0)),
    ("nullspace_gain", "gain of the joint-centring motion in the null space (while jogging)", (0.0, 10.0)),
)
JOG_NAMES = tuple(name for name, _, _ in _JOG_PARAMS) + ("workspace_min", "workspace_max")
_COLLISION = CollisionParameters()
_COLLISION_PARAMS = (  # name, description, range (all writable: validated by CollisionParameters, applied at once)
    ("check_collisions", "scale motion near the scene / the arm itself and stop on contact (MoveIt Servo's "
                         "check_collisions)", None),
    ("collision_check_rate", "Hz; rate of the closest-point checks (MoveIt Servo's collision_check_rate); "
                             "the distances are predicted in between", (1.0, 2000.0)),
    ("scene_collision_proximity_threshold", "m; a link closer than this to the scene slows down when closing on it "
                                            "(MoveIt Servo's name)", (1e-3, 1.0)),
    ("self_collision_proximity_threshold", "m; the same between two links of the arm (MoveIt Servo's name)",
     (1e-3, 1.0)),
    ("scene_collision_stop_distance", "m; motion closing on the scene halts at this distance; < the threshold",
     (0.0, 0.5)),
    ("self_collision_stop_distance", "m; motion closing two links of the arm halts at this distance; < the threshold",
     (0.0, 0.5)),
    ("collision_scaling_law", f"allowed closing speed over the distance: one of {', '.join(SCALING_LAWS)}", None),
    ("collision_deceleration", "m/s^2; deceleration of the braking law", (1e-3, 100.0)),
    ("contact_force_threshold", "N; a contact force above this stops the arm until released (servo/release_contact_stop) or motion away",
     (1e-3, 1e4)),
    ("grasp_zone", "m; the gripper may touch an object whose grasp point is this close to the tool", (0.0, 0.5)),
)
COLLISION_NAMES = tuple(name for name, _, _ in _COLLISION_PARAMS)
_REJECTION_LOG_PERIOD_S = 1.0


def schema(model, base_frame_default: str, tool_frame_default: str) -> tuple:
    """The parameters that depend on the robot model; ``robot``, ``tool_offset`` and the deprecated
    ``base_frame_id`` / ``tool_frame_id`` (all read-only) are declared before it, as the model needs them."""
    return (
        Param("initial_positions", [float(v) for v in model.home], "rad; initial joint positions", read_only=True),
        Param("control_rate", 250.0, "Hz; control loop and physics rate", (10.0, 2000.0), read_only=True),
        Param("gui", False, "open the pybullet GUI (only when a display exists)", read_only=True),
        Param("base_frame", base_frame_default, "frame_id of base-frame commands (the servo's; task_manager reads it)",
              read_only=True),
        Param("tool_frame", tool_frame_default, "frame_id of tool-frame commands (the servo's; task_manager reads it)",
              read_only=True),
        Param("report_period", 10.0, "s between reports of the rejected-command counts in the log", (0.1, 3600.0),
              read_only=True),
        Param("grasp_distance", 0.03, "m; closing grasps an object whose grasp point is this close to the tool",
              (0.0, 0.2)),
        Param("status_rate", 10.0, "Hz; status republished at least this often", (0.1, 1000.0)),
        Param("object_pose_rate", 20.0, "Hz; rate of scene/<object>/pose", (0.1, 1000.0)),
        Param("still_pose_rate", 10.0, "Hz; rate of tool_pose and joint_states while the arm is still "
              "(every control period while it moves)", (0.1, 1000.0)),
        Param("idle_rate", 50.0, f"Hz; control and physics rate while nothing moves (the arm still and asked for no "
              f"motion, the scene's objects at rest, for {IDLE_AFTER_S:g} s); a command, a gripper or scene change "
              f"returns to control_rate at once; <= control_rate", (1.0, 2000.0)),
        Param("image_width", 320, "px; saved image width", (16, 4096)),
        Param("image_height", 240, "px; saved image height", (16, 4096)),
        *(Param(name, float(getattr(_JOG, name)), description, range_) for name, description, range_ in _JOG_PARAMS),
        Param("workspace_min", list(_JOG.workspace_min),
              "m; lower corner of the tool's workspace box (base frame); 3 values below workspace_max"),
        Param("workspace_max", list(_JOG.workspace_max), "m; upper corner of the tool's workspace box (base frame)"),
        *(Param(name, getattr(_COLLISION, name), description, range_)
          for name, description, range_ in _COLLISION_PARAMS),
    )


class IiwaSim(Node):
    def __init__(self):
        super().__init__("iiwa_sim")
        robot = declare(self, "robot", "kuka_iiwa", f"robot model: one of {sorted(ROBOTS)}", read_only=True)
        # deprecated names of base_frame / tool_frame (before 2026-12): still read, with a warning
        aliases = {old: declare(self, old, "", f"deprecated: use {old[:-3]}", read_only=True)
                   for old in ("base_frame_id", "tool_frame_id")}
        for old, value in aliases.items():
            if value:
                self.get_logger().warning(f"parameter {old} is deprecated: use {old[:-3]}")
        spec = ROBOTS.get(robot, ROBOTS["kuka_iiwa"])
        tool_offset = declare(self, "tool_offset", list(spec.tool_offset), "m; tool frame origin in the flange frame",
                              read_only=True)
        self.model = load_robot(robot, tool_offset=tuple(tool_offset))
        values = declare_schema(self, schema(self.model, aliases["base_frame_id"] or self.model.base_link,
                                             aliases["tool_frame_id"] or _JOG.tool_frame))
        self.rate = values["control_rate"]
        self.controller = JogController(self.model, self.jog_parameters(values),
                                        q0=np.asarray(values["initial_positions"], float))
        self.sim = BreakfastSim(self.model, gui=values["gui"], time_step=1.0 / self.rate,
                                grasp_distance=values["grasp_distance"], q0=self.controller.q)
        self.controller.guard = CollisionGuard(self.model, self.sim, self.collision_parameters(values))
        if values["gui"] and not self.sim.gui:
            self.get_logger().warning("gui requested but no DISPLAY: running headless")
        try:  # (a change at run time is refused)
            self.check_idle_rate(values)
        except ValueError as exc:
            self.get_logger().warning(f"{exc}: the loop stays at control_rate")
        self.apply_node_settings(values)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)

        self.joint_pub = self.create_publisher(JointState, "joint_states", qos.SENSOR)
        self.pose_pub = self.create_publisher(PoseStamped, "tool_pose", qos.SENSOR)
        self.status_pub = self.create_publisher(ServoStatus, "servo/status", qos.RELIABLE)
        self.grasped_pub = self.create_publisher(String, "gripper/grasped", qos.LATCHED)
        self.object_pubs = {name: self.create_publisher(PoseStamped, f"scene/{name}/pose", qos.SENSOR)
                            for name in self.sim.bodies}
        self.create_subscription(TwistStamped, "servo/twist_cmd", self.on_twist, qos.RELIABLE)
        self.create_subscription(Bool, "gripper/command", self.on_gripper, qos.RELIABLE)
        self.create_service(SaveImage, "save_image", self.on_save_image)
        self.create_service(SetObstacle, "scene/set_obstacle", self.on_set_obstacle)
        self.create_service(Trigger, "servo/release_contact_stop", self.on_release_contact_stop)
        self.command = None
        self.rejections = RejectionCounter(_REJECTION_LOG_PERIOD_S)
        self._reported = "none"
        self._last_status = (None, "")
        self._last_status_time = 0.0
        self._last_object_time = -np.inf  # when the latest object poses were due
        self._last_pose_time = -np.inf
        self._was_moving = False
        self._ticks = 0
        self._idle_ticks = 0  # of them at idle_rate
        self._last_tick = None
        self.idle = IdleRate()  # when the control loop may run at idle_rate
        self._started = time.monotonic()
        self.publish_grasped()
        self.tick_timer = self.create_timer(1.0 / self.rate, self.on_tick)
        self.create_timer(values["report_period"], self.report)
        self.get_logger().info(
            f"{robot} ready: {self.model.nq} joints, base {self.params.base_frame!r}, tool {self.params.tool_frame!r}, "
            f"{self.rate:.0f} Hz, {'GUI' if self.sim.gui else 'headless'}")

    @property
    def params(self) -> JogParameters:
        return self.controller.params

    @staticmethod
    def jog_parameters(values: dict) -> JogParameters:
        """JogParameters from parameter values (raises ValueError with the reason when inconsistent)."""
        jog = {name: values[name] for name in JOG_NAMES if name in values}
        for name in ("workspace_min", "workspace_max"):
            jog[name] = tuple(float(v) for v in jog[name])
        return JogParameters(base_frame=values["base_frame"], tool_frame=values["tool_frame"], **jog)

    @staticmethod
    def collision_parameters(values: dict) -> CollisionParameters:
        """CollisionParameters from parameter values (raises ValueError with the reason when inconsistent)."""
        return CollisionParameters(**{name: values[name] for name in COLLISION_NAMES})

    @staticmethod
    def check_idle_rate(values: dict) -> None:
        if values["idle_rate"] > values["control_rate"]:
            raise ValueError(f"idle_rate ({values['idle_rate']:g} Hz) must be <= control_rate "
                             f"({values['control_rate']:g} Hz)")

    def apply_node_settings(self, values: dict) -> None:
        self.idle_period = 1.0 / min(values["idle_rate"], values["control_rate"])  # start-up: see __init__
        self.sim.grasp_distance = float(values["grasp_distance"])
        self.status_period = 1.0 / values["status_rate"]
        self.object_period = 1.0 / values["object_pose_rate"]
        self.still_pose_period = 1.0 / values["still_pose_rate"]
        self.image_size = (values["image_width"], values["image_height"])

    def on_set_parameters(self, params):
        """Validate a change (ranges, types and read-only are checked by the descriptors first)."""
        values = parameter_values(self, params)
        try:
            self.jog_parameters(values)
            self.collision_parameters(values)
            self.check_idle_rate(values)
        except (TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def on_parameters_set(self, params):
        """Apply an accepted change at once: the next control period uses it."""
        values = parameter_values(self)
        self.controller.params = self.jog_parameters(values)
        self.controller.guard.params = self.collision_parameters(values)
        self.apply_node_settings(values)
        self.wake()  # a new idle_rate (or anything else) applies from a full-rate period
        self.get_logger().info("parameters now: " + ", ".join(f"{p.name}={p.value!r}" for p in params))

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_twist(self, msg: TwistStamped):
        t, w = msg.twist.linear, msg.twist.angular
        command = JogCommand(np.array([t.x, t.y, t.z]), np.array([w.x, w.y, w.z]), msg.header.frame_id,
                             to_sec(msg.header.stamp))
        check = validate_command(command, self.params, self.now())
        if check.code != ServoCode.NO_WARNING:
            since_line = self.rejections.add(check.cause, time.monotonic())
            if since_line is not None:
                self.get_logger().warning(f"rejected jog command [{check.cause}] x{since_line}: {check.message} "
                                          f"(rejected so far: {self.rejections.summary()})")
                self.publish_status(check.code, check.message, force=True)
        self.command = command  # a rejected command replaces the last one: the robot halts
        self.wake()

    def report(self):
        summary = self.rejections.summary()
        if summary != self._reported:
            self.get_logger().info(f"rejected commands so far: {summary}")
            self._reported = summary

    def on_gripper(self, msg: Bool):
        if msg.data:
            grasped = self.sim.close_gripper()
            self.get_logger().info(f"gripper closed on {grasped!r}" if grasped else "gripper closed on nothing")
        else:
            self.sim.open_gripper()
            self.get_logger().info("gripper opened")
        self.publish_grasped()
        self.wake()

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

    def on_set_obstacle(self, request, response):
        name = request.name
        try:
            if request.remove:
                response.success = self.sim.remove_obstacle(name)
                response.message = f"removed obstacle {name!r}" if response.success else f"no obstacle {name!r}"
            else:
                self.sim.add_obstacle(name, list(request.size), list(request.position))
                self.controller.guard.check_now()
                response.success, response.message = True, f"obstacle {name!r} at {list(request.position)}"
        except ValueError as exc:
            response.success, response.message = False, str(exc)
        self.get_logger().info(response.message)
        self.wake()
        return response

    def on_release_contact_stop(self, request, response):
        response.success = self.controller.guard.release_contact_stop()
        response.message = "contact stop released" if response.success else "no contact stop latched"
        if response.success:
            self.get_logger().info(response.message)
            self.wake()
        return response

    def wake(self) -> None:
        """An input that may move something (a command, a gripper or scene change): back to control_rate, and
        a control period at once if the loop was idle."""
        if self.idle.wake():
            self.set_period(1.0 / self.rate)
            self._last_tick = None  # the first period integrates a nominal one, not the idle gap
            self.on_tick()

    def set_period(self, period_s: float) -> None:
        self.tick_timer.timer_period_ns = int(period_s * 1e9)
        self.tick_timer.reset()

    def settle_rate(self, now: float, moving: bool) -> None:
        """idle_rate once nothing has moved for IDLE_AFTER_S, control_rate as soon as something does."""
        quiet = not (moving or self._was_moving) and self.controller.holding and self.sim.at_rest()
        change = self.idle.observe(now, quiet)
        if change is not None:
            self.set_period(self.idle_period if change else 1.0 / self.rate)

    def on_tick(self):
        now = self.now()
        tick = time.monotonic()
        # integrate over the measured period (timer jitter must not slow the tool down), bounded
        nominal = 1.0 / self.rate
        # (the floor only keeps dt > 0: the tool never covers more than the time that passed)
        dt = nominal if self._last_tick is None else min(max(tick - self._last_tick, 1e-3 * nominal), 2.5 * nominal)
        self._last_tick = tick
        step = self.controller.step(self.command, now, dt)
        self.sim.step(step.q, step.qdot)
        self.controller.guard.after_step(step.q)
        stamp = from_ns(int(now * 1e9))
        moving = bool(step.qdot.any())
        if moving or self._was_moving or now - self._last_pose_time >= self.still_pose_period:
            self._last_pose_time = now  # every moving period and the one it stopped in, then the still rate
            self.publish_arm(stamp, step)
        self.settle_rate(now, moving)
        self._was_moving = moving
        self.publish_status(step.code, step.message)
        since = now - self._last_object_time
        if since >= self.object_period:  # counted from when they were due: the rate holds on average at a
            late = min(since - self.object_period, self.object_period)  # loop rate that is no multiple of it
            self._last_object_time = now - late if np.isfinite(since) else now
            for name, (position, quaternion) in self.sim.object_poses().items():
                self.object_pubs[name].publish(self.pose_message(stamp, position, quaternion))
        self._ticks += 1
        self._idle_ticks += self.idle.idle

    def publish_arm(self, stamp, step) -> None:
        """The tool pose, and the joint states when someone subscribes (none in the pipeline: no message to build)."""
        if self.joint_pub.get_subscription_count():
            joints = JointState()
            joints.header.stamp = stamp
            joints.header.frame_id = self.params.base_frame
            joints.name = self.model.joint_names
            joints.position = step.q.tolist()
            joints.velocity = step.qdot.tolist()
            self.joint_pub.publish(joints)
        tool = self.controller.tool_pose
        self.pose_pub.publish(self.pose_message(stamp, tool.translation, pin.Quaternion(tool.rotation).coeffs()))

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
        if code in (ServoCode.STALE_COMMAND, ServoCode.INVALID_COMMAND) and self.rejections.totals:
            message = f"{message} (rejected so far: {self.rejections.summary()})"
        msg = ServoStatus(code=int(code), message=message)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)
        self._last_status, self._last_status_time = (int(code), message), now

    def close(self):
        elapsed = time.monotonic() - self._started
        self.get_logger().info(f"{self._ticks} control periods in {elapsed:.1f} s "
                               f"({self._ticks / max(elapsed, 1e-9):.1f} Hz on average), {self._idle_ticks} of "
                               f"them at idle_rate; "
                               f"rejected commands: {self.rejections.summary()}; {self.controller.guard.summary()}")
        self.sim.close()


main = node_entry(IiwaSim)
