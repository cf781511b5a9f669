"""Glove driver: replays the data-glove stream (22 sensors, 100 Hz) and its ground truth.

Publishes ``/glove/raw`` (gesture_hri_msgs/GloveFrame, sensor-data QoS) and, when the
recording has one, ``/ground_truth`` (gesture_hri_msgs/GroundTruth, reliable).
"""
from gesture_hri_msgs.msg import GloveFrame, GroundTruth

from gesture_hri.ros import qos
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.replay_driver import ReplayDriver
from gesture_hri.ros.time import from_ns


class GloveDriver(ReplayDriver):
    def __init__(self):
        super().__init__("glove_driver")

    def setup_stream(self, recording):
        self.frame_id = declare(self, "frame_id", "glove", "frame_id of the glove frames")
        self.publish_truth = declare(self, "publish_ground_truth", True, "also publish /ground_truth")
        self.pub = self.create_publisher(GloveFrame, "glove/raw", qos.SENSOR)
        self.truth_pub = self.create_publisher(GroundTruth, "ground_truth", qos.RELIABLE)
        self.truth = recording.truth if self.publish_truth else []
        self.values = recording.glove.astype(float).tolist()

    def frames(self):
        rec = self.recording
        for i, stamp in enumerate(rec.glove_stamps_ns):
            yield int(stamp), i

    def publish_frame(self, stamp_ns, index):
        msg = GloveFrame()
        msg.header.stamp = from_ns(stamp_ns)
        msg.header.frame_id = self.frame_id
        msg.sensors = self.values[index]
        self.pub.publish(msg)
        if self.truth:
            t = self.truth[index]
            gt = GroundTruth()
            gt.header.stamp = msg.header.stamp
            gt.header.frame_id = self.frame_id
            gt.phase = int(t["phase"])
            gt.label = str(t["label"])
            gt.gesture_index = int(t["gesture_index"])
            gt.completion = float(t["completion"])
            gt.subject = str(t["subject"])
            self.truth_pub.publish(gt)


main = node_entry(GloveDriver)
