"""Fusion node: one 28-channel hand frame per glove frame, with the preceding (or nearest, or latest) tracker frame.

Subscribes ``/glove/raw`` (GloveFrame) and ``/tracker/pose`` (PoseStamped), publishes
``/hand/frame`` (gesture_hri_msgs/HandFrame), all with sensor-data QoS. The logic
lives in :mod:`gesture_hri.fusion`; bad frames (wrong size, NaN, invalid quaternion,
stamps out of order or beyond ``max_future`` of the node's clock) are dropped, counted
by cause and logged (throttled per cause); frames that never arrived (best-effort frames
lost on a slow link) are counted from each stream's stamp gaps (``glove_missing``,
``tracker_missing``); see docs/pipeline.md, "What bad input gets".
"""
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from gesture_hri_msgs.msg import GloveFrame, HandFrame
from rclpy.node import Node

from gesture_hri import channels
from gesture_hri.fusion import DEFAULT_POLICY, FrameFusion
from gesture_hri.ros import qos, wire
from gesture_hri.ros.bad_input import DropLog, subscribe_checked
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import to_ns
from gesture_hri.stamp_gate import StampLimits
from gesture_hri.stream.conversions import pose_to_tracker


class Fusion(Node):
    def __init__(self):
        super().__init__("fusion")
        stale = declare(self, "stale_timeout", 0.05, "s; a tracker frame farther than this from a glove frame is "
                        "stale", read_only=True, range_=(0.001, 10.0))
        max_wait = declare(self, "max_wait", 0.1, "s (wall time); longest a glove frame waits for the tracker frame "
                           "its policy pairs it with (then: the best one received)", read_only=True, range_=(0.0, 10.0))
        defaults = StampLimits()
        stamps = StampLimits(
            max_future_s=declare(self, "max_future", defaults.max_future_s,
                                 "s; a frame stamped farther than this ahead of the node's clock (or of its "
                                 "stream's progress) is dropped", read_only=True, range_=(0.001, 1e9)),
            resync_frames=declare(self, "resync_frames", defaults.resync_frames,
                                  "consecutive frames with rejected stamps after which a stream is "
                                  "resynchronised to the next frame's stamp", read_only=True))
        policy = declare(self, "policy", DEFAULT_POLICY, "which tracker frame a glove frame gets: nearest (in time, "
                         "waiting for it), preceding (the newest stamped at or before it, waiting only while one "
                         "may be in flight) or latest (the newest received, no wait)", read_only=True)
        glove_rate = declare(self, "glove_rate", channels.GLOVE_RATE_HZ, "Hz; the glove's nominal frame rate (a "
                             "stamp gap of more than 1.5 periods counts the frames it leaves out as missing)",
                             read_only=True, range_=(1.0, 10000.0))
        tracker_rate = declare(self, "tracker_rate", channels.TRACKER_RATE_HZ, "Hz; the tracker's nominal frame "
                               "rate (for the missing-frame count)", read_only=True, range_=(1.0, 10000.0))
        self.report_period = declare(self, "report_period", 10.0, "s between counter reports in the log")
        self.core = FrameFusion(stale_timeout_s=stale, max_wait_s=max_wait, stamps=stamps, policy=policy,
                                glove_rate_hz=glove_rate, tracker_rate_hz=tracker_rate)
        self.drops = DropLog(self.get_logger())
        self.pub = self.create_publisher(HandFrame, "hand/frame", qos.SENSOR)
        self.wire = wire.Wire(HandFrame)  # sent serialized: rclpy's message conversion costs more than fusion
        subscribe_checked(self, GloveFrame, "glove/raw", self.on_glove, qos.SENSOR,
                          lambda exc: self.on_malformed("glove", exc))
        subscribe_checked(self, PoseStamped, "tracker/pose", self.on_tracker, qos.SENSOR,
                          lambda exc: self.on_malformed("tracker", exc))
        self.create_timer(max(max_wait / 4, 0.002), self.flush_waiting)
        self.create_timer(self.report_period, self.report)
        self._reported = {}
        self._resyncs = {"glove": 0, "tracker": 0}
        self._first = set()  # streams whose first frame was logged
        self._missing = {"glove": 0, "tracker": 0}  # frames missing by stamp gaps, as last logged
        self._last_yaw = None  # keeps the yaw of the fused stream unwrapped

    def on_glove(self, msg: GloveFrame):
        stamp = to_ns(msg.header.stamp)
        if self.core.add_glove(stamp, np.asarray(msg.sensors), time.time_ns()):
            self.note_first("glove", stamp)
            self.note_resync("glove", stamp)
            self.note_gap("glove", stamp)
            self.publish(self.core.release(time.time_ns()))
        else:
            self.warn_drop(f"glove frame stamped {stamp * 1e-9:.3f} s")

    def on_tracker(self, msg: PoseStamped):
        p, o = msg.pose.position, msg.pose.orientation
        stamp = to_ns(msg.header.stamp)
        try:
            values = pose_to_tracker((p.x, p.y, p.z), (o.x, o.y, o.z, o.w), yaw_reference=self._last_yaw)
        except ValueError:
            self.core.reject("tracker_invalid_quaternion")
            self.warn_drop(f"tracker pose stamped {stamp * 1e-9:.3f} s")
            return
        if self.core.add_tracker(stamp, values, time.time_ns()):
            self.note_first("tracker", stamp)
            self.note_resync("tracker", stamp)
            self.note_gap("tracker", stamp)
            self._last_yaw = values[3]
            self.publish(self.core.release(time.time_ns()))
        else:
            self.warn_drop(f"tracker pose stamped {stamp * 1e-9:.3f} s")

    def on_malformed(self, stream: str, exc: Exception):
        self.core.reject(f"{stream}_malformed")
        self.warn_drop(f"a {stream} message that does not deserialize (truncated?): {exc}")

    def flush_waiting(self):
        if self.core.pending:
            self.publish(self.core.release(time.time_ns()))

    def publish(self, frames):
        for frame in frames:
            self.pub.publish(self.wire.pack(
                header=wire.header(frame.stamp_ns, "hand"), channels=frame.channels,
                tracker_stamp=wire.stamp(frame.tracker_stamp_ns), tracker_offset=float(frame.tracker_offset_s),
                tracker_stale=bool(frame.tracker_stale), seq=frame.seq))

    def note_first(self, stream: str, stamp_ns: int):
        """Log the stamp of a stream's first admitted frame (frames a sender published before it was
        matched are lost on best-effort topics: this says from where the stream was received)."""
        if stream not in self._first:
            self._first.add(stream)
            self.get_logger().info(f"first {stream} frame: stamp {stamp_ns} ns")

    def note_resync(self, stream: str, stamp_ns: int):
        if self.core.resyncs[f"{stream}_resync"] != self._resyncs[stream]:
            self._resyncs[stream] = self.core.resyncs[f"{stream}_resync"]
            self.drops.warn(f"{stream}_resync", f"the {stream} stream is resynchronised at {stamp_ns * 1e-9:.3f} s "
                            f"after {self.core.stamps.resync_frames} frames with rejected stamps")

    def note_gap(self, stream: str, stamp_ns: int):
        missing = self.core.missing[f"{stream}_missing"]
        if missing != self._missing[stream]:
            self._missing[stream] = missing
            _, lost, gap_ns = self.core.last_gap
            self.drops.warn(f"{stream}_missing", lambda: (
                f"{lost} {stream} frames missing before {stamp_ns * 1e-9:.3f} s (a stamp gap of {gap_ns * 1e-6:.0f} "
                f"ms: lost in transit, or the sensor paused); {missing} so far"))

    def warn_drop(self, what: str):
        self.drops.warn(self.core.last_drop, lambda: f"dropped {what}; counters {self.core.counters()}")

    def report(self):
        counters = self.core.counters()
        if counters != self._reported:
            self.get_logger().info(f"fusion counters: {counters}")
            self._reported = counters

    def close(self):
        self.publish(self.core.flush())
        self.get_logger().info(f"fusion counters at exit: {self.core.counters()}")


main = node_entry(Fusion)
