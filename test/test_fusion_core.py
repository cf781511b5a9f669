"""Unit tests of the fusion core with the `nearest` (in time) policy (no ROS; the others: test_fusion_policy)."""
import numpy as np
import pytest

from gesture_hri.fusion import FrameFusion
from gesture_hri.replay import ReplayClock
from gesture_hri.stamp_gate import StampLimits

MS = 1_000_000


def nearest_fusion(**kwargs) -> FrameFusion:
    """The fusion core with the policy these tests are about."""
    return FrameFusion(policy="nearest", **kwargs)


def tracker_values(t_ns):
    return [t_ns / 1e9, 0.0, 0.0, 10.0, 20.0, 30.0]


def run_streams(glove_period_ms=10.0, tracker_period_ms=1000 / 120, seconds=2.0, offset_ms=3.0):
    """Feed interleaved streams in arrival order (each frame arrives at its stamp)."""
    fusion = nearest_fusion()
    glove = [(int(i * glove_period_ms * MS), "g") for i in range(int(seconds * 1000 / glove_period_ms))]
    tracker = [(int((offset_ms + i * tracker_period_ms) * MS), "t")
               for i in range(int(seconds * 1000 / tracker_period_ms))]
    out = []
    for stamp, kind in sorted(glove + tracker):
        if kind == "g":
            fusion.add_glove(stamp, np.full(22, 100.0), arrival_ns=stamp)
        else:
            fusion.add_tracker(stamp, tracker_values(stamp))
        out += fusion.release(now_ns=stamp)
    out += fusion.flush()
    return fusion, out, np.array([s for s, _ in tracker])


def test_pairs_each_glove_frame_with_nearest_tracker_frame():
    fusion, out, tracker_stamps = run_streams()
    assert len(out) == 200
    for frame in out:
        nearest = tracker_stamps[np.argmin(np.abs(tracker_stamps - frame.stamp_ns))]
        if abs(nearest - frame.stamp_ns) <= fusion.stale_timeout_ns:
            assert frame.tracker_stamp_ns == nearest
            assert frame.tracker_offset_s <= (1 / 120) / 2 + 1e-9
            assert frame.channels[0] == pytest.approx(nearest / 1e9)
    assert [f.seq for f in out] == list(range(len(out)))


def test_glove_frame_waits_for_a_later_nearer_tracker_frame():
    fusion = nearest_fusion(max_wait_s=0.05)
    fusion.add_tracker(0, tracker_values(0))
    fusion.add_glove(7 * MS, np.zeros(22), arrival_ns=7 * MS)
    assert fusion.release(now_ns=8 * MS) == []  # the tracker frame at 8.3 ms may be nearer
    fusion.add_tracker(8 * MS, tracker_values(8 * MS))
    (frame,) = fusion.release(now_ns=9 * MS)
    assert frame.tracker_stamp_ns == 8 * MS


def test_max_wait_releases_with_best_available_frame():
    fusion = nearest_fusion(max_wait_s=0.012)
    fusion.add_tracker(0, tracker_values(0))
    fusion.add_glove(5 * MS, np.zeros(22), arrival_ns=5 * MS)
    assert fusion.release(now_ns=10 * MS) == []
    (frame,) = fusion.release(now_ns=17 * MS)
    assert frame.tracker_stamp_ns == 0 and not frame.tracker_stale


def test_stale_tracker_gives_nan_tracker_channels_not_invented_data():
    fusion = nearest_fusion(stale_timeout_s=0.05, max_wait_s=0.0)
    fusion.add_tracker(0, tracker_values(0))
    fusion.add_glove(200 * MS, np.full(22, 7.0), arrival_ns=200 * MS)
    (frame,) = fusion.release(now_ns=200 * MS)
    assert frame.tracker_stale
    assert np.all(np.isnan(frame.channels[:6]))
    assert np.all(frame.channels[6:] == 7.0)
    assert fusion.counters()["stale"] == 1


def test_no_tracker_at_all_is_stale():
    fusion = nearest_fusion(max_wait_s=0.0)
    fusion.add_glove(1, np.zeros(22), arrival_ns=1)
    (frame,) = fusion.release(now_ns=1)
    assert frame.tracker_stale and frame.tracker_stamp_ns == 0 and np.isnan(frame.tracker_offset_s)


@pytest.mark.parametrize(
    "feed, reason",
    [
        (lambda f: f.add_glove(1, np.zeros(21), 1), "glove_wrong_size"),
        (lambda f: f.add_glove(1, [np.nan] + [0.0] * 21, 1), "glove_nan"),
        (lambda f: f.add_tracker(1, [0.0] * 5), "tracker_wrong_size"),
        (lambda f: f.add_tracker(1, [np.inf] + [0.0] * 5), "tracker_nan"),
    ],
)
def test_bad_frames_are_dropped_and_counted(feed, reason):
    fusion = nearest_fusion()
    assert feed(fusion) is False
    assert fusion.counters()[reason] == 1
    assert fusion.pending == 0


def test_out_of_order_frames_are_dropped_and_counted():
    fusion = nearest_fusion()
    assert fusion.add_glove(10, np.zeros(22), 10)
    assert not fusion.add_glove(10, np.zeros(22), 11)
    assert not fusion.add_glove(5, np.zeros(22), 12)
    assert fusion.add_tracker(10, tracker_values(10))
    assert not fusion.add_tracker(9, tracker_values(9))
    counters = fusion.counters()
    assert counters["glove_out_of_order"] == 2 and counters["tracker_out_of_order"] == 1


def live_streams(seconds=1.0, start_ns=1_700_000_000 * 10**9):
    """Glove (100 Hz) and tracker (120 Hz) frames at wall-clock stamps, in arrival order: (stamp, kind)."""
    glove = [(start_ns + i * 10 * MS, "g") for i in range(int(seconds * 100))]
    tracker = [(start_ns + 3 * MS + int(i * 1e9 / 120), "t") for i in range(int(seconds * 120))]
    return sorted(glove + tracker)


def feed(fusion, frames, bad=None):
    """Feed (stamp, kind) frames arriving at their stamps; ``bad`` = (index, kind, stamp) is sent before frame index."""
    out = []
    for k, (stamp, kind) in enumerate(frames):
        if bad is not None and k == bad[0]:
            if bad[1] == "g":
                fusion.add_glove(bad[2], np.full(22, 100.0), arrival_ns=stamp)
            else:
                fusion.add_tracker(bad[2], tracker_values(0), arrival_ns=stamp)
        if kind == "g":
            fusion.add_glove(stamp, np.full(22, 100.0), arrival_ns=stamp)
        else:
            fusion.add_tracker(stamp, tracker_values(stamp), arrival_ns=stamp)
        out += fusion.release(now_ns=stamp)
    return out + fusion.flush()


YEAR_NS = 365 * 24 * 3600 * 10**9


@pytest.mark.parametrize("kind", ["g", "t"])
@pytest.mark.parametrize("ahead_ns", [3 * 10**9, YEAR_NS], ids=["plus_3s", "plus_1_year"])
def test_one_future_stamped_frame_never_locks_the_stream_out(kind, ahead_ns):
    frames = live_streams()
    k = len(frames) // 4
    fusion = nearest_fusion(max_wait_s=0.012)
    out = feed(fusion, frames, bad=(k, kind, frames[k][0] + ahead_ns))
    n_glove = sum(1 for _, kd in frames if kd == "g")
    assert len(out) == n_glove  # every valid glove frame, the ones after the bad frame too
    assert not any(f.tracker_stale for f in out)  # ... and every one with its tracker frame
    stream = "glove" if kind == "g" else "tracker"
    assert fusion.counters()[f"{stream}_future"] == 1
    assert fusion.counters().get(f"{stream}_out_of_order", 0) == 0


def test_backward_jump_resynchronises_after_resync_frames():
    stamps = StampLimits(resync_frames=5)
    fusion = nearest_fusion(max_wait_s=0.0, stamps=stamps)
    t0 = 100 * 10**9
    for i in range(10):  # the stream runs at t0 ...
        assert fusion.add_glove(t0 + i * 10 * MS, np.zeros(22), arrival_ns=t0 + i * 10 * MS)
    now = t0 + 100 * MS
    restarted = [now - 30 * 10**9 + i * 10 * MS for i in range(20)]  # ... then its clock jumps 30 s back
    admitted = [fusion.add_glove(s, np.zeros(22), arrival_ns=now + i * 10 * MS) for i, s in enumerate(restarted)]
    assert admitted == [False] * 5 + [True] * 15  # 5 frames lost, not the rest of the session
    counters = fusion.counters()
    assert counters["glove_out_of_order"] == 5 and counters["glove_resync"] == 1
    out = fusion.release(now_ns=now + 300 * MS)
    assert [f.stamp_ns for f in out][-15:] == restarted[5:]


def test_tracker_resync_forgets_the_old_time_line():
    fusion = nearest_fusion(max_wait_s=0.0, stamps=StampLimits(resync_frames=1))
    fusion.add_tracker(50 * 10**9, tracker_values(0), arrival_ns=10 * 10**9)  # far ahead: rejected
    assert fusion.add_tracker(50 * 10**9 + 8 * MS, tracker_values(0), arrival_ns=10 * 10**9)  # resync to it
    assert fusion.add_tracker(10 * 10**9, tracker_values(0), arrival_ns=10 * 10**9) is False
    assert fusion.add_tracker(10 * 10**9 + 8 * MS, tracker_values(1), arrival_ns=10 * 10**9)  # back: resync
    fusion.add_glove(10 * 10**9 + 9 * MS, np.zeros(22), arrival_ns=10 * 10**9)
    (frame,) = fusion.release(now_ns=10 * 10**9)
    assert not frame.tracker_stale and frame.tracker_stamp_ns == 10 * 10**9 + 8 * MS
    assert fusion.counters()["tracker_resync"] == 2


@pytest.mark.parametrize("values, reason", [
    (np.full(5, 100.0), "glove_wrong_size"),  # a glove frame with 5 of 22 values
    (np.r_[np.full(5, 100.0), np.full(17, 1e300)], "glove_out_of_range"),  # padded with garbage
    (np.r_[np.full(21, 100.0), -1.0], "glove_out_of_range"),
])
def test_short_or_out_of_range_glove_frame_is_dropped_and_counted(values, reason):
    fusion = nearest_fusion()
    assert fusion.add_glove(1, values, arrival_ns=1) is False
    assert fusion.counters()[reason] == 1 and fusion.last_drop == reason and fusion.pending == 0


def test_replay_at_20x_with_gaps_and_stalls_is_fused_completely():
    """At rate r the drivers stamp frames with the recorded spacing: stamps run ahead of the clock by (r - 1) t."""
    rng = np.random.default_rng(3)
    recorded = live_streams(seconds=60.0, start_ns=0)
    gap = (20 * 10**9, 20_800 * MS)  # a 0.8 s tracker dropout in the recording (< max_future x 20 / 19)
    recorded = [(s, kd) for s, kd in recorded if not (kd == "t" and gap[0] <= s < gap[1])]
    clock = ReplayClock(t0_ns=0, start_wall_ns=1_700_000_000 * 10**9, rate=20.0)
    fusion = nearest_fusion()
    out, stall_until = [], 0
    for stamp, kind in recorded:
        due = clock.due_ns(stamp)
        if rng.random() < 0.002:  # the driver thread stalls 0.3 s, then catches up at once
            stall_until = due + 300 * MS
        arrival = max(due, stall_until) + int(rng.integers(0, 2 * MS))
        out_stamp = clock.out_stamp_ns(stamp)
        if kind == "g":
            assert fusion.add_glove(out_stamp, np.full(22, 100.0), arrival_ns=arrival)
        else:
            assert fusion.add_tracker(out_stamp, tracker_values(stamp), arrival_ns=arrival)
        out += fusion.release(now_ns=arrival)
    out += fusion.flush()
    assert len(out) == sum(1 for _, kd in recorded if kd == "g")
    assert out[-1].stamp_ns - arrival > 50 * 10**9  # far beyond max_future of the clock: judged by progress
    assert set(fusion.counters()) == {"fused", "stale", "tracker_missing"}  # nothing dropped
    assert fusion.counters()["tracker_missing"] == 96  # the recording's 0.8 s tracker gap: 96 frames at 120 Hz


def test_frames_lost_in_transit_are_counted_from_the_stamp_gaps_of_each_stream():
    """A jittered 100 Hz glove / 120 Hz tracker stream with frames taken out: each missing frame is counted once,
    jitter is not a gap, and a resync (a new time line) is not one either."""
    rng = np.random.default_rng(5)
    fusion = nearest_fusion(stamps=StampLimits(resync_frames=1))
    lost = {"glove": {30, 31, 32, 77, 140}, "tracker": set(range(50, 62))}
    for stream, period_ms, add in (("glove", 10.0, fusion.add_glove), ("tracker", 1000 / 120, fusion.add_tracker)):
        values = np.full(22, 100.0) if stream == "glove" else tracker_values(0)
        for i in range(200):
            stamp = int((i * period_ms + rng.uniform(-1.0, 1.0)) * MS)
            if i not in lost[stream]:
                assert add(stamp, values, arrival_ns=stamp)
    counters = fusion.counters()
    assert counters["glove_missing"] == 5 and counters["tracker_missing"] == 12
    assert fusion.last_gap[0] == "tracker" and fusion.last_gap[1] == 12
    last = int(199 * 10 * MS)
    bad = np.full(22, 100.0)
    bad[3] = np.nan
    assert not fusion.add_glove(last + 10 * MS, bad, arrival_ns=last)  # arrived, dropped: counted as glove_nan ...
    assert fusion.add_glove(last + 30 * MS, np.full(22, 100.0), arrival_ns=last)  # ... one more lost in transit
    assert fusion.counters()["glove_nan"] == 1 and fusion.counters()["glove_missing"] == 6
    fusion.add_glove(10**9, np.full(22, 100.0), arrival_ns=10**9)  # the glove clock jumps back: resync
    fusion.add_glove(10**9 + 10 * MS, np.full(22, 100.0), arrival_ns=10**9)
    assert fusion.counters()["glove_resync"] == 1 and fusion.counters()["glove_missing"] == 6
    with pytest.raises(ValueError):
        nearest_fusion(glove_rate_hz=0.0)


def test_a_glove_frame_whose_nearest_tracker_frame_is_known_is_fused_at_once():
    fusion = nearest_fusion(max_wait_s=0.05)
    fusion.add_tracker(0, tracker_values(0))
    fusion.add_tracker(8 * MS, tracker_values(8 * MS))
    fusion.add_glove(10 * MS, np.zeros(22), arrival_ns=10 * MS)  # the next tracker frame comes after 14 ms
    (frame,) = fusion.release(now_ns=10 * MS)
    assert frame.tracker_stamp_ns == 8 * MS
    fusion.add_glove(12 * MS, np.zeros(22), arrival_ns=12 * MS)  # a frame at 14 ms could be nearer: it waits
    assert fusion.release(now_ns=12 * MS) == []
