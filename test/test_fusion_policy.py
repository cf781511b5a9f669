"""Fusion's policies (no ROS): ``nearest`` waits for the nearest tracker frame, ``preceding`` for the newest one
stamped at or before the glove frame (less often, less long), ``latest`` does not wait."""
import numpy as np
import pytest

from gesture_hri.channels import GLOVE, TRACKER
from gesture_hri.fusion import DEFAULT_POLICY, POLICIES, FrameFusion

MS = 1_000_000


def tracker_values(t_ns):
    return [t_ns / 1e9, 0.0, 0.0, 10.0, 20.0, 30.0]


def test_latest_fuses_at_once_with_the_newest_tracker_frame_where_nearest_waits():
    for policy, released in (("nearest", 0), ("latest", 1)):
        fusion = FrameFusion(max_wait_s=0.05, policy=policy)
        fusion.add_tracker(0, tracker_values(0))
        fusion.add_tracker(4 * MS, tracker_values(4 * MS))
        fusion.add_glove(7 * MS, np.zeros(22), arrival_ns=7 * MS)
        out = fusion.release(now_ns=7 * MS)
        assert len(out) == released, policy
    (frame,) = out
    assert frame.tracker_stamp_ns == 4 * MS and frame.tracker_offset_s == pytest.approx(0.003)
    assert frame.channels[TRACKER][0] == pytest.approx(0.004) and not frame.tracker_stale


def test_latest_uses_the_newest_frame_even_when_an_older_one_is_nearer_and_marks_old_ones_stale():
    fusion = FrameFusion(stale_timeout_s=0.02, policy="latest")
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
    assert POLICIES == ("nearest", "preceding", "latest") and DEFAULT_POLICY == "preceding"
    with pytest.raises(ValueError, match="fusion policy 'newest': expected one of nearest, preceding, latest"):
        FrameFusion(policy="newest")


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
    # preceding: the newest tracker frame stamped at or before each glove frame; stale before the first one
    preceding = fuse_stream(stream, policy="preceding")
    assert np.array_equal(preceding.stamps_ns, nearest.stamps_ns)
    before = np.searchsorted(tracker, preceding.stamps_ns, side="right") - 1
    has = before >= 0
    assert has[1:].all() and not has[0]  # the first glove frame (about 0 ms) comes before the first tracker frame
    np.testing.assert_array_equal(preceding.stale, ~has)
    np.testing.assert_array_equal(preceding.frames[has, TRACKER], np.asarray(stream.tracker)[before[has]])


def test_preceding_pairs_the_newest_tracker_frame_at_or_before_and_waits_only_while_one_may_come():
    fusion = FrameFusion(max_wait_s=0.05, policy="preceding")
    fusion.add_tracker(0, tracker_values(0))
    fusion.add_tracker(8 * MS, tracker_values(8 * MS))
    fusion.add_glove(13 * MS, np.zeros(22), arrival_ns=13 * MS)  # the next comes >= 6.25 ms after 8: after 13
    (frame,) = fusion.release(now_ns=13 * MS)  # nearest would wait (a frame at 16 ms could be nearer)
    assert frame.tracker_stamp_ns == 8 * MS
    fusion.add_glove(15 * MS, np.zeros(22), arrival_ns=15 * MS)  # a frame stamped 14.25-15 ms may be in flight
    assert fusion.release(now_ns=15 * MS) == []
    fusion.add_tracker(14_500_000, tracker_values(14_500_000))
    (frame,) = fusion.release(now_ns=15 * MS + 100_000)
    assert frame.tracker_stamp_ns == 14_500_000
    fusion.add_glove(16 * MS, np.zeros(22), arrival_ns=16 * MS)  # fused at once: the next one is after 20.75 ms
    assert [f.tracker_stamp_ns for f in fusion.release(now_ns=16 * MS)] == [14_500_000]


def test_preceding_at_the_boundary_waits_and_takes_a_tracker_frame_stamped_with_the_glove_frame():
    fusion = FrameFusion(max_wait_s=0.05, policy="preceding")
    spacing = int(FrameFusion.MIN_SPACING_FRACTION * 1e9 / 120)  # what the fusion assumes before it sees less
    fusion.add_tracker(0, tracker_values(0))
    fusion.add_glove(spacing - 1, np.zeros(22), arrival_ns=spacing - 1)  # the next tracker frame comes after it
    assert [f.tracker_stamp_ns for f in fusion.release(now_ns=spacing)] == [0]
    fusion.add_glove(spacing, np.zeros(22), arrival_ns=spacing)  # a tracker frame stamped with it may come
    assert fusion.release(now_ns=spacing) == []
    fusion.add_tracker(spacing, tracker_values(spacing))
    (frame,) = fusion.release(now_ns=spacing + 1)
    assert frame.tracker_stamp_ns == spacing and frame.tracker_offset_s == 0.0


def test_preceding_marks_glove_frames_before_the_first_tracker_frame_stale_and_times_out_with_the_best_seen():
    fusion = FrameFusion(max_wait_s=0.01, policy="preceding")
    fusion.add_glove(0, np.zeros(22), arrival_ns=0)
    assert fusion.release(now_ns=1 * MS) == []  # no tracker frame yet: it waits
    fusion.add_tracker(3 * MS, tracker_values(3 * MS))
    (frame,) = fusion.release(now_ns=3 * MS)
    assert frame.tracker_stale and frame.tracker_stamp_ns == 0 and np.isnan(frame.channels[TRACKER]).all()
    fusion.add_glove(10 * MS, np.zeros(22), arrival_ns=10 * MS)  # 7 ms after the newest: one may still come
    assert fusion.release(now_ns=15 * MS) == []
    (frame,) = fusion.release(now_ns=20 * MS)  # max_wait passed: the preceding one received
    assert frame.tracker_stamp_ns == 3 * MS and not frame.tracker_stale


def jittered_run(policy: str, seed: int):
    """Tracker spacing jittered down to the assumed minimum, each frame delayed 0-3 ms, fed in arrival order:
    (glove stamps, tracker stamps, fused frames, glove frames fused as they arrived)."""
    rng = np.random.default_rng(seed)
    period = 1e9 / 120
    spacing = rng.uniform(FrameFusion.MIN_SPACING_FRACTION * period, 1.25 * period, 400)
    tracker = np.cumsum(spacing).astype(np.int64)
    glove = (np.arange(1, int(tracker[-1] / 1e7)) * 1e7 + rng.uniform(-1e6, 1e6)).astype(np.int64)
    arrivals = sorted([(int(t + rng.uniform(0, 3e6)), "t", int(t)) for t in tracker]
                      + [(int(g + rng.uniform(0, 3e6)), "g", int(g)) for g in glove])
    fusion = FrameFusion(max_wait_s=0.1, policy=policy)
    out, at_once = [], 0
    for now, kind, stamp in arrivals:
        if kind == "t":
            fusion.add_tracker(stamp, tracker_values(stamp), arrival_ns=now)
            out += fusion.release(now_ns=now)
        else:
            fusion.add_glove(stamp, np.full(22, 100.0), arrival_ns=now)
            released = fusion.release(now_ns=now)
            at_once += any(f.stamp_ns == stamp for f in released)
            out += released
    out += fusion.flush()
    return glove, tracker, out, at_once


def test_nearest_pairing_with_jittered_streams_and_transport_delays_is_exact():
    """Every glove frame gets the tracker frame nearest in time, a good share without waiting for the next one."""
    glove, tracker, out, at_once = jittered_run("nearest", seed=7)
    assert [f.stamp_ns for f in out] == glove.tolist()
    for frame in out:
        assert abs(frame.tracker_stamp_ns - frame.stamp_ns) == np.abs(tracker - frame.stamp_ns).min()
    assert at_once > 0.25 * len(glove)


def test_preceding_pairing_with_jittered_streams_and_transport_delays_is_exact():
    """Every glove frame gets the newest tracker frame stamped at or before it, most without waiting."""
    glove, tracker, out, at_once = jittered_run("preceding", seed=11)
    assert [f.stamp_ns for f in out] == glove.tolist()
    before = np.searchsorted(tracker, glove, side="right") - 1
    assert before.min() >= 0  # (this seed: the first tracker frame comes before the first glove frame)
    assert [f.tracker_stamp_ns for f in out] == tracker[before].tolist()
    assert at_once > 0.5 * len(glove)
