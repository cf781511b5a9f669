"""Fusion's two policies (no ROS): ``nearest`` waits for the nearest tracker frame, ``latest`` does not."""
import numpy as np
import pytest

from gesture_hri.channels import GLOVE, TRACKER
from gesture_hri.fusion import DEFAULT_POLICY, NearestFrameFusion

MS = 1_000_000


def tracker_values(t_ns):
    return [t_ns / 1e9, 0.0, 0.0, 10.0, 20.0, 30.0]


def test_latest_fuses_at_once_with_the_newest_tracker_frame_where_nearest_waits():
    for policy, released in (("nearest", 0), ("latest", 1)):
        fusion = NearestFrameFusion(max_wait_s=0.05, policy=policy)
        fusion.add_tracker(0, tracker_values(0))
        fusion.add_tracker(4 * MS, tracker_values(4 * MS))
        fusion.add_glove(7 * MS, np.zeros(22), arrival_ns=7 * MS)
        out = fusion.release(now_ns=7 * MS)
        assert len(out) == released, policy
    (frame,) = out
    assert frame.tracker_stamp_ns == 4 * MS and frame.tracker_offset_s == pytest.approx(0.003)
    assert frame.channels[TRACKER][0] == pytest.approx(0.004) and not frame.tracker_stale


def test_latest_uses_the_newest_frame_even_when_an_older_one_is_nearer_and_marks_old_ones_stale():
    fusion = NearestFrameFusion(stale_timeout_s=0.02, policy="latest")
    fusion.add_tracker(10 * MS, tracker_values(10 * MS))
    fusion.add_tracker(30 * MS, tracker_values(30 * MS))  # a tracker stream running ahead
    fusion.add_glove(12 * MS, np.zeros(22), arrival_ns=12 * MS)
    (frame,) = fusion.release(now_ns=12 * MS)
    assert frame.tracker_stamp_ns == 30 * MS and not frame.tracker_stale  # 18 ms: within the tolerance
    fusion.add_glove(60 * MS, np.zeros(22), arrival_ns=60 * MS)
    (frame,) = fusion.release(now_ns=60 * MS)
    assert frame.tracker_stale and np.isnan(frame.channels[TRACKER]).all()  # 30 ms old: stale
    assert fusion.counters()["stale"] == 1


def test_policy_is_checked():
    assert DEFAULT_POLICY in ("nearest", "latest")
    with pytest.raises(ValueError, match="fusion policy 'newest': expected one of nearest, latest"):
        NearestFrameFusion(policy="newest")


def test_offline_fusion_of_a_stream_with_each_policy():
    from types import SimpleNamespace

    from gesture_hri.online.offline import fuse_stream

    rng = np.random.default_rng(0)  # 1 s of glove (100 Hz) and tracker (120 Hz, 3 ms late) frames with 1 ms jitter
    glove_stamps = (np.arange(100) * 10 * MS + rng.uniform(-1, 1, 100) * MS).astype(np.int64)
    tracker_stamps = (3 * MS + np.arange(120) * 1e9 / 120 + rng.uniform(-1, 1, 120) * MS).astype(np.int64)
    stream = SimpleNamespace(glove_stamps=glove_stamps, glove=rng.uniform(0, 255, (100, 22)),
                             tracker_stamps=tracker_stamps, tracker=rng.normal(size=(120, 6)))
    nearest, latest = fuse_stream(stream, policy="nearest"), fuse_stream(stream, policy="latest")
    assert len(nearest) == len(latest) == len(stream.glove_stamps)
    assert not nearest.stale.any()
    assert np.array_equal(nearest.frames[:, GLOVE], latest.frames[:, GLOVE])
    # latest: the tracker frame received last before each glove frame (offline: stamp order)
    tracker = np.asarray(stream.tracker_stamps)
    last = np.searchsorted(tracker, latest.stamps_ns, side="left") - 1
    ok = last >= 0
    assert ok[1:].all()
    np.testing.assert_array_equal(latest.stale, ~ok)  # stale only before the first tracker frame
    np.testing.assert_array_equal(latest.frames[ok, TRACKER], np.asarray(stream.tracker)[last[ok]])
    assert not np.array_equal(latest.frames[ok, TRACKER], nearest.frames[ok, TRACKER])
