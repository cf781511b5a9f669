"""What the simulated operator does next, from what it sees of the robot (pure, seeded, no ROS).

The operator works through the task script's goals in order. It jogs toward the current goal
one gesture at a time (one jog gesture moves the tool about ``step_m``), stops when the goal is
as close as a jog allows, asks for the gripper and confirms when the task manager waits for it,
holds a static gesture until it sees the answer (plus its reaction time, at most the scenario's
hold time), repeats a gesture that got no visible response within its reaction time after the gesture
ended, stops the robot (interrupting what the hand does) when it moves in a direction the
operator did not ask for, and gives up on a goal after ``goal_timeout_s``, which ends the task
as failed. The reaction time is drawn once per run from ``reaction_time_s``.

:meth:`OperatorPolicy.step` takes an :class:`Observation` and returns the gesture to start now
(an :class:`Action`) or None; the node (or a test) tells it when the hand performs it
(:meth:`OperatorPolicy.started`). What happened is in :attr:`OperatorPolicy.events`.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from gesture_hri.operator.task import AXES, TaskScript, goal_target

_HISTORY_S = 3.0
_VELOCITY_WINDOW_S = 0.15
_RESPONSE_M = 0.004  # a jog counts as answered once the tool moved this far the asked way
_RESPONSE_RAD = 0.03
_ANGULAR_RADIUS_M = 0.1  # rad/s -> m/s for comparing rotations with moving_speed


@dataclass
class Observation:
    """What the operator sees at time ``t`` (s on its own clock)."""

    t: float
    tool_position: np.ndarray | None = None  # m, base frame
    tool_quaternion: np.ndarray | None = None  # x y z w
    mode: str = ""
    pending: str = ""
    grasped: str = ""
    objects: dict = field(default_factory=dict)  # name -> (position, quaternion)
    servo_code: int = 0


@dataclass(frozen=True)
class Action:
    """A gesture to perform: the command meant, its label and kind, why, and whether it repeats one."""

    command: str
    label: str
    kind: str  # "static" or "dynamic"
    reason: str
    repeat: bool = False
    interrupt: bool = False  # start now, cutting what the hand is doing


@dataclass
class _Doing:
    action: Action
    start_s: float
    end_s: float
    free_s: float
    answered: bool = False


def jog_command(axis: int, sign: float) -> str:
    """``jog_x_pos`` ... ``rotate_z_neg`` for axis 0-5 (3-5: rotations) and a sign."""
    kind = "jog" if axis < 3 else "rotate"
    return f"{kind}_{AXES[axis % 3]}_{'pos' if sign > 0 else 'neg'}"


class OperatorPolicy:
    def __init__(self, task: TaskScript, seed: int = 0):
        self.task = task
        self.settings = task.operator
        self.rng = np.random.default_rng(seed)
        self.reaction_s = float(self.rng.uniform(*self.settings.reaction_time_s))
        self.events: list[dict] = []
        self.goal_index = 0
        self.done = False
        self.success = False
        self.repeats = 0
        self.gestures = 0
        self._history: deque = deque()
        self._task_start = None
        self._goal_start = None
        self._goal_rotation = None
        self._start_objects: dict = {}
        self._doing: _Doing | None = None
        self._intended = None  # (axis 0-5, sign) of the motion the operator asked for
        self._wrong_since = None
        self._next_at = -np.inf
        self.release_at = None  # when the hand may end the static hold it is doing (it got its answer)

    # -- bookkeeping ------------------------------------------------------------------
    def _event(self, t, name, **fields):
        self.events.append({"t": round(float(t), 4), "event": name, **fields})

    def _action(self, command, reason, repeat=False, interrupt=False) -> Action:
        label = self.task.label(command)
        return Action(command, label, "dynamic" if label.startswith("DG") else "static", reason, repeat, interrupt)

    def started(self, action: Action, start_s: float, end_s: float, free_s: float) -> None:
        """The hand performs ``action``: its gesture frames span start_s..end_s, the hand is free at free_s."""
        self._doing = _Doing(action, start_s, end_s, free_s)
        self.gestures += 1
        self.repeats += action.repeat
        if action.command.startswith(("jog_", "rotate_")):
            axis = AXES.index(action.command.split("_")[1]) + (3 if action.command.startswith("rotate") else 0)
            self._intended = (axis, 1.0 if action.command.endswith("pos") else -1.0)
        elif action.command == "stop":
            self._intended = None
        self._event(start_s, "gesture", label=action.label, command=action.command, reason=action.reason,
                    repeat=action.repeat, goal=self.goal_name)

    @property
    def goal_name(self) -> str:
        return self.task.goals[self.goal_index].name if self.goal_index < len(self.task.goals) else ""

    # -- perception ---------------------------------------------------------------------
    def _remember(self, obs: Observation) -> None:
        if obs.tool_position is None:
            return
        self._history.append((obs.t, np.asarray(obs.tool_position, float), np.asarray(obs.tool_quaternion, float)))
        while self._history and self._history[0][0] < obs.t - _HISTORY_S:
            self._history.popleft()

    def _pose_at(self, t: float):
        for sample in self._history:
            if sample[0] >= t:
                return sample
        return self._history[-1] if self._history else None

    def _motion_since(self, t: float) -> np.ndarray:
        """(dx, dy, dz, rx, ry, rz): translation (base frame) and rotation (tool frame) since ``t``."""
        if len(self._history) < 2:
            return np.zeros(6)
        _, p0, q0 = self._pose_at(t)
        _, p1, q1 = self._history[-1]
        turn = (Rotation.from_quat(q0).inv() * Rotation.from_quat(q1)).as_rotvec()
        return np.concatenate([p1 - p0, turn])

    def _velocity(self) -> np.ndarray:
        if len(self._history) < 2:
            return np.zeros(6)
        t1 = self._history[-1][0]
        t0 = self._pose_at(t1 - _VELOCITY_WINDOW_S)[0]
        return self._motion_since(t0) / max(t1 - t0, 1e-3)

    def _moving(self, velocity) -> bool:
        return (np.linalg.norm(velocity[:3]) > self.settings.moving_speed
                or np.linalg.norm(velocity[3:]) * _ANGULAR_RADIUS_M > self.settings.moving_speed)

    def _as_intended(self, velocity) -> bool:
        if self._intended is None:
            return False
        axis, sign = self._intended
        part = velocity[:3] if axis < 3 else velocity[3:]
        return sign * part[axis % 3] > 0.7 * np.linalg.norm(part) and np.linalg.norm(
            velocity[3:] if axis < 3 else velocity[:3]) * (1 if axis >= 3 else _ANGULAR_RADIUS_M) \
            <= self.settings.moving_speed * 2

    def _answered(self, doing: _Doing, obs: Observation, velocity) -> bool:
        command = doing.action.command
        if command.startswith(("jog_", "rotate_")):
            axis, sign = self._intended or (0, 0.0)
            moved = self._motion_since(doing.start_s)[axis]
            return sign * moved > (_RESPONSE_M if axis < 3 else _RESPONSE_RAD)
        if command in ("gripper_close", "gripper_open"):
            return obs.pending == command or self._gripper_done(obs)
        if command == "confirm":
            return self._gripper_done(obs)
        if command == "stop":  # held to its end (the robot may have stopped by itself), then still
            return obs.t >= doing.end_s and not self._moving(velocity)
        return True

    def _gripper_done(self, obs: Observation) -> bool:
        goal = self.task.goals[self.goal_index] if self.goal_index < len(self.task.goals) else None
        if goal is None or goal.kind != "gripper":
            return False
        return (obs.grasped == goal.obj if goal.obj else bool(obs.grasped)) if goal.close else obs.grasped == ""

    # -- the decision -------------------------------------------------------------------
    def step(self, obs: Observation) -> Action | None:
        """The gesture to start at ``obs.t``, or None."""
        if self.done:
            return None
        self._remember(obs)
        for name, pose in obs.objects.items():
            self._start_objects.setdefault(name, pose)
        t = obs.t
        if self._task_start is None:
            self._task_start = t
            self._event(t, "task_started", task=self.task.name, reaction_s=round(self.reaction_s, 3),
                        gestures=self.task.command_of())
        if self._goal_start is None:
            self._start_goal(t)
        velocity = self._velocity()
        moving = self._moving(velocity)
        goal = self.task.goals[self.goal_index]
        if t - self._goal_start > (goal.timeout_s or self.settings.goal_timeout_s):
            self._event(t, "gave_up", goal=self.goal_name, after_s=round(t - self._goal_start, 3))
            self._finish(t, False)
            return self._action("stop", "gave up", interrupt=True) if moving else None
        doing = self._doing
        # the robot moves in a way the operator did not ask for: stop it (after the reaction time)
        if moving and not self._as_intended(velocity):
            self._wrong_since = t if self._wrong_since is None else self._wrong_since
            stopping = doing is not None and doing.action.command == "stop" and t < doing.end_s + self.reaction_s
            if t - self._wrong_since >= self.reaction_s and not stopping:
                self._wrong_since = None
                self._event(t, "wrong_motion", goal=self.goal_name,
                            velocity=[round(float(v), 4) for v in velocity])
                return self._action("stop", "robot moves the wrong way", interrupt=True)
        else:
            self._wrong_since = None
        if doing is not None and not doing.answered and self._answered(doing, obs, velocity):
            doing.answered = True  # seen now (perhaps while still holding the gesture): act a reaction time later
            self._next_at = t + self.reaction_s if doing.action.command != "stop" else t
            release = t + self.reaction_s
            if doing.action.kind == "static" and release < doing.end_s:  # no need to hold it any longer
                doing.end_s = doing.free_s = self.release_at = release
        if doing is not None and t < doing.free_s:
            return None
        if doing is not None and not doing.answered:
            if t < doing.end_s + self.reaction_s:
                return None
            # no answer: do again what the goal needs now (the same gesture: a repeat; a confirmation whose
            # command is no longer pending: that command again)
            doing.answered = True
            action = self._toward_goal(obs, velocity, moving)
            if action is not None and action.command == doing.action.command:
                action = replace(action, reason="no response", repeat=True)
            return action
        if t < self._next_at:
            return None
        return self._toward_goal(obs, velocity, moving)

    def _start_goal(self, t: float) -> None:
        self._goal_start = t
        self._goal_rotation = self._history[-1][2] if self._history else None
        self._event(t, "goal_started", goal=self.goal_name, index=self.goal_index)

    def _reached(self, t: float) -> None:
        self._event(t, "goal_reached", goal=self.goal_name, after_s=round(t - self._goal_start, 3))
        self.goal_index += 1
        self._goal_start = None
        self._intended = None
        if self.goal_index >= len(self.task.goals):
            self._finish(t, True)
        else:
            self._start_goal(t)

    def _finish(self, t: float, success: bool) -> None:
        self.done, self.success = True, success
        self._event(t, "task_done", success=success, completion_s=round(t - self._task_start, 3),
                    gestures=self.gestures, repeats=self.repeats, goals_reached=self.goal_index)

    def _toward_goal(self, obs: Observation, velocity, moving: bool) -> Action | None:
        goal = self.task.goals[self.goal_index]
        t = obs.t
        if goal.kind == "gripper":
            if self._gripper_done(obs):
                self._reached(t)
                return None
            command = "gripper_close" if goal.close else "gripper_open"
            if obs.pending == command:
                return self._action("confirm", f"confirm {command}")
            return self._action(command, goal.name)
        if obs.tool_position is None:
            return None
        if goal.kind == "move":
            target = goal_target(goal, obs.objects, self._start_objects)
            if target is None:
                return None
            error = np.where(np.isnan(target), 0.0, target - np.asarray(obs.tool_position))
            step, offset = self.settings.step_m, 0
        else:
            turned = (Rotation.from_quat(self._goal_rotation).inv()
                      * Rotation.from_quat(obs.tool_quaternion)).as_rotvec()
            error = np.zeros(3)
            error[goal.axis] = goal.angle - turned[goal.axis]
            step, offset = self.settings.step_rad, 3
        # translations: up first, down last (clear of the objects), otherwise the largest error
        order = sorted(range(3), key=lambda a: -abs(error[a]))
        if goal.kind == "move":
            order = sorted((0, 1), key=lambda a: -abs(error[a]))
            order = [2, *order] if error[2] > 0 else [*order, 2]
        for axis in order:
            if abs(error[axis]) > max(goal.tolerance, 0.5 * step):
                if moving and abs(error[axis]) < 1.5 * step:
                    return None  # the last jog is still moving: see where it ends
                return self._action(jog_command(axis + offset, error[axis]), goal.name)
        if moving or obs.mode in ("JOG", "GOTO"):  # the last command still runs: see where it ends
            return None
        self._reached(t)
        return None
