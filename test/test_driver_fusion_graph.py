"""Integration: glove driver, tracker driver and fusion as separate processes over DDS."""
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from gesture_hri_msgs.msg import GloveFrame, HandFrame

from gesture_hri.replay import load_recording
from gesture_hri.ros import qos
from gesture_hri.ros.time import from_ns, to_ns

pytestmark = pytest.mark.ros

SCENARIO = """
name: graph_test
subjects: [3]
seed: 4
glove: {rate_hz: 100, jitter_ms: 1.0}
tracker: {rate_hz: 120, jitter_ms: 1.0, clock_offset_ms: 3.0}
sequence:
  - {static: SG2, hold_s: 1.0}
  - {dynamic: DG4}
  - {static: SG7, hold_s: 1.0}
"""


@pytest.fixture
def scenario_file(tmp_path, uc2017_dir):
    path = tmp_path / "graph_test.yaml"
    path.write_text(SCENARIO)
    return path


def test_drivers_and_fusion_fuse_every_glove_frame_at_real_rates(nodes, probe, scenario_file):
    recording = load_recording(scenario=scenario_file)
    fused = probe.collect(HandFrame, "/hand/frame", qos.SENSOR)
    glove = probe.collect(GloveFrame, "/glove/raw", qos.SENSOR)
    tracker = probe.collect(PoseStamped, "/tracker/pose", qos.SENSOR)
    start_at = time.time() + 8.0  # leaves time for start-up and discovery before the first frame
    params = {"scenario": str(scenario_file), "start_at": start_at}
    nodes.start("fusion", "fusion")
    nodes.start("glove_driver", "glove_driver", params=params)
    nodes.start("tracker_driver", "tracker_driver", params=params)
    assert probe.wait_for_publishers("/hand/frame") and probe.wait_for_publishers("/glove/raw")
    n_glove, n_tracker = len(recording.glove_stamps_ns), len(recording.tracker_stamps_ns)
    end = start_at + recording.duration_s + 1.0
    probe.wait_for(lambda: len(fused) >= n_glove and len(tracker) >= n_tracker, timeout=end - time.time() + 5)
    nodes.assert_alive()

    assert len(glove) == n_glove and len(tracker) == n_tracker
    assert len(fused) == n_glove, "fusion must emit exactly one frame per glove frame"
    glove_stamps = np.array([to_ns(m.header.stamp) for _, m in glove])
    tracker_stamps = np.array([to_ns(m.header.stamp) for _, m in tracker])
    fused_stamps = np.array([to_ns(m.header.stamp) for _, m in fused])
    np.testing.assert_array_equal(np.sort(fused_stamps), glove_stamps)
    # Stamps keep the recorded spacing: rates of the streams as published.
    assert np.diff(glove_stamps).mean() == pytest.approx(1e7, rel=0.01)
    assert np.diff(tracker_stamps).mean() == pytest.approx(1e9 / 120, rel=0.01)
    # Wall-clock delivery at the real rate (generous slack: 2 shared cores).
    arrival = np.array([t for t, _ in glove]) * 1e-9
    assert (len(arrival) - 1) / (arrival[-1] - arrival[0]) == pytest.approx(100.0, rel=0.03)

    # Pairing: each fused frame uses the tracker frame nearest to it in time.
    half_period_ns = 1e9 / 120 / 2
    nearest_ok = 0
    for _, msg in fused:
        stamp = to_ns(msg.header.stamp)
        assert not msg.tracker_stale
        nearest = tracker_stamps[np.argmin(np.abs(tracker_stamps - stamp))]
        nearest_ok += to_ns(msg.tracker_stamp) == nearest
        assert abs(to_ns(msg.tracker_stamp) - stamp) <= half_period_ns + 1e6  # + the 1 ms clock jitter
    assert nearest_ok >= 0.99 * len(fused)


def test_fusion_survives_bad_frames_and_marks_tracker_dropout(nodes, probe):
    fused = probe.collect(HandFrame, "/hand/frame", qos.SENSOR)
    nodes.start("fusion", "fusion", params={"stale_timeout": 0.05, "max_wait": 0.01})
    glove_pub = probe.node.create_publisher(GloveFrame, "/glove/raw", qos.SENSOR)
    pose_pub = probe.node.create_publisher(PoseStamped, "/tracker/pose", qos.SENSOR)
    assert probe.wait_for(lambda: glove_pub.get_subscription_count() and pose_pub.get_subscription_count()
                          and probe.node.count_publishers("/hand/frame"), timeout=15)
    time.sleep(1.0)
    t0 = time.time_ns()

    def glove(stamp_ns, value=100.0):
        msg = GloveFrame()
        msg.header.stamp = from_ns(stamp_ns)
        msg.sensors = [value] * 22
        glove_pub.publish(msg)

    def pose(stamp_ns, w=1.0):
        msg = PoseStamped()
        msg.header.stamp = from_ns(stamp_ns)
        msg.pose.position.x = 0.5
        msg.pose.orientation.w = w
        pose_pub.publish(msg)

    ms = 1_000_000
    pose(t0)
    glove(t0 + 1 * ms)                 # good
    glove(t0 + 2 * ms, float("nan"))   # NaN: dropped
    glove(t0 + 1 * ms)                 # out of order: dropped
    pose(t0 + 3 * ms, w=0.0)           # invalid quaternion: dropped
    pose(t0 + 3 * ms, w=float("nan"))  # NaN pose: dropped
    glove(t0 + 500 * ms)               # tracker dropout: stale, tracker channels NaN
    assert probe.wait_for(lambda: len(fused) >= 2, timeout=5)
    time.sleep(0.3)
    nodes.assert_alive()
    assert len(fused) == 2
    good, stale = fused[0][1], fused[1][1]
    assert not good.tracker_stale and good.channels[0] == pytest.approx(50.0)  # 0.5 m in cm
    assert stale.tracker_stale and np.all(np.isnan(np.asarray(stale.channels)[:6]))
    assert np.all(np.asarray(stale.channels)[6:] == 100.0)
    nodes.stop("fusion")
    log = nodes.log("fusion")
    for reason in ("glove_nan", "glove_out_of_order", "tracker_invalid_quaternion"):
        assert reason in log
