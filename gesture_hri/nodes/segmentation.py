"""Segmentation node: per-frame motion state and segment events from the fused hand frames.

Subscribes ``/hand/frame`` (HandFrame, sensor QoS); publishes ``/motion/state``
(MotionState, sensor QoS, one per frame) and ``/segment/events`` (SegmentEvent,
reliable): DYNAMIC_START / DYNAMIC_END of each dynamic block, STATIC_SAMPLE,
DYNAMIC_ABORT when a tracker dropout (NaN channels) interrupts a block, DYNAMIC_NOISE when a
block was the motion measures' noise (the hand neither moved nor changed shape: no static sample
follows), and
DYNAMIC_PAUSE when an open block's motion stops (the hint that lets dg_classifier
classify the block before its end is confirmed). The logic
is :class:`gesture_hri.online.segmentation.Segmenter`; parameters in
params/segmentation.yaml (fitted by `gesture-hri calibrate`). Malformed frames (wrong
size, NaN or out-of-range glove channels; NaN tracker channels are a dropout, not an
error), frames stamped out of order and messages that do not deserialize are dropped,
counted by cause and logged (throttled per cause).
"""
import math
import time

import numpy as np
from gesture_hri_msgs.msg import HandFrame, MotionState, SegmentEvent
from rclpy.node import Node

from gesture_hri.fusion import fused_frame_problem
from gesture_hri.online.segmentation import EVENT_NAMES, SegmentationParams, Segmenter
from gesture_hri.ros import qos, wire
from gesture_hri.ros.bad_input import DropLog, subscribe_checked
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import to_ns
from gesture_hri.stamp_gate import REJECTED, RESYNC, StampGate

DESCRIPTIONS = {
    "position_velocity": "cm/s; threshold of the tracker position speed",
    "position_acceleration": "cm/s^2; threshold of the tracker position acceleration",
    "glove_velocity": "raw/s; threshold of the glove speed (norm over the 22 sensors)",
    "glove_acceleration": "raw/s^2; threshold of the glove acceleration",
    "window": "frames (odd) of the centred Savitzky-Golay window; the motion of a frame is known window//2 later",
    "frame_rate_hz": "nominal frame rate used to express the measures per second (stamps are not used)",
    "min_dynamic_frames": "consecutive moving frames that open a dynamic block",
    "min_static_frames": "consecutive still frames that close it",
    "margin_frames": "still frames added to each side of a block",
    "static_sample_frames": "frames averaged into the static sample (1 = the paper's first static frame; yaw and "
                            "roll averaged as angles)",
    "max_invalid_frames": "consecutive frames without tracker data skipped before an open block is aborted",
    "pose_change_frames": "frames before the static sample whose glove it is compared with (its pose_change: a "
                          "new hand shape needs no end-pose dwell in the decision)",
    "noise_excursion_cm": "cm; a block is the motion measures' noise (DYNAMIC_NOISE, no static sample) when the "
                          "wrist moved less than this from its start and no glove sensor by noise_glove_change "
                          "(either 0.0: off)",
    "noise_glove_change": "raw; the glove change (largest range of one sensor over the block) below which a block "
                          "that also stayed within noise_excursion_cm is noise (either 0.0: off)",
}


class Segmentation(Node):
    def __init__(self):
        super().__init__("segmentation")
        defaults = SegmentationParams().as_dict()
        values = {name: declare(self, name, default, DESCRIPTIONS[name], read_only=True)
                  for name, default in defaults.items()}
        self.report_period = declare(self, "report_period", 10.0, "s between counter reports in the log")
        self.core = Segmenter(SegmentationParams.from_dict(values, "segmentation node parameters"))
        self.state_pub = self.create_publisher(MotionState, "motion/state", qos.SENSOR)
        self.state_wire = wire.Wire(MotionState)  # one per frame: sent serialized
        self.event_pub = self.create_publisher(SegmentEvent, "segment/events", qos.RELIABLE)
        self.event_wire = wire.Wire(SegmentEvent)  # on the path of every decision: sent serialized
        self.drops = DropLog(self.get_logger())
        self.stamps = StampGate()
        subscribe_checked(self, HandFrame, "hand/frame", self.on_frame, qos.SENSOR,
                          self.drops.malformed("frame_malformed", "hand frame"))
        self.create_timer(self.report_period, self.report)
        self._last_seq = None
        self.missed_frames = 0
        self._reported = None

    def on_frame(self, msg: HandFrame):
        if self._last_seq is not None and msg.seq > self._last_seq + 1:
            self.missed_frames += msg.seq - self._last_seq - 1
        self._last_seq = msg.seq
        stamp = to_ns(msg.header.stamp)
        frame = np.array(msg.channels, dtype=np.float64)  # a copy: the message's array is read-only
        problem = fused_frame_problem(frame)
        verdict = self.stamps.admit(stamp, time.time_ns()) if problem is None else None
        if problem is not None or verdict in REJECTED:
            self.drops.drop(problem or verdict, f"hand frame {msg.seq} stamped {stamp * 1e-9:.3f} s")
            return
        if verdict == RESYNC:
            self.drops.note(RESYNC, f"stamps resynchronised at hand frame {msg.seq} ({stamp * 1e-9:.3f} s) "
                            f"after {self.stamps.limits.resync_frames} frames out of order")
        if msg.tracker_stale:
            frame[:6] = np.nan  # no tracker data, whatever the message holds
        result = self.core.process(stamp, frame)
        measure = result.measure
        self.state_pub.publish(self.state_wire.pack(
            header=wire.header(result.stamp_ns if measure is not None else stamp, msg.header.frame_id),
            state=int(result.state), velocity_ratio=float(measure.velocity_ratio) if measure is not None else math.nan,
            acceleration_ratio=float(measure.acceleration_ratio) if measure is not None else math.nan,
            seq=int(msg.seq)))
        for event in result.events + ([result.pause] if result.pause is not None else []):
            self.event_pub.publish(self.event_wire.pack(
                header=wire.header(event.stamp_ns, msg.header.frame_id), event=int(event.event),
                segment_id=int(event.segment_id), start_stamp=wire.stamp(event.start_stamp_ns),
                length=int(event.length),
                frame=np.zeros(0) if event.frame is None else np.asarray(event.frame, dtype=np.float64),
                pose_change=float(event.pose_change)))
            if event.event == SegmentEvent.DYNAMIC_ABORT:
                self.get_logger().warning(
                    f"block {event.segment_id} aborted after {event.length} frames: no valid motion data "
                    f"(tracker stale or NaN); counters {self.counters()}")
            else:
                self.get_logger().debug(f"{EVENT_NAMES[event.event]} segment {event.segment_id}")

    def counters(self) -> dict:
        return {**self.core.counters, "missed_frames": self.missed_frames, **self.drops.counts}

    def report(self):
        counters = self.counters()
        if counters != self._reported:
            self.get_logger().info(f"segmentation counters: {counters}")
            self._reported = counters

    def close(self):
        self.get_logger().info(f"segmentation counters at exit: {self.counters()}")


main = node_entry(Segmentation)
