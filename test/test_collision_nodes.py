"""Collision checks of iiwa_sim with real nodes (iiwa_sim + task_manager as processes, one graph
for the module): a jog into the table halts before contact, an intrusion halts the arm, a contact
stop needs the stop gesture, and the task state says why the robot halted."""
import time

import numpy as np
import pytest
from gesture_hri_msgs.msg import TaskState
from gesture_hri_msgs.srv import SetObstacle
from test_robot_nodes import BASE, LABEL, Robot, param_cli

from gesture_hri.robot.status import ServoCode
from gesture_hri.ros import qos
from gesture_hri.ros.graph import NodeProcesses, Probe, fresh_domain_id

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    domain = fresh_domain_id()
    nodes = NodeProcesses(domain, tmp_path_factory.mktemp("collision_logs"))
    probe = Probe(domain)
    # the workspace box reaches below the table, so that the collision check is what stops the tool there
    nodes.start("iiwa_sim", "iiwa_sim", params={"workspace_min": "[0.15,-0.7,-0.3]"})
    nodes.start("task_manager", "task_manager")
    robot = Robot(probe)
    robot.states = probe.collect(TaskState, "/task/state", qos.LATCHED)
    robot.wait_ready()
    obstacles = probe.node.create_client(SetObstacle, "/scene/set_obstacle")
    assert obstacles.wait_for_service(timeout_sec=20.0)
    assert probe.wait_for(lambda: robot.states, 30.0), "no task state"
    yield nodes, probe, robot, obstacles
    probe.close()
    nodes.stop_all()


def set_obstacle(probe, client, name, size=(0.0, 0.0, 0.0), position=(0.0, 0.0, 0.0), remove=False):
    future = client.call_async(SetObstacle.Request(name=name, size=list(size), position=list(position), remove=remove))
    assert probe.wait_for(future.done, 10.0)
    return future.result()


def halted_with(robot, code, t_ns, text=""):
    """True once a status of ``code`` (with ``text``) arrived after ``t_ns`` and the arm has been still since."""
    statuses = [(t, m) for t, m in list(robot.status) if t >= t_ns and m.code == code and text in m.message]
    return bool(statuses) and robot.halted_since(statuses[0][0])


def back_up(robot, linear, height=None):
    """Jog away (the way out is always allowed) until the arm has moved, then wait until it is still."""
    start, t0 = robot.position(), time.time_ns()
    moved = robot.stream(linear, [0, 0, 0], BASE, 10.0, until=lambda: np.linalg.norm(robot.position() - start) > 0.05)
    assert moved, (f"the arm did not move 5 cm along {linear} in 10 s: from {start} to {robot.position()}; servo "
                   f"statuses since: {[ServoCode(c).name if c in set(ServoCode) else c for c in sorted(set(robot.codes_since(t0)))]}")
    assert robot.wait_halted(time.time_ns())


def test_a_jog_into_the_table_halts_before_contact(graph):
    nodes, probe, robot, _ = graph
    t0 = time.time_ns()
    assert robot.stream([0, 0, -0.25], [0, 0, 0], BASE, 20.0,
                        until=lambda: halted_with(robot, ServoCode.HALT_FOR_COLLISION, t0, "from table"))
    assert ServoCode.DECELERATE_FOR_COLLISION in robot.codes_since(t0)
    t_halt = time.time_ns()
    robot.stream([0, 0, -0.25], [0, 0, 0], BASE, 0.5)  # pushing on: it stays where it is
    assert robot.still_since(t_halt)
    assert robot.position()[2] == pytest.approx(0.01, abs=0.002)  # the gripper's tip 1 cm above the table
    assert probe.wait_for(lambda: robot.states[-1][1].robot_halt.startswith("HALT_FOR_COLLISION: gripper"), 5.0)
    back_up(robot, [0, 0, 0.25])
    nodes.assert_alive()


def test_an_intrusion_halts_the_arm_and_its_removal_frees_it(graph):
    nodes, probe, robot, obstacles = graph
    refused = set_obstacle(probe, obstacles, "hand", (0.0, 0.1, 0.1), (0.5, 0.0, 0.3))
    assert not refused.success and "must be 3 values > 0" in refused.message
    ahead = robot.position() + [0.0, 0.15, 0.0]
    assert set_obstacle(probe, obstacles, "hand", (0.1, 0.1, 0.1), ahead).success
    t0 = time.time_ns()
    assert robot.stream([0, 0.2, 0], [0, 0, 0], BASE, 20.0,
                        until=lambda: halted_with(robot, ServoCode.HALT_FOR_COLLISION, t0, "from hand"))
    assert robot.position()[1] < ahead[1] - 0.05 - 0.009  # the box's near face minus the stop distance
    assert set_obstacle(probe, obstacles, "hand", remove=True).success
    assert not set_obstacle(probe, obstacles, "hand", remove=True).success  # gone already
    back_up(robot, [0, 0.2, 0])
    back_up(robot, [0, -0.2, 0])
    nodes.assert_alive()


def test_a_contact_stop_needs_the_stop_gesture_to_move_again(graph):
    nodes, probe, robot, obstacles = graph
    robot.wait_task_manager(robot.states)
    # a box pushed onto the gripper from the side (as a hand would be)
    assert set_obstacle(probe, obstacles, "hand", (0.1, 0.1, 0.1), robot.position() + [0.0, 0.07, 0.05]).success
    t0 = time.time_ns()
    assert robot.stream([0.1, 0, 0], [0, 0, 0], BASE, 10.0,
                        until=lambda: halted_with(robot, ServoCode.CONTACT_STOP, t0, "between gripper and hand"))
    assert probe.wait_for(lambda: robot.states[-1][1].robot_halt.startswith("CONTACT_STOP: contact force"), 5.0)
    assert set_obstacle(probe, obstacles, "hand", remove=True).success
    # the contact is gone, but the stop holds: commands that do not move away do not move it, and
    # zero twists (what the task manager sends whenever a motion ends) do not release it
    t1 = time.time_ns()
    robot.stream([0.1, 0, 0], [0, 0, 0], BASE, 0.3)
    robot.stream([0, 0, 0], [0, 0, 0], BASE, 0.2)
    robot.stream([0.1, 0, 0], [0, 0, 0], BASE, 0.3)
    assert probe.wait_for(lambda: len(robot.codes_since(t1)) >= 3 and robot.halted_since(t1), 5.0)
    # (on a busy machine a command can arrive older than incoming_command_timeout: iiwa_sim rejects it with a
    # STALE_COMMAND status of its own, and the latched stop holds through it: the arm stays still)
    codes = set(robot.codes_since(t1))
    assert ServoCode.CONTACT_STOP in codes and codes <= {ServoCode.CONTACT_STOP, ServoCode.STALE_COMMAND}, codes
    assert robot.still_since(t1)
    # the stop gesture releases it (the task manager calls the servo's release service); then the
    # same jog moves the arm, and the task state clears
    robot.decide(LABEL["stop"])
    assert probe.wait_for(lambda: robot.states[-1][1].last_command == "stop", 5.0)
    t2 = time.time_ns()
    start = robot.position()
    assert robot.stream([0.1, 0, 0], [0, 0, 0], BASE, 10.0, until=lambda: robot.position()[0] - start[0] > 0.02)
    assert probe.wait_for(lambda: robot.states[-1][1].robot_halt == "", 5.0), robot.states[-1][1].robot_halt
    back_up(robot, [-0.1, 0, 0])
    rc, out = param_cli(nodes, "set", "iiwa_sim", "scene_collision_stop_distance", "0.06")
    assert rc == 1 and "refused" in out and "scene_collision_stop_distance (0.06) < " in out, out
    nodes.assert_alive()
