"""Integration: glove driver, tracker driver and fusion as separate processes over DDS.

Delivery rates and latencies are measured by bench/fusion.py, not asserted here.
"""
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from gesture_hri_msgs.msg import GloveFrame, HandFrame

from gesture_hri.replay import load_recording
from gesture_hri.ros import qos
from gesture_hri.ros.graph import first_stamp
from gesture_hri.ros.time import from_ns, to_ns
from gesture_hri.stream.compose import compose
from gesture_hri.stream.stream_bag import write_stream_bag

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
def stream_bag(tmp_path):
    """The scenario composed here (UC2017 or the SYNTHETIC fallback) as a bag: the drivers load it at once.

    (Composing in each driver takes seconds on synthetic data; a driver that starts after
    ``start_at`` sends its overdue frames in one burst, which best-effort QoS may drop.)
    """
    scenario = tmp_path / "graph_test.yaml"
    scenario.write_text(SCENARIO)
    write_stream_bag(compose(scenario), tmp_path / "graph_test")
    return tmp_path / "graph_test"


def test_drivers_and_fusion_fuse_every_glove_frame_at_real_rates(nodes, probe, stream_bag):
    recording = load_recording(bag=stream_bag)
    n_glove, n_tracker = len(recording.glove_stamps_ns), len(recording.tracker_stamps_ns)
    # A glove frame waits for the tracker frame after it at most max_wait (wall time): the default 0.1 s is a
    # dropout detector; here a stall of the loaded machine's tracker driver must not count as a dropout.
    fusion_params = {"max_wait": 2.0}
    started = time.monotonic()
    nodes.start("fusion", "fusion", params=fusion_params)
    assert probe.wait_for_publishers("/hand/frame", timeout=60)
    # The drivers start together at start_at; a driver up after it would send its overdue frames in one
    # burst (which best-effort QoS may drop). The margin follows how long a node took to come up on this
    # machine now; a run whose drivers still started late is not this test's case: again, with twice the margin.
    margin_s = 2.0 + 2 * (time.monotonic() - started)
    for _ in range(3):
        fused = probe.collect(HandFrame, "/hand/frame", qos.SENSOR)
        tracker = probe.collect(PoseStamped, "/tracker/pose", qos.SENSOR)
        start_at = time.time() + margin_s
        params = {"bag": str(stream_bag), "start_at": start_at, "exit_when_done": True}
        drivers = [nodes.start(name, name, params=params) for name in ("glove_driver", "tracker_driver")]
        assert probe.wait_for(lambda: all(d.poll() is not None for d in drivers),
                              timeout=start_at - time.time() + recording.duration_s + 60), \
            "drivers did not finish" + nodes.not_ended("glove_driver", "tracker_driver")
        assert [d.returncode for d in drivers] == [0, 0], nodes.log("glove_driver")[-2000:]
        assert nodes.stop("fusion") == 0
        # late: a driver came up after start_at, or fusion missed a stream's first frames (best effort: frames
        # published before discovery matched the two ends are lost)
        published = {stream: int(start_at * 1e9) + stamps - recording.t0_ns
                     for stream, stamps in (("glove", recording.glove_stamps_ns),
                                            ("tracker", recording.tracker_stamps_ns))}
        late = (any("in the past" in nodes.log(name) for name in ("glove_driver", "tracker_driver"))
                or any(first_stamp(nodes.log("fusion"), s) != published[s][0] for s in published))
        if not late:
            break
        margin_s *= 2
        nodes.start("fusion", "fusion", params=fusion_params)
        assert probe.wait_for_publishers("/hand/frame", timeout=60)
    else:
        pytest.fail(f"the drivers started late (or fusion missed their first frames) three times, with margins "
                    f"up to {margin_s / 2:.1f} s: machine overloaded?")
    assert [d.returncode for d in drivers] == [0, 0]
    assert f"replay done: {n_glove} frames published" in nodes.log("glove_driver")
    assert f"replay done: {n_tracker} frames published" in nodes.log("tracker_driver")
    # Fusion's own counts: every glove frame fused exactly once, none dropped, stale only before the first tracker
    # frame (no tracker frame precedes them: the default policy, preceding)
    early = int(np.sum(published["glove"] < published["tracker"][0]))
    counters = {key: count for key, count in nodes.exit_counters("fusion").items() if count}
    counters.pop("tracker_missing", None)  # a tracker frame lost in transit (best effort) is not fusion's doing
    assert counters == {"fused": n_glove, **({"stale": early} if early else {})}, \
        f"fusion must emit one frame per glove frame, stale only before the first tracker frame ({early}): " \
        f"{counters}\n{nodes.log('fusion')[-2000:]}"

    # The frames the probe received (best-effort: it may miss some) carry the published stamps:
    # the recorded spacing shifted to the replay start (the tracker's clock offset kept).
    published_glove, published_tracker = published["glove"], published["tracker"]
    assert len(fused) > 0.5 * n_glove and len(tracker) > 0.5 * n_tracker
    tracker_stamps = np.array([to_ns(m.header.stamp) for _, m in tracker])
    fused_stamps = np.array([to_ns(m.header.stamp) for _, m in fused])
    assert np.all(np.isin(tracker_stamps, published_tracker)) and len(set(tracker_stamps)) == len(tracker_stamps)
    assert np.all(np.isin(fused_stamps, published_glove)) and len(set(fused_stamps)) == len(fused_stamps)

    # Pairing (the default policy, preceding): each fused frame uses the newest tracker frame stamped at or before it.
    # (a tracker frame lost in transit, best effort, leaves the one before it: 1 % of misses allowed)
    paired_ok = 0
    for _, msg in fused:
        stamp = to_ns(msg.header.stamp)
        before = published_tracker[published_tracker <= stamp]
        if not len(before):
            assert msg.tracker_stale
            continue
        assert not msg.tracker_stale and to_ns(msg.tracker_stamp) in published_tracker
        paired_ok += to_ns(msg.tracker_stamp) == before.max()
    assert paired_ok >= 0.99 * len(fused)


def test_fusion_survives_bad_frames_and_marks_tracker_dropout(nodes, probe):
    fused = probe.collect(HandFrame, "/hand/frame", qos.SENSOR)
    nodes.start("fusion", "fusion", params={"stale_timeout": 0.05, "max_wait": 0.01})
    glove_pub = probe.node.create_publisher(GloveFrame, "/glove/raw", qos.SENSOR)
    pose_pub = probe.node.create_publisher(PoseStamped, "/tracker/pose", qos.SENSOR)
    assert probe.wait_for(lambda: glove_pub.get_subscription_count() and pose_pub.get_subscription_count()
                          and probe.node.count_publishers("/hand/frame"), timeout=15)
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
    # Warm-up, stamped before the test frames: once its frame comes back, both directions are matched.
    for k in range(100):
        pose(t0 - 500 * ms + 2 * k * ms)
        glove(t0 - 500 * ms + 2 * k * ms + ms)
        if probe.wait_for(lambda: len(fused) > 0, timeout=0.2):
            break
    assert fused, "no fused frame from the warm-up frames"
    pose(t0)
    glove(t0 + 1 * ms)                 # good
    glove(t0 + 2 * ms, float("nan"))   # NaN: dropped
    glove(t0 + 1 * ms)                 # out of order: dropped
    pose(t0 + 3 * ms, w=0.0)           # invalid quaternion: dropped
    pose(t0 + 3 * ms, w=float("nan"))  # NaN pose: dropped
    glove(t0 + 500 * ms)               # tracker dropout: stale, tracker channels NaN

    def tested():
        return [m for _, m in list(fused) if to_ns(m.header.stamp) >= t0]

    assert probe.wait_for(lambda: len(tested()) >= 2, timeout=10)
    nodes.assert_alive()
    assert nodes.stop("fusion") == 0
    good, stale = tested()
    assert to_ns(good.header.stamp) == t0 + 1 * ms and to_ns(stale.header.stamp) == t0 + 500 * ms
    # Fusion's own counts: nothing fused after the stale frame (seq counts fused frames from 0), each bad frame dropped.
    counters = nodes.exit_counters("fusion")
    assert stale.seq == good.seq + 1 and counters["fused"] == stale.seq + 1, (counters, stale.seq)
    assert counters.get("glove_nan") == 1 and counters.get("glove_out_of_order") == 1, counters
    tracker_drops = {key: n for key, n in counters.items() if key.startswith("tracker_") and key != "tracker_missing"}
    assert sum(tracker_drops.values()) == 2, counters  # w = 0, NaN (the dropout's gap is tracker_missing)
    assert not good.tracker_stale and good.channels[0] == pytest.approx(50.0)  # 0.5 m in cm
    assert stale.tracker_stale and np.all(np.isnan(np.asarray(stale.channels)[:6]))
    assert np.all(np.asarray(stale.channels)[6:] == 100.0)
    log = nodes.log("fusion")
    for reason in ("glove_nan", "glove_out_of_order", "tracker_invalid_quaternion"):
        assert reason in log
