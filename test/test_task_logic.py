"""Task manager logic (no ROS): mapping, hold time, stop, confirmation, joystick, targets; breakfast in-process."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gesture_hri.robot.jog_controller import JogCommand, JogParameters, validate_command
from gesture_hri.robot.status import ServoCode
from gesture_hri.robot.task_logic import (AWAIT_CONFIRM, COMMANDS, DEFAULT_GESTURES, GOTO, IDLE, JOG, JOYSTICK,
                                          TaskConfig, TaskLogic)

BASE, TOOL = "lbr_iiwa_link_0", "tool0"
LABEL = {command: labels[0] for command, labels in DEFAULT_GESTURES.items()}


@pytest.mark.parametrize("command", [c for c in COMMANDS if c.startswith(("jog_", "rotate_"))])
def test_each_jog_gesture_streams_its_axis_in_its_frame(command):
    logic = TaskLogic()
    logic.on_decision(LABEL[command], 0.0)
    twist = logic.twist(0.01)
    vector = np.concatenate([twist.linear, twist.angular])
    axis = "xyz".index(command.split("_")[1]) + (3 if command.startswith("rotate") else 0)
    sign = 1 if command.endswith("pos") else -1
    expected = np.zeros(6)
    expected[axis] = sign * (logic.config.linear_speed if axis < 3 else logic.config.angular_speed)
    np.testing.assert_allclose(vector, expected)
    assert twist.frame == (BASE if axis < 3 else TOOL)
    assert logic.mode == JOG and logic.last_command == command


def test_jog_lasts_the_hold_time_renewed_by_the_same_gesture_then_pauses():
    config = TaskConfig(jog_hold_time=0.5, stop_messages=2)
    logic = TaskLogic(config)
    logic.on_decision(LABEL["jog_x_pos"], 0.0)
    logic.on_decision(LABEL["jog_x_pos"], 0.4)
    assert logic.twist(0.8).linear[0] > 0           # renewed at 0.4 -> active until 0.9
    zeros = [logic.twist(0.95), logic.twist(0.97)]
    assert all(z is not None and not np.any(z.linear) and not np.any(z.angular) for z in zeros)
    assert logic.twist(0.99) is None and logic.mode == IDLE


def test_stop_is_immediate_and_another_gesture_ends_the_jog():
    logic = TaskLogic()
    logic.on_decision(LABEL["jog_z_pos"], 0.0)
    result = logic.on_decision(LABEL["stop"], 0.1)
    assert result.command == "stop" and logic.mode == IDLE
    assert not np.any(logic.twist(0.1).linear)
    logic.on_decision(LABEL["jog_z_pos"], 0.2)
    logic.on_decision("SG24", 0.3)                   # unmapped gesture: pause
    assert logic.mode == IDLE and not np.any(logic.twist(0.3).linear)


def test_risky_commands_wait_for_the_confirmation_gesture():
    logic = TaskLogic()
    result = logic.on_decision(LABEL["gripper_close"], 0.0)
    assert result.gripper_close is None and logic.mode == AWAIT_CONFIRM and logic.pending == "gripper_close"
    result = logic.on_decision(LABEL["confirm"], 0.5)
    assert result.gripper_close is True and logic.pending == "" and logic.mode == IDLE
    # another gesture cancels; a late confirmation does nothing
    logic.on_decision(LABEL["gripper_open"], 1.0)
    logic.on_decision(LABEL["jog_x_pos"], 1.1)
    assert logic.pending == "" and logic.on_decision(LABEL["confirm"], 1.2).gripper_close is None
    logic.on_decision(LABEL["gripper_open"], 2.0)
    assert logic.on_decision(LABEL["confirm"], 2.0 + logic.config.confirm_timeout + 0.1).gripper_close is None
    assert logic.mode == IDLE


def test_without_configured_validation_the_gripper_acts_at_once():
    logic = TaskLogic(TaskConfig(confirm_commands=()))
    assert logic.on_decision(LABEL["gripper_open"], 0.0).gripper_close is False


def test_joystick_velocity_follows_the_hand_displacement_with_deadband_and_limit():
    config = TaskConfig(joystick_gain=0.01, joystick_deadband=1.0, joystick_max_speed=0.1,
                        joystick_axes=(0, -1, 0, 1, 0, 0, 0, 0, 1))
    logic = TaskLogic(config)
    logic.on_hand_frame([10.0, 20.0, 30.0], 0.0)
    logic.on_decision(LABEL["joystick"], 0.0)
    assert logic.mode == JOYSTICK
    logic.on_hand_frame([10.5, 20.0, 30.0], 0.02)
    assert not np.any(logic.twist(0.02).linear)          # inside the deadband
    logic.on_hand_frame([15.0, 20.0, 30.0], 0.04)        # +5 cm on hand x -> +y on the robot
    np.testing.assert_allclose(logic.twist(0.04).linear, [0.0, 0.04, 0.0], atol=1e-12)
    logic.on_hand_frame([10.0, 20.0, 90.0], 0.06)
    assert np.linalg.norm(logic.twist(0.06).linear) == pytest.approx(0.1)
    assert not np.any(logic.twist(0.5).linear)           # hand data stale -> pause
    logic.on_hand_frame([np.nan, 0, 0], 0.6)
    assert not np.any(logic.twist(0.6).linear)


def test_save_and_go_to_a_target():
    logic = TaskLogic(TaskConfig(confirm_commands=()))
    logic.on_tool_pose([0.5, 0.0, 0.3], [0, 0, 0, 1])
    logic.on_decision(LABEL["save_target"], 0.0)
    assert logic.state()["saved_targets"] == ["target_1"]
    logic.on_tool_pose([0.6, 0.1, 0.3], [0, 0, 0, 1])
    logic.on_decision(LABEL["goto_target"], 0.1)
    twist = logic.twist(0.1)
    assert logic.mode == GOTO and twist.frame == BASE
    assert twist.linear[0] < 0 and twist.linear[1] < 0
    assert np.linalg.norm(twist.linear) <= logic.config.linear_speed + 1e-12
    logic.on_tool_pose([0.5005, 0.0, 0.3], [0, 0, 0, 1])
    assert not np.any(logic.twist(0.2).linear) and logic.mode == IDLE


@pytest.mark.parametrize("kwargs, fragment", [
    ({"gestures": {"stop": ("SG1",), "jog_x_pos": ("SG1",)}}, "mapped to both"),
    ({"gestures": {"fly": ("SG1",)}}, "unknown commands"),
    ({"linear_speed": 0.5}, "robot's limit"),
    ({"confirm_commands": ("stop",)}, "confirm_commands"),
    ({"angular_frame": "world"}, "angular_frame"),
    ({"jog_hold_time": -1.0}, "jog_hold_time must be > 0"),
    ({"goto_gain": float("nan")}, "goto_gain must be a finite number"),
    ({"stop_messages": -1}, "stop_messages"),
    ({"joystick_axes": (1.0,) * 8 + (float("inf"),)}, "joystick_axes"),
    ({"max_linear_speed": 0.0, "linear_speed": 0.0}, "max_linear_speed"),
    ({"tool_frame": "lbr_iiwa_link_0"}, "different"),
])
def test_bad_configuration_is_refused(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        TaskConfig(**kwargs)


def test_a_new_configuration_applies_to_the_next_twist_and_decision():
    logic = TaskLogic(TaskConfig(confirm_commands=()))
    logic.on_decision(LABEL["jog_y_pos"], 0.0)
    assert logic.twist(0.01).linear[1] == pytest.approx(0.05)
    gestures = dict(DEFAULT_GESTURES, jog_y_pos=("SG20",), jog_y_neg=("SG5",))
    logic.configure(TaskConfig(confirm_commands=(), linear_speed=0.12, gestures=gestures))
    assert logic.twist(0.02).linear[1] == pytest.approx(0.12)     # the running jog, at the new speed
    logic.on_decision("SG20", 0.03)                                 # the new label of jog_y_pos
    assert logic.mode == JOG and logic.last_command == "jog_y_pos"
    logic.on_decision(LABEL["jog_y_pos"], 0.04)                     # the old label is unmapped now: pause
    assert logic.mode == IDLE


def test_shipped_parameter_files_agree_with_the_servos_frames_and_limits():
    """params/iiwa_sim.yaml states the servo's frames and limits as its code does; task_manager's jog speeds fit."""
    from gesture_hri.online.params_file import read_node_parameters, shipped_params_file
    from gesture_hri.robot.servo_interface import DEFAULT, SHARED_NAMES

    servo = read_node_parameters(shipped_params_file("iiwa_sim.yaml"), "iiwa_sim")
    assert {name: servo[name] for name in SHARED_NAMES} == {name: getattr(DEFAULT, name) for name in SHARED_NAMES}
    task = read_node_parameters(shipped_params_file("task_manager.yaml"), "task_manager")
    assert not set(SHARED_NAMES) & set(task), "the servo owns frames and limits: task_manager must not declare them"
    assert 0 < task["linear_speed"] <= DEFAULT.max_linear_speed
    assert 0 < task["angular_speed"] <= DEFAULT.max_angular_speed


_labels = st.sampled_from(sorted(set(LABEL.values())) + ["SG20", ""])


@settings(max_examples=40, deadline=None, derandomize=True)
@given(events=st.lists(st.tuples(st.floats(0.0, 0.5), _labels,
                                 st.lists(st.one_of(st.floats(-1e4, 1e4), st.just(float("nan"))), min_size=3, max_size=3)),
                       min_size=1, max_size=30))
def test_never_sends_a_command_the_robot_would_reject(events):
    logic = TaskLogic(TaskConfig(linear_speed=0.25, angular_speed=1.0, joystick_gain=1.0, joystick_max_speed=0.25))
    robot = JogParameters()
    now = 0.0
    for delay, label, hand in events:
        now += delay
        logic.on_hand_frame(hand, now)
        logic.on_tool_pose(np.asarray(hand) * 1e-3, [0, 0, 0, 1])
        logic.on_decision(label, now)
        for k in range(5):
            twist = logic.twist(now + 0.02 * k)
            if twist is not None:
                command = JogCommand(twist.linear, twist.angular, twist.frame, now + 0.02 * k)
                assert validate_command(command, robot, now + 0.02 * k)[0] == ServoCode.NO_WARNING
                assert np.linalg.norm(twist.linear) <= robot.max_linear_speed + 1e-9
                assert np.linalg.norm(twist.angular) <= robot.max_angular_speed + 1e-9


def test_breakfast_scenario_in_process_ends_in_the_expected_state():
    from gesture_hri.robot.breakfast import simulate_breakfast

    report, elapsed, counts = simulate_breakfast(task_config=TaskConfig(linear_speed=0.2, angular_speed=1.0),
                                                 max_time=60.0)
    assert report.passed, (report.checks, report.values)
    assert report.values["max_pour_tilt_deg"] > 90
    assert elapsed < 60.0
    assert counts.get("INVALID_COMMAND", 0) == 0
