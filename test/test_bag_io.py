"""rosbag2 MCAP bag I/O with rosbags: round trips of every message type, metadata, corrupt bags."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from gesture_hri.stream.bag import BagError, BagWriter, bag_info, open_writer, read_messages
from gesture_hri.stream.typestore import custom_msgtypes, make_typestore, msg_definition_dir

TS = make_typestore()
T = TS.types


def header(sec=1_700_000_000, nanosec=123_456_789, frame_id="glove"):
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
                                    frame_id=frame_id)


def time_(sec, nanosec):
    return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def sample_messages(k: int) -> dict:
    """One message of every custom type plus the standard ones we use, with non-default fields."""
    rng = np.random.default_rng(k)
    M = {name.split("/")[-1]: T[name] for name in custom_msgtypes()}
    g = "geometry_msgs/msg/"
    return {
        "gesture_hri_msgs/msg/GestureDecision": M["GestureDecision"](
            header=header(nanosec=k), kind=1, label=f"DG{k % 10 + 1}", score=np.float32(0.75), segment_id=k,
            early=bool(k % 2), elapsed_frames=40 + k, decided_at=time_(1_700_000_001, k)),
        "gesture_hri_msgs/msg/GestureScores": M["GestureScores"](
            header=header(nanosec=k), kind=0, class_names=[f"SG{i}" for i in range(1, 25)],
            scores=rng.dirichlet(np.ones(24)).astype(np.float32), segment_id=k, elapsed_frames=1, final=bool(k % 2),
            pause=not k % 2, model="mlp"),
        "gesture_hri_msgs/msg/GloveFrame": M["GloveFrame"](
            header=header(nanosec=k), sensors=rng.integers(0, 256, 22).astype(np.float64)),
        "gesture_hri_msgs/msg/GroundTruth": M["GroundTruth"](
            header=header(nanosec=k), phase=2, label="DG3", gesture_index=k, completion=np.float32(0.5),
            subject="3"),
        "gesture_hri_msgs/msg/HandFrame": M["HandFrame"](
            header=header(nanosec=k), channels=np.r_[np.full(6, np.nan), rng.normal(size=22)],
            tracker_stamp=time_(1_700_000_000, 5_000 + k), tracker_offset=0.0021, tracker_stale=True, seq=k),
        "gesture_hri_msgs/msg/MotionState": M["MotionState"](
            header=header(nanosec=k), state=1, velocity_ratio=1.5, acceleration_ratio=0.25, seq=k),
        "gesture_hri_msgs/msg/SegmentEvent": M["SegmentEvent"](
            header=header(nanosec=k), event=2, segment_id=k, start_stamp=time_(1_699_999_999, 999_999_999),
            length=57, frame=rng.normal(size=28), pose_change=np.float32(12.5)),
        "gesture_hri_msgs/msg/ServoStatus": M["ServoStatus"](
            header=header(nanosec=k), code=5, message="halt: workspace"),
        "gesture_hri_msgs/msg/TaskState": M["TaskState"](
            header=header(nanosec=k), mode="AWAIT_CONFIRM", last_gesture="SG5", last_command="save",
            pending="goto home", saved_targets=["home", "bin ü"], robot_halt="CONTACT_STOP: contact force 35 N"),
        g + "PoseStamped": T[g + "PoseStamped"](
            header=header(nanosec=k, frame_id="tracker_base"),
            pose=T[g + "Pose"](position=T[g + "Point"](x=0.9, y=-0.1, z=0.1 * k),
                               orientation=T[g + "Quaternion"](x=0.0, y=0.0, z=np.sin(0.2), w=np.cos(0.2)))),
        g + "TwistStamped": T[g + "TwistStamped"](
            header=header(nanosec=k, frame_id="iiwa_link_0"),
            twist=T[g + "Twist"](linear=T[g + "Vector3"](x=0.05, y=0.0, z=-0.01 * k),
                                 angular=T[g + "Vector3"](x=0.0, y=0.1, z=0.0))),
        "sensor_msgs/msg/JointState": T["sensor_msgs/msg/JointState"](
            header=header(nanosec=k, frame_id=""), name=[f"iiwa_joint_{i}" for i in range(1, 8)],
            position=rng.normal(size=7), velocity=rng.normal(size=7), effort=np.zeros(0)),
    }


def assert_same(a, b, path="msg"):
    """Field-by-field equality of rosbags messages (numpy arrays compared exactly, NaN == NaN)."""
    if hasattr(a, "__dataclass_fields__"):
        assert type(a).__name__ == type(b).__name__, path
        for name in a.__dataclass_fields__:
            assert_same(getattr(a, name), getattr(b, name), f"{path}.{name}")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=path)
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    else:
        assert a == b or (a != a and b != b), f"{path}: {a!r} != {b!r}"


def topic_of(msgtype: str) -> str:
    return "/" + msgtype.split("/")[-1].lower()


def test_typestore_registers_every_custom_message():
    names = {p.stem for p in msg_definition_dir().glob("*.msg")}
    assert len(names) >= 9
    assert {t.split("/")[-1] for t in custom_msgtypes()} == names
    assert all(t in TS.types for t in custom_msgtypes())


def test_custom_type_hashes_match_the_ros_build():
    share = Path(sys.prefix) / "share" / "gesture_hri_msgs" / "msg"
    checked = 0
    for msgtype in custom_msgtypes():
        path = share / f"{msgtype.split('/')[-1]}.json"
        if not path.is_file():
            continue
        own = [h["hash_string"] for h in json.loads(path.read_text())["type_hashes"] if h["type_name"] == msgtype]
        assert TS.hash_rihs01(msgtype) == own[0], msgtype
        checked += 1
    if not checked:
        pytest.skip("gesture_hri_msgs not built into this environment")


def test_round_trip_every_type(tmp_path):
    bag_path = tmp_path / "bag"
    written = {}
    with BagWriter(bag_path) as bag:
        for msgtype in sample_messages(0):
            bag.add_topic(topic_of(msgtype), msgtype)
        for k in range(3):
            for msgtype, msg in sample_messages(k).items():
                stamp = 1_700_000_000 * 10**9 + k * 10_000_000
                bag.write(topic_of(msgtype), stamp, msg)
                written[(topic_of(msgtype), stamp)] = msg
    read = list(read_messages(bag_path))
    assert len(read) == len(written) == 3 * 12
    assert [m.timestamp for m in read] == sorted(m.timestamp for m in read)
    for m in read:
        assert m.msgtype == m.message.__msgtype__
        assert_same(written[(m.topic, m.timestamp)], m.message)
        assert TS.deserialize_cdr(m.data, m.msgtype) is not None


def test_metadata_and_bag_info(tmp_path):
    bag_path = tmp_path / "bag"
    msgs = sample_messages(0)
    with open_writer(bag_path, {"/glove/raw": "gesture_hri_msgs/msg/GloveFrame",
                                "/tracker/pose": "geometry_msgs/msg/PoseStamped"}) as bag:
        for k in range(10):
            bag.write("/glove/raw", 10**18 + k * 10_000_000, msgs["gesture_hri_msgs/msg/GloveFrame"])
        for k in range(12):
            bag.write("/tracker/pose", 10**18 + k * 8_333_333, msgs["geometry_msgs/msg/PoseStamped"])
        bag.set_custom_data("scenario", "short")
    meta = yaml.safe_load((bag_path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap"
    assert meta["version"] == 9
    assert [p for p in meta["relative_file_paths"] if (bag_path / p).is_file() and p.endswith(".mcap")]
    info = bag_info(bag_path)
    assert info["storage"] == "mcap"
    assert info["message_count"] == 22
    assert info["topics"] == {"/glove/raw": {"type": "gesture_hri_msgs/msg/GloveFrame", "count": 10},
                              "/tracker/pose": {"type": "geometry_msgs/msg/PoseStamped", "count": 12}}
    assert info["start_ns"] == 10**18
    assert info["end_ns"] == 10**18 + 11 * 8_333_333
    assert info["duration_s"] == pytest.approx(11 * 8_333_333 / 1e9)
    assert info["custom_data"] == {"scenario": "short", "gesture_hri.writer": "gesture_hri"}
    assert info["recovered"] is None
    assert len(list(read_messages(bag_path, topics=["/tracker/pose"]))) == 12


def test_raw_cdr_bytes_are_written_as_is(tmp_path):
    msg = sample_messages(1)["gesture_hri_msgs/msg/HandFrame"]
    data = TS.serialize_cdr(msg, "gesture_hri_msgs/msg/HandFrame")
    with open_writer(tmp_path / "bag", {"/hand": "gesture_hri_msgs/msg/HandFrame"}) as bag:
        bag.write("/hand", 5, memoryview(data))
        bag.write("/hand", 6, bytes(data))
    read = list(read_messages(tmp_path / "bag", deserialize=False))
    assert [m.data for m in read] == [bytes(data), bytes(data)]
    assert read[0].message is None


def test_writer_rejects_misuse(tmp_path):
    msgs = sample_messages(0)
    with BagWriter(tmp_path / "bag") as bag:
        with pytest.raises(BagError, match="not added"):
            bag.write("/glove/raw", 1, msgs["gesture_hri_msgs/msg/GloveFrame"])
        with pytest.raises(BagError, match="unknown message type"):
            bag.add_topic("/x", "nope_msgs/msg/Nope")
        bag.add_topic("/glove/raw", "gesture_hri_msgs/msg/GloveFrame")
        with pytest.raises(BagError, match="already added"):
            bag.add_topic("/glove/raw", "geometry_msgs/msg/PoseStamped")
        with pytest.raises(BagError, match="has type gesture_hri_msgs/msg/GloveFrame"):
            bag.write("/glove/raw", 1, msgs["geometry_msgs/msg/PoseStamped"])
    with pytest.raises(BagError, match="exists already"):
        BagWriter(tmp_path / "bag")
    BagWriter(tmp_path / "bag", overwrite=True).open().close()
    assert bag_info(tmp_path / "bag")["message_count"] == 0
    (tmp_path / "notabag").mkdir()
    (tmp_path / "notabag" / "precious.txt").write_text("keep")
    with pytest.raises(BagError, match=r"notabag: exists and is not a rosbag2 bag written by gesture_hri "
                                        r"\(holds precious.txt\)"):
        BagWriter(tmp_path / "notabag", overwrite=True)
    assert (tmp_path / "notabag" / "precious.txt").exists()
    with pytest.raises(BagError, match="no topic /nope"):
        list(read_messages(tmp_path / "bag", topics=["/nope"]))


def test_two_writers_of_one_bag_never_mix_the_last_to_finish_wins_whole(tmp_path):
    path = tmp_path / "bag"
    msg = sample_messages(0)["gesture_hri_msgs/msg/GloveFrame"]
    with open_writer(path, {"/glove/raw": "gesture_hri_msgs/msg/GloveFrame"}) as old:
        old.write("/glove/raw", 1, msg)
    a = open_writer(path, {"/glove/raw": "gesture_hri_msgs/msg/GloveFrame"}, overwrite=True)
    b = open_writer(path, {"/glove/raw": "gesture_hri_msgs/msg/GloveFrame"}, overwrite=True)
    for k in range(30):
        a.write("/glove/raw", 10**9 + k, msg)
        if k < 10:
            b.write("/glove/raw", 2 * 10**9 + k, msg)
    a.set_custom_data("writer", "a")
    b.set_custom_data("writer", "b")
    assert bag_info(path)["message_count"] == 1  # the old bag stays until a writer finishes
    b.close()
    assert bag_info(path)["message_count"] == 10
    a.close()
    info = bag_info(path)
    assert (info["message_count"], info["start_ns"], info["custom_data"]["writer"]) == (30, 10**9, "a")
    assert [m.timestamp for m in read_messages(path)] == [10**9 + k for k in range(30)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


def test_a_failed_write_keeps_the_old_bag_and_leaves_nothing_behind(tmp_path):
    path = tmp_path / "bag"
    msg = sample_messages(0)["gesture_hri_msgs/msg/GloveFrame"]
    with open_writer(path, {"/glove/raw": "gesture_hri_msgs/msg/GloveFrame"}) as old:
        old.write("/glove/raw", 1, msg)
    with pytest.raises(KeyboardInterrupt):
        with open_writer(path, {"/glove/raw": "gesture_hri_msgs/msg/GloveFrame"}, overwrite=True) as bag:
            bag.write("/glove/raw", 5, msg)
            raise KeyboardInterrupt
    assert [m.timestamp for m in read_messages(path)] == [1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


@pytest.fixture
def good_bag(tmp_path):
    msg = sample_messages(0)["gesture_hri_msgs/msg/GloveFrame"]
    with open_writer(tmp_path / "good", {"/glove/raw": "gesture_hri_msgs/msg/GloveFrame"}) as bag:
        for k in range(2000):
            bag.write("/glove/raw", 10**9 + k * 10_000_000, msg)
    return tmp_path / "good"


def mcap_file(bag: Path) -> Path:
    return next(bag.glob("*.mcap"))


def test_truncated_bag_is_recovered_up_to_the_last_complete_chunk(tmp_path):
    msg = sample_messages(0)["gesture_hri_msgs/msg/GloveFrame"]
    bag_path = tmp_path / "good"
    bag = BagWriter(bag_path, atomic=False, flush_interval_s=3600).open()
    bag.add_topic("/glove/raw", "gesture_hri_msgs/msg/GloveFrame")
    sizes = []
    for k in range(50):
        bag.write("/glove/raw", 10**9 + k * 10_000_000, msg)
        if k % 10 == 9:
            bag.flush()  # one chunk per 10 messages
            sizes.append(mcap_file(bag_path).stat().st_size)
    bag.close()
    path = mcap_file(bag_path)
    path.write_bytes(path.read_bytes()[: (sizes[3] + sizes[4]) // 2])  # cut inside the fifth chunk
    info = bag_info(bag_path)
    assert info["message_count"] == 40 and info["recovered"]["messages"] == 40
    assert "ends inside a record" in info["recovered"]["stopped"]
    assert info["topics"] == {"/glove/raw": {"type": "gesture_hri_msgs/msg/GloveFrame", "count": 40}}
    read = list(read_messages(bag_path))
    assert [m.timestamp for m in read] == [10**9 + k * 10_000_000 for k in range(40)]
    assert read[-1].message.sensors.tolist() == msg.sensors.tolist()
    assert info["start_ns"] == 10**9 and info["end_ns"] == read[-1].timestamp
    good_bag = bag_path
    path.write_bytes(b"")
    with pytest.raises(BagError, match="good: corrupt or truncated bag .*is empty"):
        bag_info(good_bag)
    path.write_bytes(b"not an mcap file at all" * 10)
    with pytest.raises(BagError, match="corrupt or truncated bag .*not an MCAP file"):
        list(read_messages(good_bag))


def test_corrupt_chunk_gives_clear_error(good_bag):
    path = mcap_file(good_bag)
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 256] = b"\xff" * 256
    path.write_bytes(bytes(data))
    with pytest.raises(BagError, match="corrupt or truncated"):
        list(read_messages(good_bag))


def test_missing_or_broken_metadata(good_bag, tmp_path):
    (good_bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9")
    with pytest.raises(BagError, match=r"metadata.yaml: not valid YAML \(line 1, column 41: expected ',' or '}'"):
        bag_info(good_bag)
    (good_bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}")
    with pytest.raises(BagError, match="corrupt or truncated"):
        bag_info(good_bag)
    (good_bag / "metadata.yaml").unlink()
    with pytest.raises(BagError, match="no metadata.yaml"):
        list(read_messages(good_bag))
    with pytest.raises(BagError, match="no such bag"):
        bag_info(tmp_path / "missing")


@pytest.mark.ros
def test_rclpy_deserialises_rosbags_cdr():
    serialization = pytest.importorskip("rclpy.serialization")
    msg_module = pytest.importorskip("gesture_hri_msgs.msg")
    from geometry_msgs.msg import PoseStamped

    msgs = sample_messages(2)
    glove = msgs["gesture_hri_msgs/msg/GloveFrame"]
    ros = serialization.deserialize_message(bytes(TS.serialize_cdr(glove, glove.__msgtype__)), msg_module.GloveFrame)
    np.testing.assert_array_equal(ros.sensors, glove.sensors)
    assert ros.header.stamp.nanosec == glove.header.stamp.nanosec
    truth = msgs["gesture_hri_msgs/msg/GroundTruth"]
    ros = serialization.deserialize_message(bytes(TS.serialize_cdr(truth, truth.__msgtype__)), msg_module.GroundTruth)
    assert (ros.phase, ros.label, ros.gesture_index, ros.subject) == (2, "DG3", 2, "3")
    pose = msgs["geometry_msgs/msg/PoseStamped"]
    ros = serialization.deserialize_message(bytes(TS.serialize_cdr(pose, pose.__msgtype__)), PoseStamped)
    assert ros.pose.position.z == pytest.approx(0.2) and ros.header.frame_id == "tracker_base"
    back = TS.deserialize_cdr(bytes(serialization.serialize_message(ros)), pose.__msgtype__)
    assert back.pose.orientation.w == pytest.approx(np.cos(0.2))


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_bag_record_killed_with_sigkill_keeps_every_flushed_message(probe, domain_id, tmp_path):
    import signal
    import subprocess
    import time

    from gesture_hri_msgs.msg import GloveFrame

    from gesture_hri.ros import qos
    from gesture_hri.ros.graph import ros_env

    out = tmp_path / "recorded"
    recorder = subprocess.Popen(
        [sys.executable, "-m", "gesture_hri.cli.main", "bag", "record", "/glove/raw", "-o", str(out),
         "--flush-interval", "0.2"], env=ros_env(domain_id), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        publisher = probe.node.create_publisher(GloveFrame, "/glove/raw", qos.RELIABLE)
        assert probe.wait_for(lambda: publisher.get_subscription_count() >= 1, timeout=60), "recorder never subscribed"
        n = 50
        for k in range(n):
            publisher.publish(GloveFrame(sensors=np.full(22, float(k))))
            time.sleep(0.01)  # a 100 Hz stream (the stimulus); the wait below is for the event

        def flushed():
            try:
                return bag_info(out)["message_count"] >= n
            except BagError:  # metadata.yaml being replaced, or nothing flushed yet
                return False

        assert probe.wait_for(flushed, timeout=30), "the recorder did not flush the messages"
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
    info = bag_info(out)
    assert info["recovered"]["messages"] == info["message_count"] == n
    assert info["topics"]["/glove/raw"] == {"type": "gesture_hri_msgs/msg/GloveFrame", "count": n}
    assert info["custom_data"]["gesture_hri.writer"] == "gesture-hri bag record"
    values = [m.message.sensors[0] for m in read_messages(out)]
    assert values == [float(k) for k in range(n)]


def test_bag_play_of_a_topic_the_bag_does_not_hold_is_one_line(good_bag, capsys):
    """Refused before anything is published (an unknown topic used to play every topic, then fail)."""
    from gesture_hri.cli.main import main

    assert main(["bag", "play", str(good_bag), "--topics", "/glove/raw", "/nonexistent"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {good_bag}: no topic /nonexistent in the bag (it holds /glove/raw)"]
