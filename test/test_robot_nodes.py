"""iiwa_sim and task_manager as separate processes (DDS on loopback, one domain per test)."""
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from gesture_hri_msgs.msg import GestureDecision, ServoStatus, TaskState
from gesture_hri_msgs.srv import SaveImage
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from gesture_hri.robot.breakfast import BreakfastMonitor, BreakfastOperator, breakfast_script
from gesture_hri.robot.jog_controller import JogCommand, JogController
from gesture_hri.robot.model import load_robot
from gesture_hri.robot.scene import BREAKFAST
from gesture_hri.robot.status import ServoCode
from gesture_hri.robot.task_logic import DEFAULT_GESTURES, TaskConfig
from gesture_hri.ros import qos
from gesture_hri.ros.time import from_ns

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

    def stream(self, linear, angular, frame, duration, stamp_age=0.0, rate=50.0):
        end = time.monotonic() + duration
        while time.monotonic() < end:
            msg = TwistStamped()
            msg.header.stamp = from_ns(time.time_ns() - int(stamp_age * 1e9))
            msg.header.frame_id = frame
            msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(v) for v in linear)
            msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z = (float(v) for v in angular)
            self.twist_pub.publish(msg)
            time.sleep(1.0 / rate)

    def decide(self, label):
        msg = GestureDecision(label=label, kind=GestureDecision.STATIC, score=1.0)
        msg.header.stamp = from_ns(time.time_ns())
        self.decision_pub.publish(msg)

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
        time.sleep(0.4)
        moved = robot.position() - start
        assert moved @ expected > 0.9 * np.linalg.norm(moved) and np.linalg.norm(moved) > 0.02, (frame, moved)
        # stale: no new command -> halted within the timeout + 100 ms (+ slack for a loaded machine)
        last_motion = robot.last_motion_ns()
        assert (last_motion - last_sent) * 1e-9 < 0.1 + 0.1 + 0.15
        assert ServoCode.STALE_COMMAND in robot.codes_since(last_sent)
    # rotation about the tool z axis keeps the tool point
    start, q_start = robot.position(), Rotation.from_quat(robot.quaternion())
    robot.stream([0, 0, 0], [0, 0, 0.5], TOOL, 0.5)
    time.sleep(0.3)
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


def test_sim_reports_joint_limit_singularity_and_workspace_halts(nodes, probe):
    home = load_robot().home.copy()
    home[6] = 2.7
    nodes.start("iiwa_sim", "iiwa_sim", params={"initial_positions": "[" + ",".join(map(str, home)) + "]"})
    robot = Robot(probe)
    robot.wait_ready()
    t0 = time.time_ns()
    robot.stream([0.25, 0, 0], [0, 0, 0], BASE, 2.0)
    codes = robot.codes_since(t0)
    codes = [c for c in codes if c != ServoCode.STALE_COMMAND]
    assert ServoCode.DECELERATE_FOR_SINGULARITY in codes and codes[-1] == ServoCode.HALT_FOR_SINGULARITY
    # Once it has settled into the halt (the status may flip once at the threshold), the robot
    # stays still for the rest of the stream although the commands keep pushing toward the singularity.
    statuses = [(t, m.code) for t, m in list(robot.status) if t >= t0 and m.code != ServoCode.STALE_COMMAND]
    halted_at = max(t for (t, code), (_, before) in zip(statuses[1:], statuses)
                    if code == ServoCode.HALT_FOR_SINGULARITY and before != code)
    assert time.time_ns() - halted_at > int(0.5e9), "halted too late to check that it stays halted"
    assert robot.still_since(halted_at + int(0.05e9))
    t0 = time.time_ns()
    robot.stream([-0.1, 0, -0.25], [0, 0, 0], BASE, 2.5)
    # (a STALE_COMMAND may interleave when the loaded test machine delays the command stream)
    assert [c for c in robot.codes_since(t0) if c != ServoCode.STALE_COMMAND][-1] == ServoCode.HALT_FOR_WORKSPACE
    assert 0.03 - 1e-6 <= robot.position()[2] < 0.04
    t0 = time.time_ns()
    robot.stream([0, 0, 0], [0, 0, 1.0], TOOL, 1.0)
    codes = robot.codes_since(t0)
    assert ServoCode.DECELERATE_FOR_JOINT_LIMIT in codes and ServoCode.HALT_FOR_JOINT_LIMIT in codes
    assert robot.joints[-1][1].position[6] <= 3.05432619099 - 0.05 + 1e-6
    nodes.assert_alive()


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
    nodes.start("task_manager", "task_manager", params=FAST_TASK)
    states = probe.collect(TaskState, "/task/state", qos.LATCHED)
    box_poses = probe.collect(PoseStamped, "/scene/cereal_box/pose", qos.SENSOR)
    robot = Robot(probe)
    robot.wait_ready(("/servo/twist_cmd", "/gesture/decision", "/gripper/command"))
    assert probe.wait_for(lambda: probe.node.count_publishers("/servo/twist_cmd") > 1, 10.0)
    time.sleep(0.5)
    # gripper close without confirmation does nothing; the confirm gesture executes it
    robot.decide(LABEL["gripper_close"])
    assert probe.wait_for(lambda: states and states[-1][1].pending == "gripper_close", 5.0)
    time.sleep(0.5)
    assert robot.grasped[-1][1].data == ""
    robot.decide(LABEL["confirm"])
    assert probe.wait_for(lambda: robot.grasped[-1][1].data == "cereal_box", 5.0)
    # jog up: the robot starts moving soon after the decision, the box follows
    box_z0, start = box_poses[-1][1].pose.position.z, robot.position()
    t_decision = time.time_ns()
    robot.decide(LABEL["jog_z_pos"])
    assert probe.wait_for(lambda: robot.last_motion_ns() and robot.last_motion_ns() > t_decision, 2.0)
    moving = [t for t, m in list(robot.joints) if t > t_decision and np.max(np.abs(m.velocity)) > 1e-9]
    assert (moving[0] - t_decision) * 1e-9 < 0.3
    time.sleep(0.3)
    t_stop = time.time_ns()
    robot.decide(LABEL["stop"])
    time.sleep(0.4)
    moved = robot.position() - start
    assert moved[2] > 0.03 and abs(moved[0]) < 0.005 and abs(moved[1]) < 0.005
    assert (robot.last_motion_ns() - t_stop) * 1e-9 < 0.25         # stop halts before the hold time ends
    assert box_poses[-1][1].pose.position.z - box_z0 > 0.03
    assert states[-1][1].mode == "IDLE" and states[-1][1].last_command == "stop"
    nodes.assert_alive()


def test_breakfast_scenario_over_ros(nodes, probe):
    nodes.start("iiwa_sim", "iiwa_sim")
    nodes.start("task_manager", "task_manager", params=FAST_TASK)
    robot = Robot(probe)
    objects = {o.name: probe.collect(PoseStamped, f"/scene/{o.name}/pose", qos.SENSOR) for o in BREAKFAST.objects}
    robot.wait_ready(("/servo/twist_cmd", "/gesture/decision", "/gripper/command"))
    assert probe.wait_for(lambda: probe.node.count_publishers("/servo/twist_cmd") > 1, 10.0)
    time.sleep(0.5)
    config = TaskConfig(**FAST_TASK)
    operator = BreakfastOperator(config, breakfast_script(), gripper_wait=0.6)
    monitor = BreakfastMonitor()

    def object_poses():
        poses = {}
        for name, received in objects.items():
            if received:
                m = received[-1][1].pose
                poses[name] = ((m.position.x, m.position.y, m.position.z),
                               (m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w))
        return poses

    deadline = time.monotonic() + 45.0
    while not operator.done and time.monotonic() < deadline:
        for label in operator.decide(time.monotonic(), robot.position(), robot.quaternion()):
            robot.decide(label)
        monitor.observe(object_poses())
        time.sleep(0.01)
    assert operator.done, f"scenario stuck at step {operator.index}: {operator.script[operator.index]}"
    time.sleep(1.0)
    monitor.observe(object_poses())
    report = monitor.report(robot.grasped[-1][1].data or None)
    assert report.passed, (report.checks, report.values)
    assert ServoCode.INVALID_COMMAND not in robot.codes_since(0)
    nodes.assert_alive()
