"""Unit tests of the nearest-in-time fusion core (no ROS)."""
import numpy as np
import pytest

from gesture_hri.fusion import NearestFrameFusion

MS = 1_000_000


def tracker_values(t_ns):
    return [t_ns / 1e9, 0.0, 0.0, 10.0, 20.0, 30.0]


def run_streams(glove_period_ms=10.0, tracker_period_ms=1000 / 120, seconds=2.0, offset_ms=3.0):
    """Feed interleaved streams in arrival order (each frame arrives at its stamp)."""
    fusion = NearestFrameFusion()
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
    fusion = NearestFrameFusion(max_wait_s=0.05)
    fusion.add_tracker(0, tracker_values(0))
    fusion.add_glove(7 * MS, np.zeros(22), arrival_ns=7 * MS)
    assert fusion.release(now_ns=8 * MS) == []  # the tracker frame at 8.3 ms may be nearer
    fusion.add_tracker(8 * MS, tracker_values(8 * MS))
    (frame,) = fusion.release(now_ns=9 * MS)
    assert frame.tracker_stamp_ns == 8 * MS


def test_max_wait_releases_with_best_available_frame():
    fusion = NearestFrameFusion(max_wait_s=0.012)
    fusion.add_tracker(0, tracker_values(0))
    fusion.add_glove(5 * MS, np.zeros(22), arrival_ns=5 * MS)
    assert fusion.release(now_ns=10 * MS) == []
    (frame,) = fusion.release(now_ns=17 * MS)
    assert frame.tracker_stamp_ns == 0 and not frame.tracker_stale


def test_stale_tracker_gives_nan_tracker_channels_not_invented_data():
    fusion = NearestFrameFusion(stale_timeout_s=0.05, max_wait_s=0.0)
    fusion.add_tracker(0, tracker_values(0))
    fusion.add_glove(200 * MS, np.full(22, 7.0), arrival_ns=200 * MS)
    (frame,) = fusion.release(now_ns=200 * MS)
    assert frame.tracker_stale
    assert np.all(np.isnan(frame.channels[:6]))
    assert np.all(frame.channels[6:] == 7.0)
    assert fusion.counters()["stale"] == 1


def test_no_tracker_at_all_is_stale():
    fusion = NearestFrameFusion(max_wait_s=0.0)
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
    fusion = NearestFrameFusion()
    assert feed(fusion) is False
    assert fusion.counters()[reason] == 1
    assert fusion.pending == 0


def test_out_of_order_frames_are_dropped_and_counted():
    fusion = NearestFrameFusion()
    assert fusion.add_glove(10, np.zeros(22), 10)
    assert not fusion.add_glove(10, np.zeros(22), 11)
    assert not fusion.add_glove(5, np.zeros(22), 12)
    assert fusion.add_tracker(10, tracker_values(10))
    assert not fusion.add_tracker(9, tracker_values(9))
    counters = fusion.counters()
    assert counters["glove_out_of_order"] == 2 and counters["tracker_out_of_order"] == 1
