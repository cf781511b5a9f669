"""Task scripts of the simulated operator (params/tasks/*.yaml): goals, gesture mapping, operator settings."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from gesture_hri.data.locate import REPO_ROOT
from gesture_hri.online.params_file import read_node_parameters
from gesture_hri.robot.scene import BREAKFAST
from gesture_hri.yaml_file import read_yaml

TASKS_DIR = REPO_ROOT / "params" / "tasks"
AXES = "xyz"


class TaskScriptError(ValueError):
    """A malformed task script: the message names the file and the field."""


@dataclass(frozen=True)
class Goal:
    """One goal: ``move`` (tool position), ``rotate`` (tool about one of its axes) or ``gripper``."""

    name: str
    kind: str  # "move", "rotate", "gripper"
    position: tuple = (None, None, None)  # absolute target per axis (None: from `at` or not checked)
    at_object: str = ""
    at_point: tuple = (0.0, 0.0, 0.0)  # in the object frame
    at_start: bool = False  # the object's pose when the task began (else its current pose)
    offset: tuple = (0.0, 0.0, 0.0)
    axes: tuple = (0, 1, 2)
    tolerance: float = 0.015
    axis: int = 0
    angle: float = 0.0  # rad, relative to the orientation at the goal's start
    close: bool = False
    obj: str = ""  # the object a gripper goal grasps (close) or releases
    timeout_s: float | None = None  # this goal's time limit (None: the operator's goal_timeout_s)


@dataclass(frozen=True)
class OperatorSettings:
    subject: int | None = None
    dg_subject: int | None = None
    rest_shape: str = "SG24"
    reaction_time_s: tuple = (0.3, 0.8)
    goal_timeout_s: float = 60.0
    step_m: float | None = None  # what one jog gesture moves; None: task_manager linear_speed x jog_hold_time
    step_rad: float | None = None  # what one rotation gesture turns; None: angular_speed x jog_hold_time
    moving_speed: float = 0.005


@dataclass(frozen=True)
class TaskScript:
    name: str
    goals: tuple
    gestures: dict  # command -> the label the operator performs for it
    stream: str = "breakfast"
    operator: OperatorSettings = field(default_factory=OperatorSettings)
    source: str = "<dict>"
    task_manager: dict = field(default_factory=dict)  # task_manager parameters the task is run with

    def label(self, command: str) -> str:
        if command not in self.gestures:
            raise TaskScriptError(f"{self.source}: no gesture is mapped to {command!r}")
        return self.gestures[command]

    def command_of(self) -> dict:
        """label -> command (for the summary's wrong-command count)."""
        return {label: command for command, label in self.gestures.items()}


def task_path(name_or_path) -> Path:
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = TASKS_DIR / (path.name if path.suffix == ".yaml" else f"{path.name}.yaml")
    if shipped.is_file():
        return shipped
    raise TaskScriptError(f"task {name_or_path!r}: no such file, and not a task in {TASKS_DIR}")


def load_gesture_map(path) -> dict:
    """command -> first label, from a task_manager parameter file (``gestures.<command>``)."""
    try:
        gestures = read_node_parameters(path, "task_manager")["gestures"]
    except KeyError:
        raise TaskScriptError(f"{path}: task_manager.ros__parameters has no gestures") from None
    except ValueError as exc:
        raise TaskScriptError(str(exc)) from None
    if not isinstance(gestures, dict) or not all(isinstance(v, (str, list)) and v for v in gestures.values()):
        raise TaskScriptError(f"{path}: task_manager gestures: expected command: [labels] entries")
    return {command: (labels if isinstance(labels, str) else labels[0]) for command, labels in gestures.items()}


def load_task(spec) -> TaskScript:
    """A :class:`TaskScript` from a file, a shipped name (params/tasks/) or a dict."""
    if isinstance(spec, TaskScript):
        return spec
    if isinstance(spec, dict):
        return _parse(spec, "<dict>")
    path = task_path(spec)
    return _parse(read_yaml(path, TaskScriptError, "task file"), str(path))


def _vector(value, where, source, allow_none=False) -> tuple:
    if not isinstance(value, list) or len(value) != 3 or not all(
            (v is None and allow_none) or (isinstance(v, (int, float)) and math.isfinite(v)) for v in value):
        raise TaskScriptError(f"{source}: {where}: expected 3 numbers{' or nulls' if allow_none else ''}, got {value!r}")
    return tuple(None if v is None else float(v) for v in value)


def _goal(entry, i, source) -> Goal:
    where = f"goals[{i}]"
    if not isinstance(entry, dict) or "name" not in entry:
        raise TaskScriptError(f"{source}: {where}: expected a mapping with a name, got {entry!r}")
    kinds = [k for k in ("move", "rotate", "gripper") if k in entry]
    if len(kinds) != 1:
        raise TaskScriptError(f"{source}: {where}: give exactly one of move, rotate, gripper")
    kind, name = kinds[0], str(entry["name"])
    known = {"name", kind, "tolerance", "tolerance_deg", "object", "timeout_s"}
    if set(entry) - known:
        raise TaskScriptError(f"{source}: {where}: unknown field(s) {sorted(set(entry) - known)}")
    timeout = entry.get("timeout_s")
    if timeout is not None and (isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or timeout <= 0):
        raise TaskScriptError(f"{source}: {where}.timeout_s: expected a number > 0, got {timeout!r}")
    return replace(_goal_of_kind(entry, kind, name, where, source), timeout_s=timeout)


def _goal_of_kind(entry, kind, name, where, source) -> Goal:
    if kind == "gripper":
        if entry["gripper"] not in ("open", "close"):
            raise TaskScriptError(f"{source}: {where}.gripper: 'open' or 'close', got {entry['gripper']!r}")
        return Goal(name, kind, close=entry["gripper"] == "close", obj=str(entry.get("object", "")))
    spec = entry[kind]
    if not isinstance(spec, dict):
        raise TaskScriptError(f"{source}: {where}.{kind}: expected a mapping, got {spec!r}")
    if kind == "rotate":
        axis = spec.get("axis")
        if axis not in tuple(AXES) or not isinstance(spec.get("angle_deg"), (int, float)):
            raise TaskScriptError(f"{source}: {where}.rotate: needs axis (x, y or z) and angle_deg")
        tolerance = float(entry.get("tolerance_deg", 10.0))
        return Goal(name, kind, axis=AXES.index(axis), angle=math.radians(spec["angle_deg"]),
                    tolerance=math.radians(tolerance))
    tolerance = float(entry.get("tolerance", 0.015))
    if not tolerance > 0:
        raise TaskScriptError(f"{source}: {where}.tolerance must be > 0")
    axes = spec.get("axes", ["x", "y", "z"])
    if not isinstance(axes, list) or not axes or not set(axes) <= set(AXES):
        raise TaskScriptError(f"{source}: {where}.move.axes: a list of x, y, z, got {axes!r}")
    if ("position" in spec) == ("at" in spec):
        raise TaskScriptError(f"{source}: {where}.move: give position or at")
    if "position" in spec:
        position = _vector(spec["position"], f"{where}.move.position", source, allow_none=True)
        axes = [a for a, v in zip(AXES, position) if v is not None]
        return Goal(name, kind, position=position, axes=tuple(AXES.index(a) for a in axes), tolerance=tolerance)
    at = spec["at"]
    if not isinstance(at, dict) or "object" not in at:
        raise TaskScriptError(f"{source}: {where}.move.at: needs object")
    point = at.get("point", [0.0, 0.0, 0.0])
    if point == "grasp":
        try:
            point = list(BREAKFAST.object(at["object"]).grasp_point)
        except (KeyError, TypeError):
            raise TaskScriptError(f"{source}: {where}.move.at: {at['object']!r} has no grasp point") from None
    return Goal(name, kind, at_object=str(at["object"]), at_point=_vector(point, f"{where}.move.at.point", source),
                at_start=at.get("where", "now") == "start",
                offset=_vector(at.get("offset", [0.0, 0.0, 0.0]), f"{where}.move.at.offset", source),
                axes=tuple(AXES.index(a) for a in axes), tolerance=tolerance)


def _parse(data, source) -> TaskScript:
    if not isinstance(data, dict) or not isinstance(data.get("goals"), list) or not data["goals"]:
        raise TaskScriptError(f"{source}: expected a mapping with a non-empty goals list")
    unknown = set(data) - {"name", "gestures", "stream", "operator", "goals", "task_manager"}
    if unknown:
        raise TaskScriptError(f"{source}: unknown field(s) {sorted(unknown)}")
    gestures = data.get("gestures", "params/task_manager.yaml")
    if isinstance(gestures, str):
        path = Path(gestures)
        gestures = load_gesture_map(path if path.is_absolute() else REPO_ROOT / path)
    op = dict(data.get("operator") or {})
    fields = set(OperatorSettings.__dataclass_fields__)
    if set(op) - fields:
        raise TaskScriptError(f"{source}: operator: unknown field(s) {sorted(set(op) - fields)}")
    if "reaction_time_s" in op:
        low, high = op["reaction_time_s"]
        if not 0 <= low <= high:
            raise TaskScriptError(f"{source}: operator.reaction_time_s: expected [low, high] with 0 <= low <= high")
        op["reaction_time_s"] = (float(low), float(high))
    goals = tuple(_goal(e, i, source) for i, e in enumerate(data["goals"]))
    manager = dict(data.get("task_manager") or {})
    from gesture_hri.robot.task_logic import TaskConfig

    try:
        config = TaskConfig(**{k: v for k, v in manager.items() if k in TaskConfig.__dataclass_fields__})
    except (TypeError, ValueError) as exc:
        raise TaskScriptError(f"{source}: task_manager: {exc}") from None
    op.setdefault("step_m", config.linear_speed * config.jog_hold_time)
    op.setdefault("step_rad", config.angular_speed * config.jog_hold_time)
    return TaskScript(str(data.get("name", "task")), goals, dict(gestures), str(data.get("stream", "breakfast")),
                      OperatorSettings(**op), source, manager)


def goal_target(goal: Goal, objects: dict, start_objects: dict) -> np.ndarray | None:
    """Target tool position (m, NaN where not checked) of a move goal, or None while its object is unseen."""
    target = np.full(3, np.nan)
    if goal.at_object:
        poses = start_objects if goal.at_start else objects
        if goal.at_object not in poses:
            return None
        from scipy.spatial.transform import Rotation

        position, quaternion = poses[goal.at_object]
        point = np.asarray(position) + Rotation.from_quat(quaternion).apply(goal.at_point) + np.asarray(goal.offset)
        target[list(goal.axes)] = point[list(goal.axes)]
    else:
        for a in goal.axes:
            target[a] = goal.position[a]
    return target
