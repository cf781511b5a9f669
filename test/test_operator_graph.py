"""The simulated operator against the real iiwa_sim and task_manager, each a separate process over DDS.

One run with perfect recognition and injected recognition faults covers the operator's
reactions: the first gesture is missed (the operator repeats it), the third is executed as the
opposite jog (the operator stops the robot), and the last goal cannot be reached (the grasp
point is out of reach; the operator gives up after the goal's time limit and says so). Waits
for the events themselves, never for fixed times.
"""
import json

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from gesture_hri_msgs.msg import TaskState
from std_msgs.msg import String

from gesture_hri.data.locate import REPO_ROOT
from gesture_hri.ros import qos

pytestmark = pytest.mark.ros

TASK = """name: reactions
operator: {goal_timeout_s: 60.0}
goals:
  - {name: up 6 cm, move: {position: [null, null, 0.38]}, tolerance: 0.015}
  - {name: grasp the yogurt bottle, gripper: close, object: yogurt_bottle, timeout_s: 5.0}
"""
# one jog gesture = 0.01 m/s x 3 s = 3 cm (the operator's step_m); a wrong jog unstopped would go 3 cm
TASK_MANAGER = {"linear_speed": 0.01, "angular_speed": 0.3, "jog_hold_time": 3.0, "confirm_timeout": 3.0}


def test_operator_repeats_a_missed_gesture_stops_a_wrong_jog_and_reports_a_time_out(nodes, probe, tmp_path):
    task = tmp_path / "reactions.yaml"
    task.write_text(TASK)
    events_msgs = probe.collect(String, "/operator/events", qos.EVENT_LOG)  # all, however late matched
    poses = probe.collect(PoseStamped, "/tool_pose", qos.SENSOR)
    states = probe.collect(TaskState, "/task/state", qos.RELIABLE)  # every change, not only the last
    nodes.start("iiwa_sim", "iiwa_sim", "--params-file", str(REPO_ROOT / "params/iiwa_sim.yaml"))
    nodes.start("task_manager", "task_manager", "--params-file", str(REPO_ROOT / "params/task_manager.yaml"),
                params=TASK_MANAGER)
    assert probe.wait_for(lambda: len(poses) > 10 and states, 60.0), "iiwa_sim / task_manager not up"
    operator = nodes.start("operator", "operator", params={
        "task": str(task), "seed": 3, "perfect": "true", "faults": "['1:miss', '3:SG7']",
        "exit_when_done": "true", "done_linger": 0.5, "start_delay": 0.5})

    def events(name=None):
        decoded = [json.loads(m.data) for _, m in list(events_msgs)]
        return [e for e in decoded if name is None or e["event"] == name]

    assert probe.wait_for(lambda: events("task_done"), 120.0), \
        f"no task_done: {events()}\n{nodes.log('operator')[-3000:]}"
    assert probe.wait_for(lambda: operator.poll() is not None, 20.0), \
        "the operator did not exit when done" + nodes.not_ended("operator")
    assert operator.returncode == 0, nodes.log("operator")[-2000:]
    gestures = events("gesture")
    reaction = events("task_started")[0]["reaction_s"]

    # 1. the missed first jog (up) is repeated once the reaction time has passed after it
    assert gestures[0]["command"] == "jog_z_pos" and not gestures[0]["repeat"]
    assert gestures[1]["command"] == "jog_z_pos" and gestures[1]["repeat"]
    assert gestures[1]["reason"] == "no response" and gestures[1]["t"] > gestures[0]["t"] + reaction

    # 2. the third gesture (up) executed as down: the operator sees it and stops the robot
    wrong = events("wrong_motion")
    z_seen = [m.pose.position.z for _, m in list(poses)]
    assert wrong and wrong[0]["goal"] == "up 6 cm" and wrong[0]["velocity"][2] < 0, \
        f"{gestures}; tool z {min(z_seen):.3f}..{max(z_seen):.3f}\n{nodes.log('iiwa_sim')[-1500:]}"
    stop = next(g for g in gestures if g["command"] == "stop")
    assert stop["reason"] == "robot moves the wrong way" and stop["t"] > wrong[0]["t"]
    assert any(m.last_command == "stop" for _, m in list(states)), "the task manager never executed the stop"
    wrong_ns = wrong[0]["start_ns"] + int(wrong[0]["t"] * 1e9)
    seen = list(poses)  # one snapshot: the probe goes on collecting
    z = np.array([m.pose.position.z for _, m in seen])
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in seen])
    before = z[(stamps <= wrong_ns) & (stamps > wrong_ns - 10**9)]  # the second before the wrong motion was seen
    after = z[(stamps > wrong_ns) & (stamps <= wrong_ns + 5 * 10**9)]  # and the 5 s after it
    dip = before.max() - after.min()
    assert 0.002 < dip < 0.028, f"the wrong jog was not cut short (went down {dip:.3f} m of 0.03)"
    reached = events("goal_reached")
    assert reached and reached[0]["goal"] == "up 6 cm"
    assert z[-1] > 0.38 - 0.015

    # 3. the bottle is far away: DG2 and its confirmation do not grasp it; the operator gives up at 5 s
    gave_up = events("gave_up")
    assert gave_up and gave_up[0]["goal"] == "grasp the yogurt bottle"
    assert 5.0 <= gave_up[0]["after_s"] <= 6.0  # at the limit, never before (its timer may fire late under load)
    assert {"gripper_close", "confirm"} <= {g["command"] for g in gestures if g["goal"] == "grasp the yogurt bottle"}
    done = events("task_done")[0]
    assert done["success"] is False and done["goals_reached"] == 1 and done["repeats"] >= 1
