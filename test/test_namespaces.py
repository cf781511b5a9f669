"""Two graphs side by side on one domain under two namespaces, and a remapped topic (relative names).

Each namespace runs its own glove driver, tracker driver and fusion node, replaying
its own composed stream; each namespace's fused topic must carry exactly its own
stream's glove frames, and nothing may appear on the un-namespaced topics.
"""
import time

import numpy as np
import pytest
from gesture_hri_msgs.msg import GloveFrame, HandFrame
from geometry_msgs.msg import PoseStamped

from gesture_hri.replay import load_recording
from gesture_hri.ros import qos
from gesture_hri.ros.time import from_ns, to_ns

pytestmark = pytest.mark.ros

SCENARIO = """
name: {name}
subjects: [3]
seed: {seed}
glove: {{rate_hz: 100, jitter_ms: 1.0}}
tracker: {{rate_hz: 120, jitter_ms: 1.0}}
sequence:
  - {{static: {shape}, hold_s: {hold}}}
"""
STREAMS = {"robot_a": dict(seed=1, shape="SG2", hold=1.0), "robot_b": dict(seed=2, shape="SG7", hold=1.6)}


def test_two_namespaced_graphs_on_one_domain_keep_their_streams_apart(nodes, probe, tmp_path):
    recordings, fused = {}, {}
    global_fused = probe.collect(HandFrame, "/hand/frame", qos.SENSOR)
    global_glove = probe.collect(GloveFrame, "/glove/raw", qos.SENSOR)
    for ns, stream in STREAMS.items():
        path = tmp_path / f"{ns}.yaml"
        path.write_text(SCENARIO.format(name=ns, **stream))
        recordings[ns] = (path, load_recording(scenario=path))
        fused[ns] = probe.collect(HandFrame, f"/{ns}/hand/frame", qos.SENSOR)
    for ns in STREAMS:
        nodes.start(f"fusion_{ns}", "fusion", "-r", f"__ns:=/{ns}")
    for ns in STREAMS:
        assert probe.wait_for_publishers(f"/{ns}/hand/frame", timeout=60), f"no fusion in /{ns}"
    start_at = time.time() + 15.0  # start-up and discovery of four driver processes before the first frame
    for ns, (path, _) in recordings.items():
        params = {"scenario": str(path), "start_at": start_at}
        nodes.start(f"glove_driver_{ns}", "glove_driver", "-r", f"__ns:=/{ns}", params=params)
        nodes.start(f"tracker_driver_{ns}", "tracker_driver", "-r", f"__ns:=/{ns}", params=params)
    for ns in STREAMS:
        for topic in ("glove/raw", "tracker/pose"):
            assert probe.wait_for_publishers(f"/{ns}/{topic}", timeout=60), f"no /{ns}/{topic}"
    n_glove = {ns: len(rec.glove_stamps_ns) for ns, (_, rec) in recordings.items()}
    assert n_glove["robot_a"] != n_glove["robot_b"]
    end = start_at + max(rec.duration_s for _, rec in recordings.values()) + 10.0
    assert probe.wait_for(lambda: all(len(fused[ns]) >= n_glove[ns] for ns in STREAMS),
                          timeout=max(end - time.time(), 10.0)), \
        {ns: (len(fused[ns]), n_glove[ns]) for ns in STREAMS}
    nodes.assert_alive()

    for ns, (_, rec) in recordings.items():
        stamps = np.sort([to_ns(m.header.stamp) for _, m in fused[ns]])
        # exactly this namespace's glove frames (both streams share start_at, so a mix would differ)
        np.testing.assert_array_equal(stamps - stamps[0], rec.glove_stamps_ns - rec.glove_stamps_ns[0])
    a = np.array([m.channels[6:] for _, m in fused["robot_a"]])
    b = np.array([m.channels[6:] for _, m in fused["robot_b"]])
    assert np.abs(a.mean(axis=0) - b.mean(axis=0)).max() > 10, "both namespaces carry the same hand shape"
    assert not global_fused and not global_glove, "a node published on an un-namespaced topic"
    names = {(ns, name) for name, ns in probe.node.get_node_names_and_namespaces()}
    for ns in STREAMS:
        assert {(f"/{ns}", f"fusion_{ns}"), (f"/{ns}", f"glove_driver_{ns}")} <= names


def test_remapped_output_topic_in_a_namespace(nodes, probe):
    """`-r hand/frame:=other/frame` in /robot_a moves fusion's output to /robot_a/other/frame; inputs stay."""
    moved = probe.collect(HandFrame, "/robot_a/other/frame", qos.SENSOR)
    default = probe.collect(HandFrame, "/robot_a/hand/frame", qos.SENSOR)
    nodes.start("fusion", "fusion", "-r", "__ns:=/robot_a", "-r", "hand/frame:=other/frame")
    glove_pub = probe.node.create_publisher(GloveFrame, "/robot_a/glove/raw", qos.SENSOR)
    pose_pub = probe.node.create_publisher(PoseStamped, "/robot_a/tracker/pose", qos.SENSOR)
    assert probe.wait_for_publishers("/robot_a/other/frame", timeout=30)
    assert probe.wait_for(lambda: glove_pub.get_subscription_count() and pose_pub.get_subscription_count(), 30)

    def publish_pair():
        """One tracker frame and the glove frame 1 ms after it, stamped now (best effort: may be lost)."""
        now = time.time_ns()
        pose = PoseStamped()
        pose.header.stamp = from_ns(now)
        pose.pose.orientation.w = 1.0
        pose_pub.publish(pose)
        glove = GloveFrame(sensors=[42.0] * 22)
        glove.header.stamp = from_ns(now + 1_000_000)
        glove_pub.publish(glove)
        return len(moved) >= 5

    # publish until fused frames arrive: the first frames may precede fusion's discovery of this publisher
    assert probe.wait_for(publish_pair, timeout=20, interval=0.02), "no fused frame on /robot_a/other/frame"
    nodes.assert_alive()
    assert all(np.all(np.asarray(m.channels[6:]) == 42.0) for _, m in moved)
    assert probe.node.count_publishers("/robot_a/hand/frame") == 0 and not default
