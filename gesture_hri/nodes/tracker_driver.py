"""Tracker driver: replays the wrist-tracker stream (position + orientation, 120 Hz).

Publishes ``/tracker/pose`` (geometry_msgs/PoseStamped, metres and a quaternion,
sensor-data QoS).
"""
from geometry_msgs.msg import PoseStamped

from gesture_hri.ros import qos, wire
from gesture_hri.ros.node_main import node_entry
from gesture_hri.ros.params import declare
from gesture_hri.ros.replay_driver import ReplayDriver
from gesture_hri.stream.conversions import tracker_to_pose


class TrackerDriver(ReplayDriver):
    def __init__(self):
        super().__init__("tracker_driver")

    def setup_stream(self, recording):
        self.frame_id = declare(self, "frame_id", "tracker_base", "frame_id of the tracker poses", read_only=True)
        self.pub = self.create_publisher(PoseStamped, "tracker/pose", qos.SENSOR)
        # Converted once for the whole stream (vectorised), not per message.
        positions, quaternions = tracker_to_pose(recording.tracker)
        self.poses = list(zip(positions.tolist(), quaternions.tolist()))
        self.wire = wire.Wire(PoseStamped)  # sent serialized

    def frames(self):
        for i, stamp in enumerate(self.recording.tracker_stamps_ns):
            yield int(stamp), i

    def publish_frame(self, stamp_ns, index):
        (x, y, z), (qx, qy, qz, qw) = self.poses[index]
        pose = wire.message("geometry_msgs/msg/Pose", position=wire.message("geometry_msgs/msg/Point", x=x, y=y, z=z),
                            orientation=wire.message("geometry_msgs/msg/Quaternion", x=qx, y=qy, z=qz, w=qw))
        self.pub.publish(self.wire.pack(header=wire.header(stamp_ns, self.frame_id), pose=pose))


main = node_entry(TrackerDriver)
