"""Tracker driver: replays the wrist-tracker stream (position + orientation, 120 Hz).

Publishes ``/tracker/pose`` (geometry_msgs/PoseStamped, metres and a quaternion,
sensor-data QoS).
"""
from geometry_msgs.msg import PoseStamped

from gesture_hri.ros import qos
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.replay_driver import ReplayDriver
from gesture_hri.ros.time import from_ns
from gesture_hri.stream.conversions import tracker_to_pose


class TrackerDriver(ReplayDriver):
    def __init__(self):
        super().__init__("tracker_driver")

    def setup_stream(self, recording):
        self.frame_id = declare(self, "frame_id", "tracker_base", "frame_id of the tracker poses")
        self.pub = self.create_publisher(PoseStamped, "tracker/pose", qos.SENSOR)
        # Converted once for the whole stream (vectorised), not per message.
        positions, quaternions = tracker_to_pose(recording.tracker)
        self.poses = list(zip(positions.tolist(), quaternions.tolist()))

    def frames(self):
        for i, stamp in enumerate(self.recording.tracker_stamps_ns):
            yield int(stamp), i

    def publish_frame(self, stamp_ns, index):
        position, quaternion = self.poses[index]
        msg = PoseStamped()
        msg.header.stamp = from_ns(stamp_ns)
        msg.header.frame_id = self.frame_id
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
        self.pub.publish(msg)


main = node_entry(TrackerDriver)
