"""The breakfast scenario: a scripted operator that issues gesture decisions, and the end-state check.

The operator plays the person: it follows a fixed script of steps (single-axis moves, tool
rotations, gripper actions with their confirmation gesture) and, like a person watching
the robot, decides from the observed tool pose when to start and stop each jog gesture.
The script: above the cereal box, down, grasp, lift, over the bowl, tilt to pour, tilt
back, back over the box's place, down, release, up. :class:`BreakfastMonitor` watches the
object poses and :meth:`BreakfastMonitor.report` checks where things ended up.
"""
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from gesture_hri.robot.scene import BREAKFAST, Scene
from gesture_hri.robot.task_logic import TaskConfig


@dataclass(frozen=True)
class Step:
    """``move`` (axis 0-2 to ``value`` m), ``rotate`` (tool axis 0-2 by ``value`` rad) or ``gripper`` (close?)."""

    kind: str
    axis: int = 0
    value: float = 0.0
    close: bool = False


def breakfast_script(scene: Scene = BREAKFAST, carry_height: float = 0.42, tilt: float = np.radians(100)) -> list:
    """The breakfast steps for ``scene`` (positions from the scene, tool pointing down)."""
    box, bowl = scene.object("cereal_box"), scene.object("bowl")
    grasp = np.asarray(box.position) + np.asarray(box.grasp_point)
    return [
        Step("move", 2, carry_height), Step("move", 0, grasp[0]), Step("move", 1, grasp[1]),
        Step("move", 2, grasp[2]), Step("gripper", close=True), Step("move", 2, carry_height),
        Step("move", 0, bowl.position[0]), Step("move", 1, bowl.position[1]),
        Step("rotate", 0, tilt), Step("rotate", 0, -tilt),
        Step("move", 1, grasp[1]), Step("move", 0, grasp[0]), Step("move", 2, grasp[2] + 0.005),
        Step("gripper", close=False), Step("move", 2, carry_height),
    ]


class BreakfastOperator:
    """Issues gesture labels for the script, closing the loop on the observed tool pose."""

    def __init__(self, config: TaskConfig, script: list, *, tolerance: float = 0.004,
                 angular_tolerance: float = 0.03, lead_time: float = 0.02, repeat: float = 0.2,
                 gripper_wait: float = 0.3):
        labels = {command: ([l] if isinstance(l, str) else list(l))[0] for command, l in config.gestures.items()}
        self.label = labels
        self.config = config
        self.script = list(script)
        self.tolerance, self.angular_tolerance = tolerance, angular_tolerance
        self.lead_time, self.repeat, self.gripper_wait = lead_time, repeat, gripper_wait
        self.index = 0
        self._active = None
        self._last_sent = -np.inf
        self._step_start = None
        self._reference = None

    @property
    def done(self) -> bool:
        return self.index >= len(self.script)

    def _advance(self, labels):
        if self._active is not None:
            labels.append(self.label["stop"])
        self._active = None
        self._reference = None
        self._step_start = None
        self.index += 1

    def decide(self, now: float, position, quaternion_xyzw) -> list:
        """Gesture labels to issue at ``now`` given the tool pose (base frame)."""
        labels = []
        if self.done:
            return labels
        step = self.script[self.index]
        if self._step_start is None:
            self._step_start = now
            self._reference = Rotation.from_quat(quaternion_xyzw)
        if step.kind == "gripper":
            if self._active is None:
                labels += [self.label["gripper_close" if step.close else "gripper_open"], self.label["confirm"]]
                self._active = "gripper"
            elif now - self._step_start >= self.gripper_wait:
                self._active = None
                self._advance(labels)
            return labels
        if step.kind == "move":
            error = step.value - float(position[step.axis])
            speed = self.config.linear_speed
            command = f"jog_{'xyz'[step.axis]}_{'pos' if error > 0 else 'neg'}"
            tolerance = self.tolerance
        else:
            turned = (self._reference.inv() * Rotation.from_quat(quaternion_xyzw)).as_rotvec()[step.axis]
            error = step.value - turned
            speed = self.config.angular_speed
            command = f"rotate_{'xyz'[step.axis]}_{'pos' if error > 0 else 'neg'}"
            tolerance = self.angular_tolerance
        if abs(error) <= max(tolerance / 2, speed * self.lead_time):
            self._advance(labels)
            return labels
        if command != self._active or now - self._last_sent >= self.repeat:
            labels.append(self.label[command])
            self._active, self._last_sent = command, now
        return labels


def tilt_angle(quaternion_xyzw) -> float:
    """Angle (rad) between an object's up axis and the world's up axis."""
    up = Rotation.from_quat(quaternion_xyzw).apply([0.0, 0.0, 1.0])
    return float(np.arccos(np.clip(up[2], -1.0, 1.0)))


@dataclass
class BreakfastReport:
    """End state of the scenario and whether each check passed."""

    checks: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(self.checks.values())


class BreakfastMonitor:
    """Watches object poses: records the best pour (tilt while the box opening is over the bowl)."""

    def __init__(self, scene: Scene = BREAKFAST, pour_tilt: float = np.radians(80)):
        self.scene = scene
        self.pour_tilt = pour_tilt
        self.max_pour_tilt = 0.0
        self.last = {}

    def observe(self, poses: dict) -> None:
        """``poses``: name -> (position, quaternion xyzw)."""
        self.last.update({name: (np.asarray(p, float), np.asarray(q, float)) for name, (p, q) in poses.items()})
        if "cereal_box" in poses and "bowl" in self.last:
            box = self.scene.object("cereal_box")
            position, quaternion = self.last["cereal_box"]
            opening = position + Rotation.from_quat(quaternion).apply([0.0, 0.0, box.height / 2])
            bowl = self.scene.object("bowl")
            if np.linalg.norm(opening[:2] - self.last["bowl"][0][:2]) <= bowl.size[0] + 0.03:
                self.max_pour_tilt = max(self.max_pour_tilt, tilt_angle(quaternion))

    def report(self, grasped: str | None, place_tolerance: float = 0.03, still_tolerance: float = 0.01) -> BreakfastReport:
        """Checks: poured over the bowl, box back at its place and upright, released, others unmoved."""
        result = BreakfastReport()
        box_start = np.asarray(self.scene.object("cereal_box").position)
        box_p, box_q = self.last["cereal_box"]
        result.values = {
            "max_pour_tilt_deg": float(np.degrees(self.max_pour_tilt)),
            "box_place_error_m": float(np.linalg.norm(box_p[:2] - box_start[:2])),
            "box_tilt_deg": float(np.degrees(tilt_angle(box_q))),
            "box_height_m": float(box_p[2]),
        }
        result.checks["poured_over_bowl"] = bool(self.max_pour_tilt >= self.pour_tilt)
        result.checks["box_back_in_place"] = result.values["box_place_error_m"] <= place_tolerance
        result.checks["box_upright_on_table"] = bool(result.values["box_tilt_deg"] < 10.0
                                                and abs(box_p[2] - box_start[2]) < 0.02)
        result.checks["released"] = grasped is None
        for name in ("bowl", "yogurt_bottle"):
            moved = float(np.linalg.norm(self.last[name][0] - np.asarray(self.scene.object(name).position)))
            result.values[f"{name}_moved_m"] = moved
            result.checks[f"{name}_untouched"] = moved <= still_tolerance
        return result


def simulate_breakfast(model=None, jog_params=None, task_config: TaskConfig | None = None, *,
                       rate: float = 250.0, max_time: float = 120.0, script=None, collision_params=None):
    """Run the whole chain in one process (operator -> task logic -> jog controller -> pybullet),
    with the collision checks of ``collision_params`` (default: CollisionParameters()).

    Returns ``(report, elapsed_sim_seconds, status_counts)``; decisions take effect at once.
    """
    from gesture_hri.robot.collision import CollisionGuard
    from gesture_hri.robot.jog_controller import JogCommand, JogController, JogParameters
    from gesture_hri.robot.model import load_robot
    from gesture_hri.robot.simulation import BreakfastSim
    from gesture_hri.robot.task_logic import TaskLogic

    model = model or load_robot()
    task_config = task_config or TaskConfig()
    controller = JogController(model, jog_params or JogParameters(base_frame=model.base_link))
    logic = TaskLogic(task_config)
    sim = BreakfastSim(model, time_step=1.0 / rate)
    controller.guard = CollisionGuard(model, sim, collision_params)
    operator = BreakfastOperator(task_config, script or breakfast_script(sim.scene))
    monitor = BreakfastMonitor(sim.scene)
    dt, now, command, counts = 1.0 / rate, 0.0, None, {}
    try:
        while not operator.done and now < max_time:
            pose = controller.tool_pose
            quaternion = Rotation.from_matrix(pose.rotation).as_quat()
            logic.on_tool_pose(pose.translation, quaternion)
            for label in operator.decide(now, pose.translation, quaternion):
                result = logic.on_decision(label, now)
                if result.gripper_close is True:
                    sim.close_gripper()
                elif result.gripper_close is False:
                    sim.open_gripper()
            twist = logic.twist(now)
            if twist is not None:
                command = JogCommand(twist.linear, twist.angular, twist.frame, now)
            step = controller.step(command, now, dt)
            counts[step.code.name] = counts.get(step.code.name, 0) + 1
            sim.step(step.q, step.qdot)
            controller.guard.after_step(step.q)
            monitor.observe(sim.object_poses())
            now += dt
        for _ in range(int(rate)):
            sim.step()
        monitor.observe(sim.object_poses())
        return monitor.report(sim.grasped), now, counts
    finally:
        sim.close()
