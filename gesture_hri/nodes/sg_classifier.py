"""SG classifier node: per-class scores of each static sample.

Subscribes ``/segment/events`` (SegmentEvent, reliable) and classifies every
STATIC_SAMPLE frame with the deployed static model (`load_deployed(models_dir)`);
publishes ``/gesture/static_scores`` (GestureScores, reliable), stamped like the
event (the frame that produced the sample). A short static window instead of a
single frame: the segmentation's ``static_sample_frames``.
"""
import numpy as np
from gesture_hri_msgs.msg import GestureScores, SegmentEvent
from rclpy.node import Node

from gesture_hri.recognition.deployed import load_deployed
from gesture_hri.ros import qos
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare


class SGClassifier(Node):
    def __init__(self):
        super().__init__("sg_classifier")
        models_dir = declare(self, "models_dir", "models", "directory written by `gesture-hri train`", read_only=True)
        self.models = load_deployed(models_dir)
        self.model_name = type(self.models.sg).__name__
        self.pub = self.create_publisher(GestureScores, "gesture/static_scores", qos.RELIABLE)
        self.create_subscription(SegmentEvent, "segment/events", self.on_event, qos.RELIABLE)
        self.classified = 0
        self.rejected = 0
        self.create_timer(declare(self, "report_period", 10.0, "s between counter reports in the log"), self.report)
        self._reported = None
        self.get_logger().info(f"static model {self.model_name} from {models_dir}")

    def on_event(self, msg: SegmentEvent):
        if msg.event != SegmentEvent.STATIC_SAMPLE:
            return
        frame = np.asarray(msg.frame, dtype=np.float64)
        if frame.shape != (28,) or not np.all(np.isfinite(frame)):
            self.rejected += 1
            self.get_logger().warning(f"static sample of segment {msg.segment_id} is not 28 finite values: skipped")
            return
        proba = self.models.classify_static(frame)
        out = GestureScores()
        out.header = msg.header
        out.kind = GestureScores.STATIC
        out.class_names = list(self.models.static_class_names)
        out.scores = [float(p) for p in proba]
        out.segment_id = msg.segment_id
        out.elapsed_frames = 1
        out.final = False
        out.model = self.model_name
        self.pub.publish(out)
        self.classified += 1

    def report(self):
        counters = (self.classified, self.rejected)
        if counters != self._reported:
            self.get_logger().info(f"static samples classified: {self.classified}, rejected: {self.rejected}")
            self._reported = counters

    def close(self):
        self.get_logger().info(f"static samples classified: {self.classified}, rejected: {self.rejected}")


main = node_entry(SGClassifier)
