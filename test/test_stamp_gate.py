"""Unit tests of the stamp gate and the per-cause drop log (no ROS graph)."""
import pytest

from gesture_hri.stamp_gate import ADMITTED, FUTURE, OUT_OF_ORDER, RESYNC, StampGate, StampLimits

S = 10**9
MS = 10**6


def test_interleaved_future_stamps_are_rejected_one_by_one_without_resync():
    gate = StampGate(StampLimits(max_future_s=1.0, resync_frames=2))
    now = 1000 * S
    verdicts = []
    for i in range(20):
        verdicts.append(gate.admit(now + i * 10 * MS, now + i * 10 * MS))
        verdicts.append(gate.admit(now + 3600 * S, now + i * 10 * MS))  # every other frame an hour ahead
    assert verdicts == [ADMITTED, FUTURE] * 20
    assert gate.last_ns == now + 190 * MS


def test_a_stream_consistently_ahead_of_the_clock_is_adopted_after_resync_frames():
    gate = StampGate(StampLimits(max_future_s=1.0, resync_frames=3))
    now, ahead = 1000 * S, 5 * S  # e.g. a sensor clock 5 s ahead, or a node started in the middle of a fast replay
    verdicts = [gate.admit(now + ahead + i * 10 * MS, now + i * 10 * MS) for i in range(8)]
    assert verdicts == [FUTURE] * 3 + [RESYNC] + [ADMITTED] * 4


def test_horizon_follows_the_stream_progress_when_it_runs_ahead_of_the_clock():
    gate = StampGate(StampLimits(max_future_s=1.0))
    assert gate.admit(0, 0) == ADMITTED
    assert gate.horizon_ns(500 * MS) == 1500 * MS  # clock time, or progress since the last frame, + 1 s
    assert gate.admit(1400 * MS, 500 * MS) == ADMITTED  # e.g. a replay at rate 3
    assert gate.horizon_ns(600 * MS) == 2500 * MS
    assert gate.admit(4 * S, 600 * MS) == FUTURE
    assert gate.admit(1400 * MS, 600 * MS) == OUT_OF_ORDER


@pytest.mark.parametrize("kwargs", [{"max_future_s": 0.0}, {"resync_frames": 0}])
def test_bad_limits_are_refused(kwargs):
    with pytest.raises(ValueError):
        StampLimits(**kwargs)


class FakeLogger:
    def __init__(self):
        self.lines = []

    def warning(self, line):
        self.lines.append(line)


def test_drop_log_throttles_per_cause_not_per_call_site():
    from gesture_hri.ros.bad_input import DropLog

    t = [0.0]
    log = DropLog(FakeLogger(), period_s=5.0, clock=lambda: t[0])
    for _ in range(100):
        log.drop("glove_nan", "a NaN glove frame")
    log.drop("tracker_future", "a tracker pose an hour ahead")  # not hidden by the flood of another cause
    t[0] = 6.0
    log.drop("glove_nan", "a NaN glove frame")
    assert log.logger.lines == [
        "dropped a NaN glove frame [glove_nan]",
        "dropped a tracker pose an hour ahead [tracker_future]",
        "dropped a NaN glove frame [glove_nan] (99 more since the last report)",
    ]
    assert log.counts == {"glove_nan": 101, "tracker_future": 1}
    formatted = []
    for _ in range(50):  # a lazy message is formatted only when it is logged
        log.warn("late", lambda: formatted.append(1) or "a late frame")
    assert len(formatted) == 1 and log.logger.lines[-1] == "a late frame [late]"


def test_only_rejected_stamps_that_follow_one_another_resynchronise():
    gate = StampGate(StampLimits(max_future_s=1.0, resync_frames=2))
    now = 1000 * S
    assert gate.admit(now, now) == ADMITTED
    # bad stamps all over the place never add up to a resynchronisation ...
    scattered = [now + 3600 * S, now - 60 * S, now + 7200 * S, now - 120 * S, now + 3600 * S]
    assert [gate.admit(s, now) for s in scattered] == [FUTURE, OUT_OF_ORDER, FUTURE, OUT_OF_ORDER, FUTURE]
    # ... a stream that goes on from a new stamp does, after resync_frames of its frames
    assert [gate.admit(now - 60 * S + i * 10 * MS, now + i * 10 * MS) for i in range(4)] == [
        OUT_OF_ORDER, OUT_OF_ORDER, RESYNC, ADMITTED]


def test_sparse_samples_of_a_fast_replay_are_admitted_by_an_order_only_gate():
    """Static samples seconds apart, replayed at rate 5: with the clock they would all be 'future' (the stream
    runs ahead of it by 4 x the replay's age, and a gap of seconds outruns the progress term)."""
    rate, stamps = 5.0, [int(t * S) for t in (1.5, 4.0, 6.2, 9.0, 12.5, 15.1)]
    arrivals = [int(s / rate) for s in stamps]
    with_clock = StampGate(StampLimits(max_future_s=1.0, resync_frames=3))
    assert FUTURE in [with_clock.admit(s, a) for s, a in zip(stamps, arrivals)]
    order_only = StampGate(StampLimits(max_future_s=1.0, resync_frames=3))
    assert [order_only.admit(s) for s in stamps] == [ADMITTED] * len(stamps)


def test_an_order_only_gate_resynchronises_on_sparse_samples_after_a_bad_future_stamp():
    gate = StampGate(StampLimits(max_future_s=1.0, resync_frames=3))
    assert gate.admit(10 * S) == ADMITTED
    assert gate.admit(3600 * S) == ADMITTED  # a bad stamp: nothing to check it against
    later = [int(t * S) for t in (13.0, 16.5, 19.0, 22.0, 25.0)]  # the real stream goes on, seconds apart
    assert [gate.admit(s) for s in later] == [OUT_OF_ORDER] * 3 + [RESYNC, ADMITTED]
    # isolated bad stamps out of order with each other never add up to a resynchronisation
    assert [gate.admit(s) for s in (24 * S, 23 * S, 24 * S, 23 * S)] == [OUT_OF_ORDER] * 4
    assert gate.admit(26 * S) == ADMITTED
