"""iiwa_sim and task_manager as separate processes (DDS on loopback, one domain per test).

Tests wait for events (a status, the robot being still), never for fixed times; how fast the
robot reacts (decision -> motion, stale -> halt, stop -> halt) is measured by bench/robot.py.
"""
import re
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from gesture_hri_msgs.msg import GestureDecision, ServoStatus, TaskState
from gesture_hri_msgs.srv import SaveImage
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String

from gesture_hri.robot.breakfast import BreakfastMonitor, BreakfastOperator, breakfast_script
from gesture_hri.robot.idle_rate import IDLE_AFTER_S
from gesture_hri.robot.jog_controller import JogCommand, JogController
from gesture_hri.robot.model import load_robot
from gesture_hri.robot.scene import BREAKFAST
from gesture_hri.robot.status import ServoCode
from gesture_hri.robot.task_logic import DEFAULT_GESTURES, TaskConfig
from gesture_hri.ros import qos
from gesture_hri.ros.time import from_ns, to_ns

pytestmark = pytest.mark.ros

BASE, TOOL = "lbr_iiwa_link_0", "tool0"
LABEL = {command: labels[0] for command, labels in DEFAULT_GESTURES.items()}
FAST_TASK = {"linear_speed": 0.2, "angular_speed": 1.0, "jog_hold_time": 0.4}


class Robot:
    """Test-side view of the simulated robot: latest messages and command helpers."""

    def __init__(self, probe):
        self.probe = probe
        self.poses = probe.collect(PoseStamped, "/tool_pose", qos.SENSOR)
        self.joints = probe.collect(JointState, "/joint_states", qos.SENSOR)
        self.status = probe.collect(ServoStatus, "/servo/status", qos.RELIABLE)
        self.grasped = probe.collect(String, "/gripper/grasped", qos.LATCHED)
        self.twist_pub = probe.node.create_publisher(TwistStamped, "/servo/twist_cmd", qos.RELIABLE)
        self.decision_pub = probe.node.create_publisher(GestureDecision, "/gesture/decision", qos.RELIABLE)

    def wait_ready(self, subscribers_of=("/servo/twist_cmd",)):
        assert self.probe.wait_for(lambda: len(self.poses) > 10, 40.0), "no /tool_pose from iiwa_sim"
        for topic in subscribers_of:
            assert self.probe.wait_for(lambda: self.probe.node.count_subscribers(topic) > 0, 20.0), topic

    def position(self):
        p = self.poses[-1][1].pose.position
        return np.array([p.x, p.y, p.z])

    def quaternion(self):
        o = self.poses[-1][1].pose.orientation
        return np.array([o.x, o.y, o.z, o.w])

    def codes_since(self, t_ns):
        return [m.code for t, m in list(self.status) if t >= t_ns]

    def send(self, linear, angular, frame, stamp_ns):
        msg = TwistStamped()
        msg.header.stamp = from_ns(stamp_ns)
        msg.header.frame_id = frame
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(v) for v in linear)
        msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z = (float(v) for v in angular)
        self.twist_pub.publish(msg)

    def stream(self, linear, angular, frame, duration, stamp_age=0.0, rate=50.0, until=None):
        """Send the command at ``rate`` for ``duration`` s of wall time (the stimulus), or until ``until()``.

        Returns whether ``until()`` became true (True without ``until``).
        """
        end = time.monotonic() + duration
        while time.monotonic() < end:
            if until is not None and until():
                return True
            self.send(linear, angular, frame, time.time_ns() - int(stamp_age * 1e9))
            time.sleep(1.0 / rate)  # pacing of the command stream
        return until is None or until()

    def decide(self, label):
        msg = GestureDecision(label=label, kind=GestureDecision.STATIC, score=1.0)
        msg.header.stamp = from_ns(time.time_ns())
        self.decision_pub.publish(msg)

    def halted_since(self, t_ns, n=5, eps=1e-6):
        """True when the last ``n`` joint states, all received after ``t_ns``, have zero velocity."""
        recent = [m for t, m in list(self.joints) if t >= t_ns][-n:]
        return len(recent) == n and all(np.max(np.abs(m.velocity)) <= eps for m in recent)

    def wait_halted(self, t_ns, timeout=10.0):
        return self.probe.wait_for(lambda: self.halted_since(t_ns), timeout)

    def wait_task_manager(self, states):
        """Until the task manager is up (its state published) and matched to our decision publisher."""
        assert self.probe.wait_for(lambda: self.probe.node.count_publishers("/servo/twist_cmd") > 1, 10.0)
        assert self.probe.wait_for(lambda: states and self.decision_pub.get_subscription_count() > 0, 20.0)

    def still_since(self, t_ns, eps=1e-6):
        """True when every joint state received after ``t_ns`` has zero velocity."""
        return all(np.max(np.abs(m.velocity)) <= eps for t, m in list(self.joints) if t >= t_ns)

    def last_motion_ns(self):
        moving = [t for t, m in list(self.joints) if np.max(np.abs(m.velocity)) > 1e-9]
        return moving[-1] if moving else None


def test_sim_jogs_in_base_and_tool_frame_halts_on_stale_rejects_bad_commands_and_saves_images(nodes, probe, tmp_path):
    nodes.start("iiwa_sim", "iiwa_sim")
    robot = Robot(probe)
    robot.wait_ready()
    rotation = Rotation.from_quat(robot.quaternion()).as_matrix()
    for linear, angular, frame, expected in [
        ([0.1, 0, 0], [0, 0, 0], BASE, np.array([1.0, 0, 0])),
        ([0, 0, -0.1], [0, 0, 0], BASE, np.array([0, 0, -1.0])),
        ([0, 0.1, 0], [0, 0, 0], TOOL, rotation[:, 1]),
        ([0, 0, 0.1], [0, 0, 0], TOOL, rotation[:, 2]),
    ]:
        start = robot.position()
        robot.stream(linear, angular, frame, 0.5)
        last_sent = time.time_ns()
        # stale: no new command -> the robot halts, and says why (how fast: bench/robot.py)
        assert robot.wait_halted(last_sent), f"still moving after the last command ({frame}, {linear})"
        assert ServoCode.STALE_COMMAND in robot.codes_since(last_sent)
        assert set(robot.codes_since(last_sent)) <= {ServoCode.NO_WARNING, ServoCode.STALE_COMMAND}
        moved = robot.position() - start
        assert moved @ expected > 0.9 * np.linalg.norm(moved) and np.linalg.norm(moved) > 0.02, (frame, moved)
    # rotation about the tool z axis keeps the tool point
    start, q_start = robot.position(), Rotation.from_quat(robot.quaternion())
    robot.stream([0, 0, 0], [0, 0, 0.5], TOOL, 0.5)
    assert robot.wait_halted(time.time_ns())
    turned = (q_start.inv() * Rotation.from_quat(robot.quaternion())).as_rotvec()
    assert turned[2] > 0.15 and abs(turned[0]) < 0.02 and abs(turned[1]) < 0.02
    assert np.linalg.norm(robot.position() - start) < 0.005
    # a stamp older than the timeout is stale: no motion
    t0 = time.time_ns()
    robot.stream([0.1, 0, 0], [0, 0, 0], BASE, 0.4, stamp_age=0.5)
    assert robot.still_since(t0) and set(robot.codes_since(t0)) == {ServoCode.STALE_COMMAND}
    # bad commands: status INVALID_COMMAND, a log line, no motion
    for linear, frame in [([float("nan"), 0, 0], BASE), ([0.1, 0, 0], "map"), ([100.0, 0, 0], TOOL)]:
        t0 = time.time_ns()
        robot.stream(linear, [0, 0, 0], frame, 0.2)
        assert probe.wait_for(lambda: ServoCode.INVALID_COMMAND in robot.codes_since(t0), 2.0), frame
        assert robot.still_since(t0)
    log = nodes.log("iiwa_sim")
    assert "rejected jog command" in log and "unknown frame_id 'map'" in log and "not finite" in log
    # image of the scene
    client = probe.node.create_client(SaveImage, "/save_image")
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(SaveImage.Request(path=str(tmp_path / "scene.png")))
    assert probe.wait_for(future.done, 10.0)
    assert future.result().success, future.result().message
    assert (tmp_path / "scene.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    nodes.assert_alive()
    # still, with no input, for longer than the idle delay (IDLE_AFTER_S, 0.5 s), by its own joint states
    # (at still_pose_rate): the loop slows to idle_rate
    quiet_from = time.time_ns()
    assert probe.wait_for(lambda: robot.still_since(quiet_from)
                          and any(t > quiet_from + 1.5 * IDLE_AFTER_S * 1e9 for t, _ in list(robot.joints)), 10.0)
    assert nodes.stop("iiwa_sim") == 0
    idle = re.search(r"(\d+) control periods in .*?, (\d+) of them at idle_rate", nodes.log("iiwa_sim"))
    assert idle and 0 < int(idle.group(2)) < int(idle.group(1)), nodes.log("iiwa_sim")[-2000:]


def test_sim_reports_joint_limit_singularity_and_workspace_halts(nodes, probe):
    home = load_robot().home.copy()
    home[6] = 2.7
    nodes.start("iiwa_sim", "iiwa_sim", params={"initial_positions": "[" + ",".join(map(str, home)) + "]"})
    robot = Robot(probe)
    robot.wait_ready()
    t0 = time.time_ns()

    def codes():  # STALE_COMMAND may interleave when the loaded test machine delays the command stream
        return [c for c in robot.codes_since(t0) if c != ServoCode.STALE_COMMAND]

    assert robot.stream([0.25, 0, 0], [0, 0, 0], BASE, 20.0, until=lambda: ServoCode.HALT_FOR_SINGULARITY in codes())
    assert ServoCode.DECELERATE_FOR_SINGULARITY in codes()
    # Once it has settled into the halt (the status may flip once at the threshold), the robot stays still
    # although the commands keep pushing toward the singularity (for 1 s more of streaming).
    robot.stream([0.25, 0, 0], [0, 0, 0], BASE, 1.0)
    assert codes()[-1] == ServoCode.HALT_FOR_SINGULARITY
    statuses = [(t, m.code) for t, m in list(robot.status) if t >= t0 and m.code != ServoCode.STALE_COMMAND]
    halted_at = max(t for (t, code), (_, before) in zip(statuses[1:], statuses)
                    if code == ServoCode.HALT_FOR_SINGULARITY and before != code)
    assert [m for t, m in list(robot.joints) if t > halted_at + int(0.05e9)], "no joint state after the halt"
    assert robot.still_since(halted_at + int(0.05e9))
    t0 = time.time_ns()
    assert robot.stream([-0.1, 0, -0.25], [0, 0, 0], BASE, 20.0,
                        until=lambda: ServoCode.HALT_FOR_WORKSPACE in codes())
    robot.stream([-0.1, 0, -0.25], [0, 0, 0], BASE, 0.5)  # pushing on at the boundary keeps it there
    assert codes()[-1] == ServoCode.HALT_FOR_WORKSPACE
    assert 0.03 - 1e-6 <= robot.position()[2] < 0.04
    t0 = time.time_ns()
    assert robot.stream([0, 0, 0], [0, 0, 1.0], TOOL, 20.0, until=lambda: ServoCode.HALT_FOR_JOINT_LIMIT in codes())
    assert ServoCode.DECELERATE_FOR_JOINT_LIMIT in codes()
    assert robot.wait_halted(time.time_ns())
    assert robot.joints[-1][1].position[6] <= 3.05432619099 - 0.05 + 1e-6
    nodes.assert_alive()


def param_cli(nodes, *args):
    """``gesture-hri param ARGS`` in its own process on the test's domain: (exit code, output)."""
    done = subprocess.run([sys.executable, "-m", "gesture_hri.cli.main", "param", *args], env=nodes.env,
                          capture_output=True, text=True, timeout=60)
    return done.returncode, done.stdout + done.stderr


def tool_speeds(model, joint_states, after_ns=0):
    """``(stamp_ns, linear m/s, angular rad/s)`` of the tool from each JointState stamped after ``after_ns``."""
    out = []
    for _, m in list(joint_states):
        if to_ns(m.header.stamp) > after_ns:
            twist = model.tool_jacobian(np.asarray(m.position))[1] @ np.asarray(m.velocity)
            out.append((to_ns(m.header.stamp), np.linalg.norm(twist[:3]), np.linalg.norm(twist[3:])))
    return out


def test_sim_obeys_a_lowered_speed_limit_within_one_control_period_and_refuses_bad_values(nodes, probe):
    model = load_robot()
    nodes.start("iiwa_sim", "iiwa_sim")
    robot = Robot(probe)
    robot.wait_ready()
    stop = threading.Event()

    def back_and_forth():  # 0.2 m/s along +-y, reversing every 0.4 s (the tool stays within 8 cm)
        k = 0
        while not stop.is_set():
            robot.send([0, 0.2 if (k // 20) % 2 == 0 else -0.2, 0], [0, 0, 0], BASE, time.time_ns())
            k += 1
            time.sleep(0.02)

    streamer = threading.Thread(target=back_and_forth, daemon=True)
    t0 = time.time_ns()
    streamer.start()
    try:
        assert probe.wait_for(lambda: any(v > 0.15 for _, v, _ in tool_speeds(model, robot.joints, t0)), 10.0)
        rc, out = param_cli(nodes, "set", "iiwa_sim", "max_linear_speed", "0.02")
        t_set = time.time_ns()  # the node has applied it: every control period stamped later obeys it
        assert rc == 0, out
        assert probe.wait_for(lambda: len(tool_speeds(model, robot.joints, t_set)) >= 100, 20.0)
    finally:
        stop.set()
        streamer.join(timeout=5.0)
    after = tool_speeds(model, robot.joints, t_set)
    # commanded tool speed of each period (J(q) qdot at the published q: within 1 % of the step's own)
    assert max(v for _, v, _ in after) <= 0.02 * 1.01, max(v for _, v, _ in after)
    assert max(v for _, v, _ in after) > 0.015  # still moving, at the new limit
    # achieved: path length of the published tool positions over their stamps
    poses = [(to_ns(m.header.stamp), np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z]))
             for _, m in list(robot.poses) if to_ns(m.header.stamp) > t_set]
    path = sum(np.linalg.norm(b[1] - a[1]) for a, b in zip(poses[:-1], poses[1:]))
    assert path / ((poses[-1][0] - poses[0][0]) * 1e-9) <= 0.02 * 1.01
    # refused with the reason; read-only refused; the value stays
    for args, reason in [(("max_linear_speed", "-1.0"), "out of range"),
                         (("reject_linear_speed", "0.01"), "must be at least max_linear_speed"),
                         (("max_linear_speed", "fast"), "Wrong parameter type"),
                         (("control_rate", "100.0"), "read-only"),
                         (("base_frame", "world"), "read-only")]:
        rc, out = param_cli(nodes, "set", "iiwa_sim", *args)
        assert rc == 1 and "refused" in out and reason in out, (args, out)
    assert param_cli(nodes, "get", "iiwa_sim", "max_linear_speed") == (0, "0.02\n")
    nodes.assert_alive()


def test_task_manager_takes_frames_and_limits_from_the_servo_and_refuses_faster_speeds(nodes, probe):
    nodes.start("iiwa_sim", "iiwa_sim", params={"tool_frame": "gripper_tip", "max_angular_speed": 0.4})
    too_fast = nodes.start("tm_too_fast", "task_manager", params={"angular_speed": 0.5})
    nobody = nodes.start("tm_no_servo", "task_manager", params={"servo_node": "nobody", "servo_timeout": 1.0})
    robot = Robot(probe)
    twists = probe.collect(TwistStamped, "/servo/twist_cmd", qos.RELIABLE)
    assert probe.wait_for(lambda: too_fast.poll() is not None and nobody.poll() is not None, 60.0)
    assert too_fast.returncode != 0 and nobody.returncode != 0
    assert "refuses to start: angular_speed = 0.5 must be in (0, 0.4] (the robot's limit)" in nodes.log("tm_too_fast")
    assert "no servo node 'nobody'" in nodes.log("tm_no_servo")
    nodes.start("task_manager", "task_manager", params={"angular_speed": 0.3})
    robot.wait_ready(("/servo/twist_cmd", "/gesture/decision"))
    assert probe.wait_for(lambda: probe.node.count_publishers("/servo/twist_cmd") > 1, 10.0)
    t0 = time.time_ns()
    robot.decide(LABEL["rotate_z_pos"])
    assert probe.wait_for(lambda: [m for t, m in list(twists) if t > t0 and m.twist.angular.z > 0], 5.0)
    assert {m.header.frame_id for t, m in list(twists) if t > t0 and m.twist.angular.z > 0} == {"gripper_tip"}
    assert probe.wait_for(lambda: robot.last_motion_ns() and robot.last_motion_ns() > t0, 5.0)
    assert ServoCode.INVALID_COMMAND not in robot.codes_since(t0)
    rc, out = param_cli(nodes, "set", "task_manager", "angular_speed", "0.45")
    assert rc == 1 and "(0, 0.4] (the robot's limit)" in out, out
    rc, out = param_cli(nodes, "set", "task_manager", "command_rate", "10.0")
    assert rc == 1 and "read-only" in out, out
    for name in ("iiwa_sim", "task_manager"):
        assert nodes.procs[name][0].poll() is None, nodes.log(name)


def test_commands_stamped_an_hour_ahead_or_long_ago_are_rejected_counted_and_logged_per_cause(nodes, probe):
    nodes.start("iiwa_sim", "iiwa_sim")
    robot = Robot(probe)
    robot.wait_ready()
    t0, burst_s = time.time_ns(), {}
    for cause, stamp in [("future_stamp", lambda: time.time_ns() + 3600 * 10**9), ("old_stamp", lambda: 10**9)]:
        start = time.monotonic()
        for _ in range(200):
            robot.send([0.1, 0, 0], [0, 0, 0], BASE, stamp())
            time.sleep(0.01)
        burst_s[cause] = time.monotonic() - start

    def counted():
        return [m.message for _, m in list(robot.status) if "future_stamp 200, old_stamp 200" in m.message]

    assert probe.wait_for(counted, 10.0), [m.message for _, m in list(robot.status)[-3:]]
    assert robot.still_since(t0)
    assert nodes.stop("iiwa_sim") == 0
    log = nodes.log("iiwa_sim")
    lines = [line for line in log.splitlines() if "rejected jog command" in line]
    for cause, seconds in burst_s.items():  # 200 commands in about 2 s: one line per cause and second, not 200
        assert 1 <= sum(f"[{cause}]" in line for line in lines) <= 2 + int(seconds), lines
    assert "rejected commands: future_stamp 200, old_stamp 200" in log


def reach(model, target):
    """Joint positions with the tool at ``target`` (tool pointing down), by jogging the core controller."""
    controller = JogController(model)
    for k in range(5000):
        error = target - controller.tool_pose.translation
        if np.linalg.norm(error) < 1e-4:
            break
        controller.step(JogCommand(np.clip(5 * error, -0.25, 0.25), np.zeros(3), BASE, k * 0.004), k * 0.004, 0.004)
    return controller.q


def test_task_manager_confirms_the_grasp_jogs_with_the_object_and_stops(nodes, probe):
    model = load_robot()
    box = BREAKFAST.object("cereal_box")
    q = reach(model, np.asarray(box.position) + np.asarray(box.grasp_point))
    nodes.start("iiwa_sim", "iiwa_sim", params={"initial_positions": "[" + ",".join(map(str, q)) + "]"})
    hold = 3.0  # long, so that a halt before it ends is the stop's doing
    nodes.start("task_manager", "task_manager", params={**FAST_TASK, "jog_hold_time": hold})
    states = probe.collect(TaskState, "/task/state", qos.LATCHED)
    box_poses = probe.collect(PoseStamped, "/scene/cereal_box/pose", qos.SENSOR)
    gripper = probe.collect(Bool, "/gripper/command", qos.RELIABLE)
    robot = Robot(probe)
    robot.wait_ready(("/servo/twist_cmd", "/gesture/decision", "/gripper/command"))
    robot.wait_task_manager(states)
    # gripper close without confirmation only asks for it; the confirm gesture executes it (one command)
    robot.decide(LABEL["gripper_close"])
    assert probe.wait_for(lambda: states and states[-1][1].pending == "gripper_close", 5.0)
    assert probe.wait_for(lambda: robot.grasped, 5.0) and robot.grasped[-1][1].data == "" and not gripper
    t_confirm = time.time_ns()
    robot.decide(LABEL["confirm"])
    assert probe.wait_for(lambda: robot.grasped[-1][1].data == "cereal_box", 5.0)
    assert [m.data for _, m in gripper] == [True] and gripper[0][0] > t_confirm
    # jog up: the robot moves, the box follows; stop halts it while the jog would still be held
    box_z0, start = box_poses[-1][1].pose.position.z, robot.position()
    t_decision = time.time_ns()
    robot.decide(LABEL["jog_z_pos"])
    assert probe.wait_for(lambda: robot.position()[2] - start[2] > 0.06, 10.0), "the jog did not lift the tool"
    t_stop = time.time_ns()
    robot.decide(LABEL["stop"])
    assert robot.wait_halted(t_stop)
    assert probe.wait_for(lambda: states[-1][1].last_command == "stop", 5.0)
    assert states[-1][1].mode == "IDLE"
    moved = robot.position() - start
    assert moved[2] > 0.06 and abs(moved[0]) < 0.005 and abs(moved[1]) < 0.005
    assert (robot.last_motion_ns() - t_decision) * 1e-9 < hold, "halted by the end of the hold, not by stop"
    assert probe.wait_for(lambda: box_poses[-1][1].pose.position.z - box_z0 > 0.03, 5.0), (
        box_poses[-1][1].pose.position.z - box_z0, moved)
    nodes.assert_alive()


def test_breakfast_scenario_over_ros(nodes, probe):
    nodes.start("iiwa_sim", "iiwa_sim")
    nodes.start("task_manager", "task_manager", params=FAST_TASK)
    robot = Robot(probe)
    objects = {o.name: probe.collect(PoseStamped, f"/scene/{o.name}/pose", qos.SENSOR) for o in BREAKFAST.objects}
    states = probe.collect(TaskState, "/task/state", qos.LATCHED)
    robot.wait_ready(("/servo/twist_cmd", "/gesture/decision", "/gripper/command"))
    robot.wait_task_manager(states)
    config = TaskConfig(**FAST_TASK)
    operator = BreakfastOperator(config, breakfast_script(), gripper_wait=0.6)
    monitor = BreakfastMonitor()

    seen = {name: 0 for name in objects}

    def pose_of(msg):
        m = msg.pose
        return ((m.position.x, m.position.y, m.position.z),
                (m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w))

    def observe_all():
        """Every object pose received since the last call, in order (a loaded loop must not skip the pour)."""
        for name, received in objects.items():
            new, seen[name] = received[seen[name]:], len(received)
            for _, msg in new:
                monitor.observe({name: pose_of(msg)})

    grip_steps = {}  # step index -> the tool's and the box's positions when the gripper step began

    def note_grip_step():
        """Where the tool and the box were at each gripper action (why a box ends up off its place)."""
        step = operator.index
        if not operator.done and operator.script[step].kind == "gripper" and step not in grip_steps:
            tool, box = robot.position(), monitor.last.get("cereal_box", (np.full(3, np.nan),))[0]
            grip_steps[step] = {"tool": np.round(tool, 4).tolist(), "box_minus_tool": np.round(box - tool, 4).tolist()}

    deadline = time.monotonic() + 45.0
    while not operator.done and time.monotonic() < deadline:
        note_grip_step()
        for label in operator.decide(time.monotonic(), robot.position(), robot.quaternion()):
            robot.decide(label)
        observe_all()
        time.sleep(0.01)  # the operator's reaction period
    assert operator.done, f"scenario stuck at step {operator.index}: {operator.script[operator.index]}"

    def passed():  # once the released box has settled
        observe_all()
        return monitor.report(robot.grasped[-1][1].data or None).passed

    probe.wait_for(passed, 10.0)
    report = monitor.report(robot.grasped[-1][1].data or None)
    assert report.passed, f"checks {report.checks}, values {report.values}, at the gripper steps {grip_steps}"
    assert ServoCode.INVALID_COMMAND not in robot.codes_since(0)
    nodes.assert_alive()
