"""Glove driver: replays the data-glove stream (22 sensors, 100 Hz) and its ground truth.

Publishes ``/glove/raw`` (gesture_hri_msgs/GloveFrame, sensor-data QoS) and, when the
recording has one, ``/ground_truth`` (gesture_hri_msgs/GroundTruth, reliable).
"""
import numpy as np
from gesture_hri_msgs.msg import GloveFrame, GroundTruth

from gesture_hri.ros import qos, wire
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.replay_driver import ReplayDriver


class GloveDriver(ReplayDriver):
    def __init__(self):
        super().__init__("glove_driver")

    def setup_stream(self, recording):
        self.frame_id = declare(self, "frame_id", "glove", "frame_id of the glove frames", read_only=True)
        self.publish_truth = declare(self, "publish_ground_truth", True, "also publish /ground_truth", read_only=True)
        self.pub = self.create_publisher(GloveFrame, "glove/raw", qos.SENSOR)
        self.truth_pub = self.create_publisher(GroundTruth, "ground_truth", qos.RELIABLE)
        self.truth = recording.truth if self.publish_truth else []
        self.values = recording.glove.astype(np.float64)
        self.glove_wire, self.truth_wire = wire.Wire(GloveFrame), wire.Wire(GroundTruth)  # sent serialized

    def frames(self):
        rec = self.recording
        for i, stamp in enumerate(rec.glove_stamps_ns):
            yield int(stamp), i

    def publish_frame(self, stamp_ns, index):
        header = wire.header(stamp_ns, self.frame_id)
        self.pub.publish(self.glove_wire.pack(header=header, sensors=self.values[index]))
        if self.truth:
            t = self.truth[index]
            self.truth_pub.publish(self.truth_wire.pack(
                header=header, phase=int(t["phase"]), label=str(t["label"]), gesture_index=int(t["gesture_index"]),
                completion=float(t["completion"]), subject=str(t["subject"])))


main = node_entry(GloveDriver)
