"""When the simulated arm's control loop may slow down (gesture_hri.robot.idle_rate; no ROS)."""
import pytest

from gesture_hri.robot.idle_rate import IdleRate


def test_idle_only_after_the_quiet_time_and_once():
    rate = IdleRate(after_s=0.5)
    changes = [rate.observe(t * 0.004, quiet=True) for t in range(200)]  # 0.8 s of quiet periods at 250 Hz
    assert changes.count(True) == 1 and changes.count(False) == 0
    assert changes.index(True) == 125  # the first period 0.5 s after the quiet began
    assert rate.idle


def test_something_moving_ends_idle_and_restarts_the_quiet_time():
    rate = IdleRate(after_s=0.5)
    rate.observe(0.0, True)
    assert rate.observe(0.6, True) is True
    assert rate.observe(0.62, False) is False and not rate.idle
    assert rate.observe(0.64, False) is None  # already at full rate
    assert rate.observe(0.66, True) is None and rate.observe(1.1, True) is None  # quiet again from 0.66 s only
    assert rate.observe(1.17, True) is True


def test_wake_says_whether_it_was_idle_and_restarts_the_quiet_time():
    rate = IdleRate(after_s=0.5)
    assert rate.wake() is False
    rate.observe(0.0, True)
    assert rate.observe(0.5, True) is True
    assert rate.wake() is True and not rate.idle
    assert rate.observe(0.9, True) is None  # the quiet time starts over after an input
    assert rate.observe(1.41, True) is True


def test_after_s_is_checked():
    with pytest.raises(ValueError):
        IdleRate(after_s=-1.0)
