"""SG classifier node: per-class scores of each static sample.

Subscribes ``/segment/events`` (SegmentEvent, reliable) and classifies every
STATIC_SAMPLE frame with the deployed static model (`load_deployed(models_dir)`);
publishes ``/gesture/static_scores`` (GestureScores, reliable), stamped like the
event (the frame that produced the sample). A short static window instead of a
single frame: the segmentation's ``static_sample_frames``. A static sample that is
not 28 finite values with glove readings in 0..255, one stamped before the previous
one, and a message that does not deserialize are dropped, counted by cause and
logged (throttled per cause). The samples' stamps are checked for order only:
their frames were checked against the clock by fusion and segmentation, and
samples seconds apart of a replay faster than real time run ahead of any clock
(gesture_hri/stamp_gate.py).
"""
import numpy as np
from gesture_hri_msgs.msg import GestureScores, SegmentEvent
from rclpy.node import Node

from gesture_hri.fusion import fused_frame_problem
from gesture_hri.recognition.deployed import STATIC_ROLES, load_deployed
from gesture_hri.ros import qos, wire
from gesture_hri.ros.bad_input import DropLog, subscribe_checked
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.time import to_ns
from gesture_hri.stamp_gate import REJECTED, RESYNC, StampGate


class SGClassifier(Node):
    def __init__(self):
        super().__init__("sg_classifier")
        models_dir = declare(self, "models_dir", "models", "directory written by `gesture-hri train`", read_only=True)
        self.models = load_deployed(models_dir, STATIC_ROLES)
        self.models.warm_up()
        self.model_name = type(self.models.sg).__name__
        self.pub = self.create_publisher(GestureScores, "gesture/static_scores", qos.RELIABLE)
        self.wire = wire.Wire(GestureScores)  # on the path of every static decision: sent serialized
        self.names = list(self.models.static_class_names)
        self.drops = DropLog(self.get_logger())
        self.stamps = StampGate()
        subscribe_checked(self, SegmentEvent, "segment/events", self.on_event, qos.RELIABLE,
                          self.drops.malformed("event_malformed", "segment event"))
        self.classified = 0
        self.create_timer(declare(self, "report_period", 10.0, "s between counter reports in the log"), self.report)
        self._reported = None
        self.get_logger().info(f"static model {self.model_name} from {models_dir}")

    def on_event(self, msg: SegmentEvent):
        if msg.event != SegmentEvent.STATIC_SAMPLE:
            return
        frame = np.asarray(msg.frame, dtype=np.float64)
        stamp = to_ns(msg.header.stamp)
        problem = fused_frame_problem(frame) or (None if np.all(np.isfinite(frame)) else "tracker_nan")
        verdict = self.stamps.admit(stamp) if problem is None else None
        if problem is not None or verdict in REJECTED:
            self.drops.drop(problem or verdict, f"static sample of segment {msg.segment_id} ({len(frame)} values, "
                            f"stamped {stamp * 1e-9:.3f} s)")
            return
        if verdict == RESYNC:
            self.drops.note(RESYNC, f"stamps resynchronised at the static sample of segment {msg.segment_id}")
        proba = self.models.classify_static(frame)
        self.pub.publish(self.wire.pack(
            header=wire.header(stamp, msg.header.frame_id), kind=GestureScores.STATIC, class_names=self.names,
            scores=np.asarray(proba, dtype=np.float32), segment_id=int(msg.segment_id), elapsed_frames=1,
            final=False, pause=False, model=self.model_name))
        self.classified += 1

    def counters(self) -> dict:
        return {"classified": self.classified, **self.drops.counts}

    def report(self):
        counters = self.counters()
        if counters != self._reported:
            self.get_logger().info(f"sg_classifier counters: {counters}")
            self._reported = counters

    def close(self):
        self.get_logger().info(f"sg_classifier counters at exit: {self.counters()}")


main = node_entry(SGClassifier)
