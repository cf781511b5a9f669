"""Unit tests of the replay schedule (no ROS)."""
import time

import pytest

from gesture_hri.replay import ReplayClock, sleep_until


def test_rate_compresses_publication_times_but_keeps_stamp_spacing():
    clock = ReplayClock(t0_ns=1_000, start_wall_ns=10_000_000_000, rate=4.0)
    assert clock.due_ns(1_000) == 10_000_000_000
    assert clock.due_ns(1_000 + 4_000_000) == 10_000_000_000 + 1_000_000
    assert clock.out_stamp_ns(1_000 + 4_000_000) - clock.out_stamp_ns(1_000) == 4_000_000


def test_looped_clock_continues_stamps_and_wall_time_monotonically():
    clock = ReplayClock(t0_ns=0, start_wall_ns=0, rate=2.0)
    nxt = clock.next_loop(loop_ns=1_000_000_000)
    assert nxt.due_ns(0) == 500_000_000  # half the recorded time at rate 2
    assert nxt.out_stamp_ns(0) == 1_000_000_000  # stamps advance by the recorded time
    assert nxt.out_stamp_ns(999_000_000) > clock.out_stamp_ns(999_000_000)


def test_invalid_rate_is_rejected():
    with pytest.raises(ValueError, match="rate"):
        ReplayClock(0, 0, rate=0.0)


def test_sleep_until_waits_and_can_be_stopped():
    target = time.time_ns() + 20_000_000
    assert sleep_until(target)
    assert time.time_ns() >= target
    assert not sleep_until(time.time_ns() + 10_000_000_000, stop=lambda: True)
