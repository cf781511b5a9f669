"""The simulated operator's pure core: task scripts, the live hand, the policy in a closed loop (no ROS).

The closed loop here is the real task logic (gesture_hri.robot.task_logic) driving a kinematic
tool point (twists integrated, grasp within 3 cm) with perfect recognition: what the
operator does when a gesture is missed, when a wrong jog is executed, when a goal cannot be
reached, and that a seed gives the same run.
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesture_hri import channels
from gesture_hri.operator.policy import Observation
from gesture_hri.operator.session import OperatorSession, parse_faults
from gesture_hri.operator.task import TaskScriptError, load_task
from gesture_hri.robot.scene import BREAKFAST
from gesture_hri.robot.task_logic import TaskConfig, TaskLogic
from gesture_hri.stream.compose import DYNAMIC, STATIC

DT = 0.02
TOOL_START = np.array([0.58, 0.0, 0.32])
TOOL_DOWN = np.array([1.0, 0.0, 0.0, 0.0])


class KinematicWorld:
    """Task logic + a tool point that follows the twists at once; the box is grasped within 3 cm."""

    def __init__(self, hold_time=1.0):
        self.logic = TaskLogic(TaskConfig(linear_speed=0.03, angular_speed=0.3, jog_hold_time=hold_time))
        self.p, self.r = TOOL_START.copy(), Rotation.from_quat(TOOL_DOWN)
        box = BREAKFAST.object("cereal_box")
        self.objects = {o.name: (np.array(o.position, float), np.array([0, 0, 0, 1.0])) for o in BREAKFAST.objects}
        self.grasp_offset = np.array(box.grasp_point)
        self.grasped = ""
        self.commands = []
        self.lowest_z = self.p[2]

    def decide(self, label, t):
        result = self.logic.on_decision(label, t)
        self.commands.append((t, label, result.command))
        if result.gripper_close is True:
            point = self.objects["cereal_box"][0] + self.grasp_offset
            self.grasped = "cereal_box" if np.linalg.norm(point - self.p) < 0.03 else ""
        elif result.gripper_close is False:
            self.grasped = ""

    def advance(self, t):
        self.logic.on_tool_pose(self.p, self.r.as_quat())
        twist = self.logic.twist(t)
        if twist is not None:
            self.p = self.p + np.asarray(twist.linear) * DT
            self.r = self.r * Rotation.from_rotvec(np.asarray(twist.angular) * DT)
            self.lowest_z = min(self.lowest_z, self.p[2])
        if self.grasped:
            self.objects["cereal_box"] = (self.p - self.grasp_offset, self.objects["cereal_box"][1])

    def observe(self, t):
        state = self.logic.state()
        return Observation(t, self.p.copy(), self.r.as_quat(), state["mode"], state["pending"], self.grasped,
                           dict(self.objects))


def run(task="breakfast", seed=0, faults=(), until=400.0, hold_time=1.0, synthetic_sets=None):
    static_set, dynamic_set = synthetic_sets
    session = OperatorSession(task, seed, perfect=True, faults=faults, static_set=static_set,
                              dynamic_set=dynamic_set)
    world = KinematicWorld(hold_time)
    t = 0.0
    while t < until and not session.policy.done:
        session.step(world.observe(t))
        for d in session.decisions_until(t):
            world.decide(d.label, t)
        world.advance(t)
        t += DT
    return session, world


@pytest.fixture(scope="module")
def gesture_sets(static_set):
    from gesture_hri.data.synthetic import generate_dynamic

    return static_set, generate_dynamic(seed=1, static_set=static_set)


def events(session, name):
    return [e for e in session.policy.events if e["event"] == name]


def test_breakfast_completes_with_perfect_recognition(gesture_sets):
    session, world = run(synthetic_sets=gesture_sets)
    done = events(session, "task_done")
    assert done and done[0]["success"], session.policy.events[-5:]
    assert [e["goal"] for e in events(session, "goal_reached")] == [g.name for g in session.task.goals]
    assert session.policy.repeats == 0 and not events(session, "wrong_motion")
    box = world.objects["cereal_box"][0]
    assert np.linalg.norm(box[:2] - np.array(BREAKFAST.object("cereal_box").position[:2])) < 0.03
    assert world.grasped == ""


def test_same_seed_same_run_other_seed_other_timing(gesture_sets):
    a, _ = run(seed=4, until=30.0, synthetic_sets=gesture_sets)
    b, _ = run(seed=4, until=30.0, synthetic_sets=gesture_sets)
    c, _ = run(seed=5, until=30.0, synthetic_sets=gesture_sets)
    assert a.policy.events == b.policy.events
    assert np.array_equal(a.hand.frames, b.hand.frames)
    assert a.policy.reaction_s != c.policy.reaction_s
    assert 0.3 <= c.policy.reaction_s <= 0.8


def test_a_missed_gesture_is_repeated(gesture_sets):
    session, world = run(faults=["2:miss"], until=40.0, synthetic_sets=gesture_sets)
    gestures = events(session, "gesture")
    assert gestures[2]["repeat"] and gestures[2]["label"] == gestures[1]["label"]
    assert gestures[2]["reason"] == "no response"
    # the repeat came once the reaction time had passed after the missed gesture ended
    missed = session.hand.performed[1]
    assert gestures[2]["t"] >= missed.end_s + session.policy.reaction_s - 1e-6
    assert session.policy.repeats == 1


def test_a_wrong_jog_is_stopped(gesture_sets):
    # the first jog (up, SG6) is recognised as down (SG7) and held long enough to matter
    session, world = run(faults=["1:SG7"], until=20.0, hold_time=5.0, synthetic_sets=gesture_sets)
    wrong = events(session, "wrong_motion")
    assert wrong, session.policy.events
    stops = [e for e in events(session, "gesture") if e["command"] == "stop"]
    assert stops and stops[0]["t"] >= wrong[0]["t"] and stops[0]["reason"] == "robot moves the wrong way"
    executed = [(t, command) for t, label, command in world.commands]
    assert executed[0][1] == "jog_z_neg" and executed[1][1] == "stop"
    # the wrong jog was cut short: stopped within the reaction time + one gesture, not after its 5 s
    assert executed[1][0] - executed[0][0] < session.policy.reaction_s + 2.0 < 5.0
    assert world.lowest_z > TOOL_START[2] - 0.03 * (executed[1][0] - executed[0][0]) - 0.005
    after = [e for e in events(session, "gesture") if e["t"] > stops[0]["t"]]
    assert after[0]["command"] == "jog_z_pos", "the operator goes back to its goal"


def test_an_unreachable_goal_times_out(gesture_sets, tmp_path):
    task = tmp_path / "unreachable.yaml"
    task.write_text("name: unreachable\noperator: {goal_timeout_s: 6.0}\n"
                    "goals:\n  - {name: through the table, move: {position: [null, null, -0.5]}}\n")
    session, world = run(task, until=30.0, synthetic_sets=gesture_sets, faults=[f"{k}:miss" for k in range(1, 40)])
    gave_up = events(session, "gave_up")
    assert gave_up and gave_up[0]["goal"] == "through the table"
    assert gave_up[0]["after_s"] == pytest.approx(6.0, abs=0.05)
    done = events(session, "task_done")
    assert done and not done[0]["success"]
    assert session.policy.repeats >= 1


def test_the_hand_signal_is_the_composers(gesture_sets):
    session = OperatorSession("breakfast", 0, perfect=True, static_set=gesture_sets[0], dynamic_set=gesture_sets[1])
    hand = session.hand
    performed = hand.perform("SG6", "static", 0.5)
    batch = hand.sensors_until(performed.end_s)
    rate = len(batch.glove_t) / performed.end_s
    assert 95 < rate < 105 and 110 < len(batch.tracker_t) / performed.end_s < 130
    assert set(np.unique(batch.phase)) >= {STATIC}
    held = batch.glove[np.array(batch.label) == "SG6"]
    sample = gesture_sets[0].frames[gesture_sets[0].labels == gesture_sets[0].class_names.index("SG6") + 1]
    distance = np.abs(held.mean(axis=0)[None, :] - sample[:, channels.GLOVE]).mean(axis=1)
    assert distance.min() < 3.0  # one of the subject's recorded SG6 frames, with tremor and noise
    dynamic = hand.perform("DG2", "dynamic", performed.end_s + 0.5)
    batch = hand.sensors_until(dynamic.free_s)
    assert DYNAMIC in batch.phase and np.all(np.diff(batch.glove_t) > 0)


def test_task_script_errors_name_the_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("goals:\n  - {name: x, move: {position: [1, 2]}}\n")
    with pytest.raises(TaskScriptError, match=r"goals\[0\].move.position"):
        load_task(bad)
    bad.write_text("goals:\n  - {name: x, gripper: squeeze}\n")
    with pytest.raises(TaskScriptError, match="gripper"):
        load_task(bad)
    with pytest.raises(ValueError, match="N:miss"):
        parse_faults(["first:miss"])
    assert load_task("breakfast").label("gripper_close") == "DG2"
