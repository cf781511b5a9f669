"""Simulated operator: a person wearing the glove and the tracker, reacting to the robot.

Publishes ``glove/raw`` (gesture_hri_msgs/GloveFrame, sensor QoS, 100 Hz), ``tracker/pose``
(geometry_msgs/PoseStamped, sensor QoS, 120 Hz) and ``ground_truth`` (what the hand performs),
like the drivers, but live: the hand signal grows with each gesture the operator chooses
(gesture_hri.operator). ``operator/events`` (std_msgs/String, reliable + transient local, one JSON object per
event: gesture, goal_started, goal_reached, wrong_motion, gave_up, task_done). With
``perfect`` it also publishes ``gesture/decision`` itself (ground-truth recognition: run it
without the recognition nodes).
Subscribes ``tool_pose``, ``task/state``, ``gripper/grasped``, ``servo/status`` and
``scene/<object>/pose`` (the breakfast scene's objects): what the person sees.
All parameters are read at start-up (read-only).
"""
import json
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from gesture_hri_msgs.msg import GestureDecision, GloveFrame, GroundTruth, ServoStatus, TaskState
from rclpy.node import Node
from std_msgs.msg import String

from gesture_hri.operator.policy import Observation
from gesture_hri.operator.session import OperatorSession
from gesture_hri.robot.scene import BREAKFAST
from gesture_hri.ros import qos
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import Param, declare_schema
from gesture_hri.ros.time import from_ns
from gesture_hri.stream.conversions import tracker_to_pose

SCHEMA = (
    Param("task", "breakfast", "task script (params/tasks/<name>.yaml or a file)", read_only=True),
    Param("seed", 0, "seed of the operator (reaction time, gesture samples, noise)", (0, 2**31 - 1), read_only=True),
    Param("subject", -1, "static-gesture subject of the operator (-1: the task script's)", (-1, 100000), read_only=True),
    Param("dg_subject", -1, "dynamic-gesture performer (-1: the task script's / scenario's)", (-1, 100000),
          read_only=True),
    Param("data_dir", "", "UC2017 data directory ('' = default search)", read_only=True),
    Param("perfect", False, "publish ground-truth decisions on gesture/decision (no recognition nodes)",
          read_only=True),
    Param("faults", [""], "perfect mode: N:miss or N:LABEL for the N-th performed gesture", read_only=True),
    Param("start_at", 0.0, "wall time (epoch s) the operator starts; 0 = now + start_delay", read_only=True),
    Param("start_delay", 1.0, "s to wait before starting when start_at is 0", (0.0, 3600.0), read_only=True),
    Param("exit_when_done", False, "shut the node down done_linger s after the task is done", read_only=True),
    Param("done_linger", 2.0, "s of idle hand published after the task is done", (0.0, 60.0), read_only=True),
    Param("sensor_period", 0.005, "s between sensor publishing ticks", (0.001, 0.05), read_only=True),
    Param("policy_rate", 50.0, "Hz; how often the operator looks and decides", (1.0, 500.0), read_only=True),
)


class Operator(Node):
    def __init__(self):
        super().__init__("operator")
        v = declare_schema(self, SCHEMA)
        self.session = OperatorSession(
            v["task"], v["seed"], subject=None if v["subject"] < 0 else v["subject"],
            dg_subject=None if v["dg_subject"] < 0 else v["dg_subject"], data_dir=v["data_dir"] or None,
            perfect=v["perfect"], faults=[f for f in v["faults"] if f])
        self.exit_when_done, self.linger = v["exit_when_done"], v["done_linger"]
        start = v["start_at"] if v["start_at"] > 0 else time.time() + v["start_delay"]
        self.start_ns = int(start * 1e9)
        self.obs = Observation(0.0)
        self.bad_poses = {}
        self.glove_pub = self.create_publisher(GloveFrame, "glove/raw", qos.SENSOR)
        self.tracker_pub = self.create_publisher(PoseStamped, "tracker/pose", qos.SENSOR)
        self.truth_pub = self.create_publisher(GroundTruth, "ground_truth", qos.RELIABLE)
        self.event_pub = self.create_publisher(String, "operator/events", qos.EVENT_LOG)
        self.decision_pub = self.create_publisher(GestureDecision, "gesture/decision", qos.RELIABLE) \
            if v["perfect"] else None
        self.create_subscription(PoseStamped, "tool_pose", self.on_tool, qos.SENSOR)
        self.create_subscription(TaskState, "task/state", self.on_task, qos.LATCHED)
        self.create_subscription(String, "gripper/grasped", self.on_grasped, qos.LATCHED)
        self.create_subscription(ServoStatus, "servo/status", self.on_status, qos.RELIABLE)
        for name in (obj.name for obj in BREAKFAST.objects):
            self.create_subscription(PoseStamped, f"scene/{name}/pose",
                                     lambda m, name=name: self.on_object(name, m), qos.SENSOR)
        self.done_at = None
        self.exit_requested = threading.Event()  # set done_linger s after the task is done (node_main ends)
        self.started = False
        self.create_timer(v["sensor_period"], self.on_sensor_tick)
        self.create_timer(1.0 / v["policy_rate"], self.on_policy_tick)
        self.get_logger().info(
            f"operator (subject {self.session.subject}, seed {v['seed']}, reaction time "
            f"{self.session.policy.reaction_s:.2f} s, {'perfect' if v['perfect'] else 'real'} recognition) "
            f"on task {self.session.task.name!r}: {len(self.session.task.goals)} goals; starts at {start:.3f}")

    def now_s(self) -> float:
        return (time.time_ns() - self.start_ns) * 1e-9

    def stamp(self, t_s: float):
        return from_ns(self.start_ns + int(round(t_s * 1e9)))

    # -- what the person sees ----------------------------------------------------------
    def _pose(self, m, what: str):
        """(position, quaternion) of a pose message, or None (counted, logged once a second) when not finite."""
        p, o = m.pose.position, m.pose.orientation
        position, quaternion = np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])
        if np.isfinite(position).all() and np.isfinite(quaternion).all() and np.linalg.norm(quaternion) > 1e-6:
            return position, quaternion
        self.bad_poses[what] = self.bad_poses.get(what, 0) + 1
        self.get_logger().warning(f"ignored a non-finite {what} pose ({self.bad_poses[what]} so far)",
                                  throttle_duration_sec=1.0)
        return None

    def on_tool(self, m):
        pose = self._pose(m, "tool")
        if pose is not None:
            self.obs.tool_position, self.obs.tool_quaternion = pose

    def on_task(self, m):
        self.obs.mode, self.obs.pending = m.mode, m.pending

    def on_grasped(self, m):
        self.obs.grasped = m.data

    def on_status(self, m):
        self.obs.servo_code = int(m.code)

    def on_object(self, name, m):
        pose = self._pose(m, name)
        if pose is not None:
            self.obs.objects[name] = pose

    # -- what the person does ----------------------------------------------------------
    def on_policy_tick(self):
        t = self.now_s()
        if t < 0 or not self.started:
            return
        self.obs.t = t
        self.session.step(self.obs)
        for event in self.session.new_events():
            self.event_pub.publish(String(data=json.dumps({**event, "start_ns": self.start_ns})))
            self.get_logger().info(f"{event['event']}: " + ", ".join(
                f"{k}={v}" for k, v in event.items() if k not in ("event", "gestures")))
            if event["event"] == "task_done":
                self.done_at = t
        if self.decision_pub is not None:
            for d in self.session.decisions_until(t):
                msg = GestureDecision(label=d.label, kind=GestureDecision.DYNAMIC if d.kind == "dynamic"
                                      else GestureDecision.STATIC, score=1.0)
                msg.header.stamp = self.stamp(d.t)
                msg.decided_at = self.get_clock().now().to_msg()
                self.decision_pub.publish(msg)
        if self.done_at is not None and self.exit_when_done and t > self.done_at + self.linger:
            if not self.exit_requested.is_set():
                self.get_logger().info("task done: exiting")
            self.exit_requested.set()

    def on_sensor_tick(self):
        t = self.now_s()
        if t < 0:
            return
        if not self.started:
            self.started = True
            if t > 0.1:  # started late (slow start-up): begin now rather than publish a burst of old frames
                self.get_logger().warning(f"start time passed {t:.2f} s ago: starting now")
                self.start_ns, t = time.time_ns(), 0.0
        batch = self.session.hand.sensors_until(t)
        subject = str(self.session.subject)
        for k in range(len(batch.glove_t)):
            msg = GloveFrame()
            msg.header.stamp = self.stamp(batch.glove_t[k])
            msg.header.frame_id = "glove"
            msg.sensors = batch.glove[k].astype(float).tolist()
            self.glove_pub.publish(msg)
            gt = GroundTruth(phase=int(batch.phase[k]), label=str(batch.label[k]),
                             gesture_index=int(batch.gesture_index[k]), completion=float(batch.completion[k]),
                             subject=subject)
            gt.header = msg.header
            self.truth_pub.publish(gt)
        if len(batch.tracker_t):
            positions, quaternions = tracker_to_pose(batch.tracker)
            for k in range(len(batch.tracker_t)):
                msg = PoseStamped()
                msg.header.stamp = self.stamp(batch.tracker_t[k])
                msg.header.frame_id = "tracker_base"
                p, q = positions[k], quaternions[k]
                msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(x) for x in p)
                o = msg.pose.orientation
                o.x, o.y, o.z, o.w = (float(x) for x in q)
                self.tracker_pub.publish(msg)


main = node_entry(Operator)
