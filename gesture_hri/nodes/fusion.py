"""Fusion node: one 28-channel hand frame per glove frame, with the nearest tracker frame.

Subscribes ``/glove/raw`` (GloveFrame) and ``/tracker/pose`` (PoseStamped), publishes
``/hand/frame`` (gesture_hri_msgs/HandFrame), all with sensor-data QoS. The logic
lives in :mod:`gesture_hri.fusion`; bad frames are dropped, counted and logged.
"""
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from gesture_hri_msgs.msg import GloveFrame, HandFrame
from rclpy.node import Node

from gesture_hri.fusion import NearestFrameFusion
from gesture_hri.ros import qos
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import from_ns, to_ns
from gesture_hri.stream.conversions import pose_to_tracker



class Fusion(Node):
    def __init__(self):
        super().__init__("fusion")
        stale = declare(self, "stale_timeout", 0.05,
                        "s; a tracker frame farther than this from a glove frame is stale", range_=(0.001, 10.0))
        max_wait = declare(self, "max_wait", 0.1,
                           "s (wall time); longest a glove frame waits for a tracker frame stamped after it",
                           range_=(0.0, 10.0))
        self.report_period = declare(self, "report_period", 10.0, "s between counter reports in the log")
        self.core = NearestFrameFusion(stale_timeout_s=stale, max_wait_s=max_wait)
        self.pub = self.create_publisher(HandFrame, "hand/frame", qos.SENSOR)
        self.create_subscription(GloveFrame, "glove/raw", self.on_glove, qos.SENSOR)
        self.create_subscription(PoseStamped, "tracker/pose", self.on_tracker, qos.SENSOR)
        self.create_timer(max(max_wait / 4, 0.002), self.flush_waiting)
        self.create_timer(self.report_period, self.report)
        self._reported = {}
        self._last_yaw = None  # keeps the yaw of the fused stream unwrapped

    def on_glove(self, msg: GloveFrame):
        if self.core.add_glove(to_ns(msg.header.stamp), np.asarray(msg.sensors), time.time_ns()):
            self.publish(self.core.release(time.time_ns()))
        else:
            self.warn_drop()

    def on_tracker(self, msg: PoseStamped):
        p, o = msg.pose.position, msg.pose.orientation
        try:
            values = pose_to_tracker((p.x, p.y, p.z), (o.x, o.y, o.z, o.w), yaw_reference=self._last_yaw)
        except ValueError:
            self.core.reject("tracker_invalid_quaternion")
            self.warn_drop()
            return
        if self.core.add_tracker(to_ns(msg.header.stamp), values):
            self._last_yaw = values[3]
            self.publish(self.core.release(time.time_ns()))
        else:
            self.warn_drop()

    def flush_waiting(self):
        if self.core.pending:
            self.publish(self.core.release(time.time_ns()))

    def publish(self, frames):
        for frame in frames:
            msg = HandFrame()
            msg.header.stamp = from_ns(frame.stamp_ns)
            msg.header.frame_id = "hand"
            msg.channels = frame.channels.tolist()
            msg.tracker_stamp = from_ns(frame.tracker_stamp_ns)
            msg.tracker_offset = float(frame.tracker_offset_s)
            msg.tracker_stale = bool(frame.tracker_stale)
            msg.seq = frame.seq
            self.pub.publish(msg)

    def warn_drop(self):
        self.get_logger().warning(f"dropped a bad frame; counters {self.core.counters()}",
                                  throttle_duration_sec=1.0)

    def report(self):
        counters = self.core.counters()
        if counters != self._reported:
            self.get_logger().info(f"fusion counters: {counters}")
            self._reported = counters

    def close(self):
        self.publish(self.core.flush())
        self.get_logger().info(f"fusion counters at exit: {self.core.counters()}")


main = node_entry(Fusion)
