"""A composed stream as a rosbag2 MCAP bag, and back.

Topics (see :mod:`gesture_hri.stream.topics`): ``/glove/raw`` GloveFrame,
``/tracker/pose`` PoseStamped (metres, quaternion, frame ``tracker_base``) and
``/ground_truth`` GroundTruth, one per glove frame. Header stamps are the sensor
times, and so are the bag timestamps. The gesture events travel in the bag's
``custom_data`` (metadata.yaml) as JSON.
"""
import json
from dataclasses import asdict

import numpy as np

from gesture_hri import channels
from gesture_hri.stream.bag import BagError, BagWriter, bag_info, read_messages
from gesture_hri.stream.compose import ComposedStream, FrameTruth, GestureEvent
from gesture_hri.stream.conversions import ns_to_stamp, pose_to_tracker, stamp_to_ns, tracker_to_pose, wrap_degrees
from gesture_hri.stream.topics import (
    GLOVE_FRAME_ID, GLOVE_TOPIC, GROUND_TRUTH_TOPIC, STREAM_TOPICS, TRACKER_FRAME_ID, TRACKER_TOPIC,
)
from gesture_hri.stream.typestore import make_typestore

CUSTOM_NAME = "gesture_hri.stream_name"
CUSTOM_EVENTS = "gesture_hri.events"
CUSTOM_DYNAMIC_SOURCE = "gesture_hri.dynamic_source"


def write_stream_bag(stream: ComposedStream, path, *, overwrite: bool = False) -> dict[str, int]:
    """Write ``stream`` as a bag at ``path``; returns the message count per topic."""
    types = make_typestore().types
    Time, Header = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
    Pose, Point, Quaternion = (types[f"geometry_msgs/msg/{n}"] for n in ("Pose", "Point", "Quaternion"))
    PoseStamped = types["geometry_msgs/msg/PoseStamped"]
    GloveFrame, GroundTruth = types["gesture_hri_msgs/msg/GloveFrame"], types["gesture_hri_msgs/msg/GroundTruth"]

    def header(stamp_ns, frame_id):
        sec, nanosec = ns_to_stamp(stamp_ns)
        return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)

    def glove_messages():
        for stamp, sensors in zip(stream.glove_stamps, stream.glove):
            yield int(stamp), GLOVE_TOPIC, GloveFrame(
                header=header(stamp, GLOVE_FRAME_ID), sensors=np.asarray(sensors, dtype=np.float64))

    def tracker_messages():
        positions, quaternions = tracker_to_pose(stream.tracker)
        for stamp, p, q in zip(stream.tracker_stamps, positions, quaternions):
            pose = Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                        orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
            yield int(stamp), TRACKER_TOPIC, PoseStamped(header=header(stamp, TRACKER_FRAME_ID), pose=pose)

    def truth_messages():
        t = stream.truth
        for k, stamp in enumerate(stream.glove_stamps):
            yield int(stamp), GROUND_TRUTH_TOPIC, GroundTruth(
                header=header(stamp, GLOVE_FRAME_ID), phase=int(t.phase[k]), label=str(t.label[k]),
                gesture_index=int(t.gesture_index[k]), completion=float(t.completion[k]), subject=str(t.subject[k]))

    with BagWriter(path, overwrite=overwrite) as bag:
        for topic, msgtype in STREAM_TOPICS.items():
            bag.add_topic(topic, msgtype)
        merged = sorted(
            [*glove_messages(), *tracker_messages(), *truth_messages()], key=lambda m: m[0])
        for stamp, topic, message in merged:
            bag.write(topic, stamp, message)
        bag.set_custom_data(CUSTOM_NAME, stream.name)
        bag.set_custom_data(CUSTOM_DYNAMIC_SOURCE, stream.dynamic_source)
        bag.set_custom_data(CUSTOM_EVENTS, json.dumps([asdict(e) for e in stream.events]))
        return bag.message_counts


def read_stream_bag(path, require_truth: bool = False) -> ComposedStream:
    """Read a bag holding ``/glove/raw`` and ``/tracker/pose`` (``/ground_truth`` optional, or
    ``require_truth``: a BagError without it) into arrays.

    Stamps are the messages' header stamps. Without ground truth in the bag the
    truth arrays are empty-labelled IDLE; events come from ``custom_data`` when
    the bag was written by :func:`write_stream_bag`.
    """
    info = bag_info(path)
    if require_truth and GROUND_TRUTH_TOPIC not in info["topics"]:
        raise BagError(f"{path}: no {GROUND_TRUTH_TOPIC} in the bag: a recording, not a stream with ground truth "
                       f"(gesture-hri compose)")
    missing = [t for t in (GLOVE_TOPIC, TRACKER_TOPIC) if t not in info["topics"]]
    if missing:
        raise BagError(f"{path}: no {', '.join(missing)} topic in bag (has {sorted(info['topics'])})")
    for topic, msgtype in STREAM_TOPICS.items():
        found = info["topics"].get(topic, {}).get("type", msgtype)
        if found != msgtype:
            raise BagError(f"{path}: topic {topic} has type {found}, expected {msgtype}")
    has_truth = GROUND_TRUTH_TOPIC in info["topics"]
    topics = [GLOVE_TOPIC, TRACKER_TOPIC] + ([GROUND_TRUTH_TOPIC] if has_truth else [])
    glove_stamps, glove, tracker_stamps, tracker, truth = [], [], [], [], {}
    yaw = None
    for m in read_messages(path, topics):
        msg = m.message
        stamp = stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        if m.topic == GLOVE_TOPIC:
            glove_stamps.append(stamp)
            glove.append(np.asarray(msg.sensors, dtype=float))
        elif m.topic == TRACKER_TOPIC:
            p, o = msg.pose.position, msg.pose.orientation
            values = pose_to_tracker((p.x, p.y, p.z), (o.x, o.y, o.z, o.w), yaw_reference=yaw)
            yaw = values[3]
            tracker_stamps.append(stamp)
            tracker.append(values)
        else:
            truth[stamp] = (msg.phase, msg.label, msg.gesture_index, msg.completion, msg.subject)
    tracker = np.array(tracker).reshape(-1, 6)
    tracker[:, [3, 5]] = wrap_degrees(tracker[:, [3, 5]])
    rows = [truth.get(s, (0, "", -1, 0.0, "")) for s in glove_stamps]
    frame_truth = FrameTruth(
        phase=np.array([r[0] for r in rows], dtype=np.uint8),
        label=np.array([r[1] for r in rows], dtype=object),
        gesture_index=np.array([r[2] for r in rows], dtype=np.int32),
        completion=np.array([r[3] for r in rows], dtype=np.float32),
        subject=np.array([r[4] for r in rows], dtype=object),
    )
    custom = info["custom_data"]
    events = [GestureEvent(**e) for e in json.loads(custom.get(CUSTOM_EVENTS, "[]"))]
    return ComposedStream(
        name=custom.get(CUSTOM_NAME, str(path)),
        glove_stamps=np.array(glove_stamps, dtype=np.int64),
        glove=np.array(glove).reshape(-1, channels.N_GLOVE),
        tracker_stamps=np.array(tracker_stamps, dtype=np.int64),
        tracker=tracker,
        truth=frame_truth,
        events=events,
        dynamic_source=custom.get(CUSTOM_DYNAMIC_SOURCE, ""),
    )
