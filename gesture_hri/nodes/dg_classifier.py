"""DG classifier node: online scores of open dynamic blocks, and a full-gesture classification at their end.

Subscribes ``/hand/frame`` (HandFrame, sensor QoS) and ``/segment/events``
(reliable). Recent frames wait in a ring buffer: on DYNAMIC_START the online model
steps from the block's first frame (``start_stamp``), then one incremental step
per new frame; each step publishes ``/gesture/dynamic_scores`` (GestureScores,
reliable) stamped with that frame, with the elapsed frame count. On DYNAMIC_END
the block's frames are classified by the full-gesture (CI) model, its scores the
mean over the crops that leave out the first ``full_lead_crops`` frames of the block
(with ``full_motion_crop``: of its fast movement, `gesture_hri.online.motion_span`),
fused with the online model's (final=true, stamped like the event; a block that moved
less than ``min_excursion_cm`` gets a final with no scores and no model name, so the
decision node knows its outcome at once); on DYNAMIC_PAUSE (the block's motion stopped)
the block as it would end there is classified and published (pause=true, stamped like
the event: the decision may take them there), and its DYNAMIC_END with that length
publishes those scores at once (the same numbers); on DYNAMIC_ABORT or DYNAMIC_NOISE the block is dropped. Logic:
:class:`gesture_hri.online.dynamic_block.DynamicBlockClassifier`. Bad frames (wrong
size, NaN glove, stamps out of order or in the future), events of unknown kind and messages that do
not deserialize are dropped, counted by cause and logged (throttled per cause).
"""
import sys
import time

import numpy as np
from gesture_hri_msgs.msg import GestureScores, HandFrame, SegmentEvent
from rclpy.node import Node

from gesture_hri.online.dynamic_block import (BUFFER_FRAMES, LEAD_CROPS, MIN_EXCURSION_CM, MOTION_CROP,
                                              ONLINE_WEIGHT, BlockScores, DynamicBlockClassifier)
from gesture_hri.recognition.deployed import DYNAMIC_ROLES, LEAD_CROP_MIN_FRAMES, load_deployed
from gesture_hri.recognition.full_models import full_model_mismatch
from gesture_hri.ros import qos, wire
from gesture_hri.ros.bad_input import DropLog, subscribe_checked
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import to_ns


class DGClassifier(Node):
    def __init__(self):
        super().__init__("dg_classifier")
        models_dir = declare(self, "models_dir", "models", "directory written by `gesture-hri train`", read_only=True)
        buffer_frames = declare(self, "buffer_frames", BUFFER_FRAMES, "frames kept to step a block from its first frame",
                                read_only=True)
        excursion = declare(self, "min_excursion_cm", MIN_EXCURSION_CM,
                            "cm the hand must move from a block's start before it is scored (rejects transitions)",
                            read_only=True, range_=(0.0, 100.0))
        online_weight = declare(self, "final_online_weight", ONLINE_WEIGHT,
                                "weight of the online model's scores in a block's final scores (weighted geometric "
                                "mean with the full-gesture model's; 0: the full-gesture model alone)",
                                read_only=True, range_=(0.0, 1.0))
        lead_crops = declare(self, "full_lead_crops", list(LEAD_CROPS),
                             "frames left out of a block's start, one crop each: the full-gesture scores are the mean "
                             f"over the crops (those that keep >= {LEAD_CROP_MIN_FRAMES} frames)", read_only=True)
        motion_crop = declare(self, "full_motion_crop", MOTION_CROP,
                              "the full-gesture model scores the block's fast movement only (from the wrist speed's "
                              "rise to its fall), without the slow lead-in to the gesture's start; the lead crops "
                              "apply within it", read_only=True)
        threads = declare(self, "torch_threads", 1,
                          "intra-op threads of the DG networks (torch), for the whole process: on these small "
                          "networks a second thread doubles the CPU for the same time, and the graph needs the cores",
                          read_only=True, range_=(1, 256))
        self.models = load_deployed(models_dir, DYNAMIC_ROLES)
        if "torch" in sys.modules:  # the models are torch networks (an sklearn-only model set never imports it)
            sys.modules["torch"].set_num_threads(threads)
        self.online_name = type(self.models.dg_online).__name__
        self.full_name = type(self.models.dg_full).__name__
        self.names = list(self.models.dynamic_class_names)
        self.core = DynamicBlockClassifier(self.models, buffer_frames, excursion, online_weight, lead_crops,
                                           motion_crop)
        self.models.warm_up(self.core.lead_crops)  # the first block must not pay the networks' set-up
        self.pub = self.create_publisher(GestureScores, "gesture/dynamic_scores", qos.RELIABLE)
        self.wire = wire.Wire(GestureScores)  # one per frame inside a block: sent serialized
        self.drops = DropLog(self.get_logger())
        subscribe_checked(self, HandFrame, "hand/frame", self.on_frame, qos.SENSOR,
                          self.drops.malformed("frame_malformed", "hand frame"))
        subscribe_checked(self, SegmentEvent, "segment/events", self.on_event, qos.RELIABLE,
                          self.drops.malformed("event_malformed", "segment event"))
        self.create_timer(declare(self, "report_period", 10.0, "s between counter reports in the log"), self.report)
        self._reported = None
        self.get_logger().info(f"online model {self.online_name}, full model {self.full_name} from {models_dir}")
        mismatch = full_model_mismatch(self.models.dg_full)
        if mismatch is not None:
            self.get_logger().warning(
                f"the full-gesture model in {models_dir} is not the kind the shipped final_online_weight and "
                f"tau_dynamic were chosen for: {mismatch}; retrain (gesture-hri train) or set them for it "
                f"(0.5 / 0.5 for the ANN + LR of before 2026-12-24: docs/recognition.md, \"Extra trees for dg_full\")")

    def on_frame(self, msg: HandFrame):
        frame = np.array(msg.channels, dtype=np.float64)  # a copy: the message's array is read-only
        if msg.tracker_stale:
            frame[:6] = np.nan
        scores = self.core.add_frame(to_ns(msg.header.stamp), frame, time.time_ns())
        if self.core.last_drop is not None:
            stamp_s = to_ns(msg.header.stamp) * 1e-9
            self.drops.warn(self.core.last_drop, lambda: f"dropped hand frame {msg.seq} stamped {stamp_s:.3f} s; "
                                                         f"counters {self.counters()}")
        if scores is not None:
            self.publish(scores, scores.stamp_ns, self.online_name)

    def on_event(self, msg: SegmentEvent):
        if msg.event == SegmentEvent.DYNAMIC_START:
            scores = self.core.start(msg.segment_id, to_ns(msg.start_stamp))
            if scores is not None:
                self.publish(scores, scores.stamp_ns, self.online_name)
        elif msg.event == SegmentEvent.DYNAMIC_END:
            scores = self.core.end(msg.segment_id, msg.length)
            if scores is None:  # announce the block's end unscored, so the decision need not wait for it
                scores = BlockScores(int(msg.segment_id), to_ns(msg.header.stamp), np.zeros(0), int(msg.length), True)
            self.publish(scores, to_ns(msg.header.stamp), self.full_name)
        elif msg.event == SegmentEvent.DYNAMIC_PAUSE:
            scores = self.core.pause(msg.segment_id, msg.length)  # the end's scores are then ready too
            if scores is not None:  # the decision may take them at the pause
                self.publish(scores, to_ns(msg.header.stamp), self.full_name)
        elif msg.event == SegmentEvent.DYNAMIC_ABORT:
            self.core.abort(msg.segment_id)
            self.get_logger().info(f"block {msg.segment_id} aborted: not classified")
        elif msg.event == SegmentEvent.DYNAMIC_NOISE:
            self.core.abort(msg.segment_id)
            self.get_logger().debug(f"block {msg.segment_id} was the motion measures' noise: not classified")
        elif msg.event != SegmentEvent.STATIC_SAMPLE:
            self.drops.drop("unknown_event", f"segment event of unknown kind {msg.event} (segment {msg.segment_id})")

    def publish(self, scores, stamp_ns: int, model: str):
        self.pub.publish(self.wire.pack(
            header=wire.header(stamp_ns, "hand"), kind=GestureScores.DYNAMIC, class_names=self.names,
            scores=np.asarray(scores.proba, dtype=np.float32), segment_id=int(scores.segment_id),
            elapsed_frames=int(scores.elapsed_frames), final=bool(scores.final), pause=bool(scores.pause),
            model=model if len(scores.proba) else ""))

    def counters(self) -> dict:
        return {**self.core.counters, **self.drops.counts}

    def report(self):
        counters = self.counters()
        if counters != self._reported:
            self.get_logger().info(f"dg_classifier counters: {counters}")
            self._reported = counters

    def close(self):
        self.get_logger().info(f"dg_classifier counters at exit: {self.counters()}")


main = node_entry(DGClassifier)
