"""Jog controller core (no ROS, no pybullet): directions, frames, tracking, limits, stale and bad commands."""
import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gesture_hri.robot.jog_controller import JogCommand, JogController, JogParameters, validate_command
from gesture_hri.robot.model import load_robot
from gesture_hri.robot.rejections import RejectionCounter
from gesture_hri.robot.status import MOVEIT_SERVO_NEAREST, STATUS_TEXT, ServoCode

DT = 0.004
BASE, TOOL = "lbr_iiwa_link_0", "tool0"


@pytest.fixture(scope="module")
def model():
    return load_robot()


def run(controller, twist, frame, steps, start=0.0):
    """Stream one twist for ``steps`` periods; return the JogSteps."""
    out = []
    for k in range(steps):
        now = start + k * DT
        out.append(controller.step(JogCommand(np.array(twist[:3], float), np.array(twist[3:], float), frame, now),
                                   now, DT))
    return out


def test_status_codes_match_the_message_constants():
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "msg_defs/gesture_hri_msgs/msg/ServoStatus.msg").read_text()
    for code in ServoCode:
        assert f"int8 {code.name} = {code.value}" in text
        assert STATUS_TEXT[code] and code in MOVEIT_SERVO_NEAREST
    assert "like MoveIt" not in text and "NOT MoveIt Servo's" in text


@pytest.mark.parametrize("frame", [BASE, TOOL])
@pytest.mark.parametrize("axis", range(6))
def test_each_jog_moves_along_its_axis_in_its_frame_and_tracks_within_5_percent(model, frame, axis):
    controller = JogController(model)
    start = controller.tool_pose.copy()
    twist = np.zeros(6)
    twist[axis] = 0.1 if axis < 3 else 0.5
    steps = run(controller, twist, frame, 150)
    end = controller.tool_pose
    rotation = start.rotation if frame == TOOL else np.eye(3)
    expected = rotation @ twist[:3] if axis < 3 else rotation @ twist[3:]
    if axis < 3:
        moved = end.translation - start.translation
    else:
        moved = pin.log3(end.rotation @ start.rotation.T)
    assert moved @ expected / np.linalg.norm(expected) > 0.9 * np.linalg.norm(moved)
    assert np.linalg.norm(moved) > 0.5 * 150 * DT * np.linalg.norm(expected)
    # steady state (after the acceleration ramp): achieved tool velocity from forward kinematics
    before = model.tool_pose(steps[100].q)
    after = model.tool_pose(steps[101].q)
    achieved = np.concatenate([(after.translation - before.translation) / DT,
                               pin.log3(after.rotation @ before.rotation.T) / DT])
    commanded = np.concatenate([rotation @ twist[:3], rotation @ twist[3:]])
    assert np.linalg.norm(achieved - commanded) <= 0.05 * np.linalg.norm(commanded)
    assert all(s.code == ServoCode.NO_WARNING for s in steps)


def test_stale_command_halts_within_100ms_of_going_stale(model):
    params = JogParameters()
    controller = JogController(model, params)
    command = JogCommand(np.array([0.2, 0.0, 0.0]), np.zeros(3), BASE, 0.0)
    now = 0.0
    for _ in range(100):  # the command is re-sent (fresh stamp) for 0.4 s
        command.stamp = now
        controller.step(command, now, DT)
        now += DT
    last_command = now - DT
    codes, moving_until = [], None
    for _ in range(100):  # then no new command
        step = controller.step(command, now, DT)
        codes.append(step.code)
        if np.any(step.qdot):
            moving_until = now
        now += DT
    stale_at = last_command + params.incoming_command_timeout
    assert ServoCode.STALE_COMMAND in codes
    assert moving_until - stale_at <= 0.1
    assert np.all(controller.step(command, now, DT).qdot == 0)


def test_old_stamp_is_stale_and_does_not_move(model):
    controller = JogController(model)
    q0 = controller.q.copy()
    steps = [controller.step(JogCommand(np.array([0.1, 0, 0]), np.zeros(3), BASE, 0.0), 1.0 + k * DT, DT)
             for k in range(20)]
    assert all(s.code == ServoCode.STALE_COMMAND for s in steps)
    np.testing.assert_array_equal(controller.q, q0)


@pytest.mark.parametrize("linear, angular, frame, stamp, fragment, cause", [
    ([np.nan, 0, 0], [0, 0, 0], BASE, 0.0, "NaN", "not_finite"),
    ([0, 0, 0], [0, np.inf, 0], BASE, 0.0, "NaN", "not_finite"),
    ([0.1, 0, 0], [0, 0, 0], "world", 0.0, "unknown frame_id", "unknown_frame"),
    ([50.0, 0, 0], [0, 0, 0], BASE, 0.0, "reject_linear_speed", "too_fast"),
    ([0, 0, 0], [0, 0, 100.0], TOOL, 0.0, "reject_angular_speed", "too_fast"),
    ([0.1, 0, 0], [0, 0, 0], BASE, 5.0, "future", "future_stamp"),
    ([0.1, 0, 0], [0, 0, 0], BASE, 3600.0, "future", "future_stamp"),
])
def test_bad_commands_are_rejected_and_the_robot_stays_still(model, linear, angular, frame, stamp, fragment, cause):
    controller = JogController(model)
    q0 = controller.q.copy()
    command = JogCommand(np.array(linear, float), np.array(angular, float), frame, stamp)
    check = validate_command(command, controller.params, 0.0)
    assert check.code == ServoCode.INVALID_COMMAND and fragment in check.message and check.cause == cause
    for k in range(25):
        step = controller.step(command, k * DT, DT)
        assert step.code == ServoCode.INVALID_COMMAND
    np.testing.assert_array_equal(controller.q, q0)


def test_ancient_stamp_is_stale_with_a_cause_that_holds_no_value():
    checks = [validate_command(JogCommand(np.array([0.1, 0, 0]), np.zeros(3), BASE, stamp), JogParameters(), 1.7e9)
              for stamp in (0.0, 1.0, 1.7e9 - 3600)]
    assert {(c.code, c.cause) for c in checks} == {(ServoCode.STALE_COMMAND, "old_stamp")}


def test_a_lowered_speed_limit_holds_from_the_next_control_period(model):
    controller = JogController(model)
    steps = run(controller, [0, 0.2, 0, 0, 0, 0.8], BASE, 100)
    assert np.linalg.norm(steps[-1].twist[:3]) == pytest.approx(0.2, rel=0.02)
    controller.params = dataclasses.replace(controller.params, max_linear_speed=0.02, max_angular_speed=0.1)
    before = controller.tool_pose.copy()
    steps = run(controller, [0, 0.2, 0, 0, 0, 0.8], BASE, 50, start=100 * DT)
    after = model.tool_pose(steps[0].q)
    # the very first period after the change: commanded and achieved (forward kinematics) speeds
    assert np.linalg.norm(steps[0].twist[:3]) <= 0.02 + 1e-9 and np.linalg.norm(steps[0].twist[3:]) <= 0.1 + 1e-9
    assert np.linalg.norm(after.translation - before.translation) / DT <= 0.02 * 1.01
    assert np.linalg.norm(pin.log3(after.rotation @ before.rotation.T)) / DT <= 0.1 * 1.01
    assert all(np.linalg.norm(s.twist[:3]) <= 0.02 + 1e-9 for s in steps)
    assert np.linalg.norm(steps[-1].twist[:3]) == pytest.approx(0.02, rel=0.02)  # still moving, at the new limit


def test_a_new_workspace_box_applies_at_once(model):
    controller = JogController(model)
    z = controller.tool_pose.translation[2]
    low = list(controller.params.workspace_min)
    low[2] = z - 0.01
    controller.params = dataclasses.replace(controller.params, workspace_min=tuple(low))
    steps = run(controller, [0, 0, -0.1, 0, 0, 0], BASE, 300)
    assert steps[-1].code == ServoCode.HALT_FOR_WORKSPACE
    assert controller.tool_pose.translation[2] >= z - 0.01 - 1e-9


def test_speed_is_clamped_to_the_maximum(model):
    controller = JogController(model)
    steps = run(controller, [1.5, 0, 0, 0, 0, 0], BASE, 60)
    assert np.linalg.norm(steps[-1].twist[:3]) == pytest.approx(controller.params.max_linear_speed, rel=0.02)


def test_singularity_decelerates_then_halts_and_allows_the_way_back(model):
    controller = JogController(model)
    steps = run(controller, [0.25, 0, 0, 0, 0, 0], BASE, 500)
    codes = [s.code for s in steps]
    first_slow = codes.index(ServoCode.DECELERATE_FOR_SINGULARITY)
    first_halt = codes.index(ServoCode.HALT_FOR_SINGULARITY)
    assert 0 < first_slow < first_halt
    assert all(np.all(s.qdot == 0) for s in steps[first_halt + 5:])
    assert max(s.condition for s in steps) < controller.params.hard_stop_singularity_threshold
    back = run(controller, [-0.1, 0, 0, 0, 0, 0], BASE, 50, start=10.0)
    assert back[-1].code in (ServoCode.NO_WARNING, ServoCode.DECELERATE_FOR_SINGULARITY)
    assert np.any(back[-1].qdot)


def test_joint_limit_decelerates_then_halts_at_the_margin(model):
    controller = JogController(model)
    steps = run(controller, [0, 0, 0, 0, 0, 1.0], TOOL, 1400)
    codes = [s.code for s in steps]
    assert ServoCode.DECELERATE_FOR_JOINT_LIMIT in codes
    assert codes[-1] == ServoCode.HALT_FOR_JOINT_LIMIT
    margin = controller.params.joint_limit_margin
    assert np.all(controller.q <= model.upper - margin + 1e-9) and np.all(controller.q >= model.lower + margin - 1e-9)
    assert np.min(np.minimum(model.upper - controller.q, controller.q - model.lower)) < margin + 0.01


def test_workspace_box_stops_the_tool_at_the_wall(model):
    controller = JogController(model)
    steps = run(controller, [0, 0, -0.25, 0, 0, 0], BASE, 600)
    assert steps[-1].code == ServoCode.HALT_FOR_WORKSPACE
    z = controller.tool_pose.translation[2]
    assert controller.params.workspace_min[2] - 1e-9 <= z < controller.params.workspace_min[2] + 0.005


def test_the_controller_is_deterministic(model):
    a, b = JogController(model), JogController(model)
    for controller in (a, b):
        run(controller, [0.1, -0.05, 0.02, 0.2, 0.0, -0.3], TOOL, 200)
    np.testing.assert_array_equal(a.q, b.q)


def test_alternative_robot_from_example_robot_data_jogs():
    panda = load_robot("panda")
    controller = JogController(panda, JogParameters(base_frame=panda.base_link))
    start = controller.tool_pose.translation.copy()
    run(controller, [0, 0.1, 0, 0, 0, 0], panda.base_link, 100)
    assert controller.tool_pose.translation[1] - start[1] > 0.02


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="workspace_min"):
        JogParameters(workspace_min=(1, 0, 0), workspace_max=(0, 1, 1))
    with pytest.raises(ValueError, match="singularity"):
        JogParameters(lower_singularity_threshold=40.0)
    for kwargs, fragment in [({"reject_linear_speed": 0.1}, "at least max_linear_speed"),
                             ({"max_linear_speed": 0.0}, "max_linear_speed"),
                             ({"max_angular_speed": float("nan")}, "max_angular_speed"),
                             ({"linear_acceleration": float("inf")}, "finite"),
                             ({"joint_limit_margin": -0.1}, "joint_limit_margin"),
                             ({"base_frame": "tool0"}, "different"),
                             ({"tool_frame": ""}, "non-empty")]:
        with pytest.raises(ValueError, match=fragment):
            JogParameters(**kwargs)


def test_rejections_are_counted_by_cause_and_logged_once_per_period():
    counter = RejectionCounter(period=1.0)
    lines = [(t, cause, counter.add(cause, t)) for t in (k / 100 for k in range(200)) for cause in ("future_stamp",)]
    lines.append((0.5, "unknown_frame", counter.add("unknown_frame", 0.5)))
    logged = [(t, cause, n) for t, cause, n in lines if n is not None]
    assert [(cause, n) for _, cause, n in logged] == [("future_stamp", 1), ("future_stamp", 100), ("unknown_frame", 1)]
    assert counter.totals == {"future_stamp": 200, "unknown_frame": 1}
    assert counter.summary() == "future_stamp 200, unknown_frame 1"


_component = st.one_of(st.floats(-3, 3), st.sampled_from([0.0, 0.25, -0.25, 1.0, -1.0, np.nan, np.inf, 1e6]))
_command = st.tuples(st.lists(_component, min_size=6, max_size=6), st.sampled_from([BASE, TOOL, BASE, TOOL, "map", ""]),
                     st.integers(1, 150), st.sampled_from([0.0, 0.0, 0.0, -0.5, 0.3]))


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(commands=st.lists(_command, min_size=1, max_size=8), start=st.integers(0, 2**31 - 1))
def test_no_limit_violation_for_random_and_adversarial_commands(model, commands, start):
    rng = np.random.default_rng(start)
    params = JogParameters()
    # a random start inside the joint limits with the tool inside the workspace box
    for _ in range(200):
        q0 = model.home + rng.uniform(-0.6, 0.6, model.nq)
        q0 = np.clip(q0, model.lower + params.joint_limit_margin, model.upper - params.joint_limit_margin)
        p = model.tool_pose(q0).translation
        if np.all(p > params.workspace_min) and np.all(p < params.workspace_max):
            break
    else:
        q0 = model.home
    controller = JogController(model, params, q0=q0)
    now = 0.0
    for twist, frame, steps, stamp_offset in commands:
        for _ in range(steps):
            q_before, speed_before = controller.q.copy(), np.linalg.norm(controller.twist)
            command = JogCommand(np.array(twist[:3]), np.array(twist[3:]), frame, now + stamp_offset)
            step = controller.step(command, now, DT)
            now += DT
            assert np.all(step.q >= model.lower) and np.all(step.q <= model.upper)
            assert np.all(np.abs(step.q - q_before) <= model.max_velocity * DT * (1 + 1e-9))
            p = controller.tool_pose.translation
            assert np.all(p >= np.asarray(params.workspace_min) - 1e-9)
            assert np.all(p <= np.asarray(params.workspace_max) + 1e-9)
            if step.code in (ServoCode.INVALID_COMMAND, ServoCode.STALE_COMMAND):
                assert np.linalg.norm(step.twist) <= speed_before + 1e-9  # halting, never speeding up


class AlwaysSolving(JogController):
    """The controller without its shortcut for a still arm: every period goes through the whole pipeline."""

    def _holds(self, target) -> bool:
        return False


_still_or_moving = st.tuples(st.sampled_from([[0.0] * 6, [0.0] * 6, [0.1, 0.0, -0.05, 0.0, 0.2, 0.0],
                                              [0.0, 0.0, 0.0, np.nan, 0.0, 0.0]]),
                             st.sampled_from([BASE, TOOL]), st.integers(1, 60), st.sampled_from([0.0, -0.5]))


@settings(max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(commands=st.lists(_still_or_moving, min_size=2, max_size=8))
def test_the_still_arm_shortcut_gives_what_the_whole_pipeline_gives(model, commands):
    fast, full = JogController(model), AlwaysSolving(model)
    now = 0.0
    for twist, frame, steps, stamp_offset in commands:
        for _ in range(steps):
            command = JogCommand(np.array(twist[:3]), np.array(twist[3:]), frame, now + stamp_offset)
            a, b = fast.step(command, now, DT), full.step(command, now, DT)
            now += DT
            assert (a.code, a.message, a.flags) == (b.code, b.message, b.flags)
            np.testing.assert_array_equal(a.q, b.q)
            np.testing.assert_array_equal(a.qdot, b.qdot)
            np.testing.assert_array_equal(a.twist, b.twist)
            assert a.condition == pytest.approx(b.condition, rel=1e-12)
