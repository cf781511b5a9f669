"""The per-frame topics' codec (gesture_hri.ros.wire) against rclpy's serializer: same messages both ways.

(Byte for byte only up to the alignment padding: rclpy leaves padding bytes uninitialised.)"""
import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from gesture_hri_msgs.msg import (GestureDecision, GestureScores, GloveFrame, GroundTruth, HandFrame, MotionState,
                                  SegmentEvent)
from rclpy.serialization import deserialize_message, serialize_message

from gesture_hri.ros import wire
from gesture_hri.ros.time import from_ns, to_ns

rng = np.random.default_rng(3)
STAMP = 1_797_000_123_456_789


def rclpy_and_wire(msg_type, frame_id):
    """The same message built for rclpy and for the codec."""
    w = wire.Wire(msg_type)
    header = wire.header(STAMP, frame_id)
    if msg_type is HandFrame:
        values = rng.normal(size=28)
        ours = w.new(header=header, channels=values, tracker_stamp=wire.stamp(STAMP - 3_000_000),
                     tracker_offset=0.003, tracker_stale=True, seq=4_000_000_000)
        theirs = HandFrame(channels=values.tolist(), tracker_stamp=from_ns(STAMP - 3_000_000), tracker_offset=0.003,
                           tracker_stale=True, seq=4_000_000_000)
    elif msg_type is GloveFrame:
        values = rng.uniform(0, 255, 22)
        ours, theirs = w.new(header=header, sensors=values), GloveFrame(sensors=values.tolist())
    elif msg_type is GroundTruth:
        fields = dict(phase=2, label="DG10", gesture_index=-1, completion=0.25, subject="synthetic-7")
        ours, theirs = w.new(header=header, **fields), GroundTruth(**fields)
    elif msg_type is MotionState:
        fields = dict(state=1, velocity_ratio=0.125, acceleration_ratio=2.5, seq=17)
        ours, theirs = w.new(header=header, **fields), MotionState(**fields)
    elif msg_type is GestureScores:
        names = ["DG1", "DG2", "NG"][: 1 + len(frame_id) % 3]
        scores = rng.uniform(0, 1, len(names)).astype(np.float32)
        fields = dict(kind=1, segment_id=9, elapsed_frames=33, final=len(frame_id) % 2 == 0,
                      pause=len(frame_id) % 2 == 1, model="SequenceNetClassifier")
        ours = w.new(header=header, class_names=names, scores=scores, **fields)
        theirs = GestureScores(class_names=names, scores=scores.tolist(), **fields)
    elif msg_type is SegmentEvent:  # a static sample carries its frame, the other events none
        values = rng.normal(size=28 if len(frame_id) % 2 == 0 else 0)
        fields = dict(event=2 if len(values) else 1, segment_id=12, length=87, pose_change=3.5)
        ours = w.new(header=header, start_stamp=wire.stamp(STAMP - 900_000_000), frame=values, **fields)
        theirs = SegmentEvent(start_stamp=from_ns(STAMP - 900_000_000), frame=values.tolist(), **fields)
    elif msg_type is GestureDecision:
        fields = dict(kind=1, label="DG4" + "x" * (len(frame_id) % 3), score=0.875, segment_id=3, early=True,
                      elapsed_frames=41)
        ours = w.new(header=header, decided_at=wire.stamp(STAMP + 2_500_000), **fields)
        theirs = GestureDecision(decided_at=from_ns(STAMP + 2_500_000), **fields)
    else:
        p, q = rng.normal(size=3), rng.normal(size=4)
        pose = wire.message("geometry_msgs/msg/Pose",
                            position=wire.message("geometry_msgs/msg/Point", x=p[0], y=p[1], z=p[2]),
                            orientation=wire.message("geometry_msgs/msg/Quaternion", x=q[0], y=q[1], z=q[2], w=q[3]))
        ours = w.new(header=header, pose=pose)
        theirs = PoseStamped()
        theirs.pose.position.x, theirs.pose.position.y, theirs.pose.position.z = (float(v) for v in p)
        o = theirs.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
    theirs.header.stamp = from_ns(STAMP)
    theirs.header.frame_id = frame_id
    return w, ours, theirs


TYPES = [HandFrame, GloveFrame, GroundTruth, MotionState, GestureScores, SegmentEvent, GestureDecision, PoseStamped]


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.__name__)
@pytest.mark.parametrize("frame_id", ["", "hand", "glove_left", "tracker_base"])  # string lengths move the alignment
def test_encoded_bytes_are_rclpys_message(msg_type, frame_id):
    w, ours, theirs = rclpy_and_wire(msg_type, frame_id)
    data = w.encode(ours)
    assert len(data) == len(serialize_message(theirs))
    assert deserialize_message(data, msg_type) == theirs


@pytest.mark.parametrize("msg_type", TYPES, ids=lambda t: t.__name__)
def test_decoded_fields_are_rclpys(msg_type):
    w, _, theirs = rclpy_and_wire(msg_type, "hand")
    data = serialize_message(theirs)
    ours, again = w.decode(data), deserialize_message(data, msg_type)
    assert to_ns(ours.header.stamp) == STAMP and ours.header.frame_id == "hand"
    for name in msg_type.get_fields_and_field_types():
        if name in ("header", "pose", "tracker_stamp", "start_stamp", "decided_at"):
            continue
        np.testing.assert_array_equal(np.asarray(getattr(ours, name)), np.asarray(getattr(again, name)), name)
    assert deserialize_message(w.encode(ours), msg_type) == theirs


def test_nan_survives_the_round_trip():
    w = wire.Wire(MotionState)
    data = w.encode(w.new(header=wire.header(STAMP, "hand"), state=0, velocity_ratio=float("nan"),
                          acceleration_ratio=1.0, seq=1))
    assert np.isnan(deserialize_message(data, MotionState).velocity_ratio) and np.isnan(w.decode(data).velocity_ratio)


@pytest.mark.parametrize("cut", [1, 8, 40])
def test_truncated_bytes_are_a_malformed_message(cut):
    w, _, theirs = rclpy_and_wire(HandFrame, "hand")
    with pytest.raises(wire.MalformedMessage):
        w.decode(serialize_message(theirs)[:-cut])


def test_decoded_arrays_are_read_only_views():
    w, _, theirs = rclpy_and_wire(HandFrame, "hand")
    channels = w.decode(serialize_message(theirs)).channels
    with pytest.raises(ValueError):
        channels[0] = 1.0


def test_trailing_bytes_are_ignored_as_rclpy_does():
    w = wire.Wire(SegmentEvent)
    data = serialize_message(SegmentEvent())  # an empty frame_id and an empty array: rclpy pads 4 bytes more
    assert w.decode(data).event == 0
    assert w.decode(data + bytes(16)).event == deserialize_message(data + bytes(16), SegmentEvent).event == 0
    with pytest.raises(wire.MalformedMessage):
        w.decode(b"\x07\x00" + data[2:])  # not a CDR encapsulation


@pytest.mark.parametrize("type_name", ["gesture_hri_msgs/msg/" + n for n in (
    "GloveFrame", "HandFrame", "SegmentEvent", "GestureScores", "MotionState", "GroundTruth", "GestureDecision",
    "ServoStatus", "TaskState")] + ["geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TwistStamped",
                                    "std_msgs/msg/Bool", "std_msgs/msg/String", "sensor_msgs/msg/JointState"])
def test_every_type_the_nodes_take_decodes_rclpys_messages(type_name):
    """The types of every subscribe_checked subscription: rclpy's default message (empty strings and arrays, the
    alignment corner cases) decodes, and encodes back to a message rclpy reads as the same."""
    import importlib

    package, _, name = type_name.split("/")
    msg_type = getattr(importlib.import_module(f"{package}.msg"), name)
    w = wire.Wire(msg_type)
    data = serialize_message(msg_type())
    assert deserialize_message(w.encode(w.decode(data)), msg_type) == msg_type()
