"""What a pipeline run recorded, and its summary: gestures versus ground truth, commands, robot motion, latency.

Plain Python (no ROS): the monitor (`gesture-hri pipeline monitor`) fills a
:class:`RunRecord` from the live topics; :func:`summarize` turns it into plain
numbers (JSON), :func:`format_summary` into the text the script prints.

Times: ``*_ns`` are wall-clock epoch nanoseconds (receive times, or the stamps
iiwa_sim and the task manager put on their messages, which are wall time).
Sensor stamps of replayed frames keep the recorded spacing from the replay
start (docs/architecture.md), so the frame stamped ``s`` was published at
``start_wall_ns + (s - start_wall_ns) / rate``: :meth:`RunRecord.publish_time_ns`.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from gesture_hri.atomic_io import write_text_atomic
from gesture_hri.online.scoring import ScoredDecision, score_stream
from gesture_hri.robot.status import ServoCode
from gesture_hri.robot.task_logic import JOYSTICK
from gesture_hri.stream.compose import DYNAMIC, STATIC, GestureEvent

MOTION_EPS_M = 1e-7
"""m: a tool-pose sample that moved more than this from the previous one (or turned MOTION_EPS_RAD) is motion."""
MOTION_EPS_RAD = 1e-6
MONITOR_LAG_S = 0.05
"""s: how much earlier than the run monitor the task manager and the robot may act on a decision."""


@dataclass
class DecisionRecord:
    receive_ns: int
    stamp_ns: int  # sensor stamp of the frame that triggered the decision
    label: str
    kind: int
    score: float
    early: bool
    elapsed_frames: int
    segment_id: int


@dataclass
class RunRecord:
    """Everything the summary needs, as recorded by the monitor."""

    start_wall_ns: int = 0  # wall time of the replay's first frame (0: live input)
    rate: float = 1.0
    source: str = ""
    truth_stamps_ns: list = field(default_factory=list)
    truth_phase: list = field(default_factory=list)
    truth_label: list = field(default_factory=list)
    truth_index: list = field(default_factory=list)
    decisions: list = field(default_factory=list)  # DecisionRecord
    twists: list = field(default_factory=list)  # (receive_ns, stamp_ns, vx, vy, vz, wx, wy, wz)
    gripper: list = field(default_factory=list)  # (receive_ns, close)
    tool: list = field(default_factory=list)  # (stamp_ns, x, y, z, qx, qy, qz, qw)
    status: list = field(default_factory=list)  # (receive_ns, code)
    task: list = field(default_factory=list)  # (receive_ns, mode, last_gesture, last_command, pending)
    hand_seq: list = field(default_factory=list)  # seq of each /hand/frame received
    expected_frames: int = 0  # glove frames of the replayed recording (0: unknown)
    end_ns: int = 0
    failure: str = ""
    warnings: list = field(default_factory=list)
    interrupted: str = ""  # TERM / Ctrl-C of a replay: "before_replay" (no frame was due yet) or "during_replay"
    operator_events: list = field(default_factory=list)  # the simulated operator's /operator/events (dicts)
    joints: list = field(default_factory=list)  # (stamp_ns, q1..qn) every 0.1 s, for the run video
    objects: dict = field(default_factory=dict)  # object -> [(stamp_ns, x, y, z, qx, qy, qz, qw)] every 0.1 s

    def publish_time_ns(self, stamp_ns: int) -> int:
        """Wall time at which the replayed frame stamped ``stamp_ns`` was published (the stamp itself when live)."""
        if not self.start_wall_ns:
            return int(stamp_ns)
        return self.start_wall_ns + int((stamp_ns - self.start_wall_ns) / self.rate)

    def save(self, path) -> Path:
        """Write the record as JSON (for re-plotting and offline checks)."""
        return write_text_atomic(path, json.dumps(asdict(self)))

    @classmethod
    def load(cls, path) -> "RunRecord":
        """The record at ``path``; ValueError naming the file when it is no run record (corrupt, or not ours)."""
        try:
            data = json.loads(Path(path).read_text())
            data["decisions"] = [DecisionRecord(**d) for d in data["decisions"]]
            return cls(**data)
        except (json.JSONDecodeError, UnicodeDecodeError, TypeError, KeyError) as exc:
            raise ValueError(f"{path}: not a run record of the monitor ({type(exc).__name__}: {exc})") from None


def truth_events(record: RunRecord) -> list[GestureEvent]:
    """The gestures of the ground truth (one per gesture_index), spans from its STATIC/DYNAMIC frames."""
    stamps = np.asarray(record.truth_stamps_ns, dtype=np.int64)
    phase = np.asarray(record.truth_phase)
    index = np.asarray(record.truth_index)
    labels = np.asarray(record.truth_label, dtype=object)
    events = []
    for i in np.unique(index[(index >= 0) & np.isin(phase, (STATIC, DYNAMIC))]):
        rows = np.flatnonzero((index == i) & np.isin(phase, (STATIC, DYNAMIC)))
        kind = "dynamic" if phase[rows[0]] == DYNAMIC else "static"
        events.append(GestureEvent(int(i), str(labels[rows[0]]), kind, int(stamps[rows].min()),
                                   int(stamps[rows].max()), -1, -1, -1))
    return sorted(events, key=lambda e: e.start_stamp)


def tool_motion(record: RunRecord) -> tuple[np.ndarray, np.ndarray]:
    """(stamps_ns, moving) of the /tool_pose samples: moving = changed since the previous sample."""
    return _tool_motion(record.tool)


def still_at_end(record: RunRecord) -> bool:
    """Whether the last three /tool_pose samples did not move (each against the one before)."""
    return not _tool_motion(record.tool[-4:])[1].any()


def _tool_motion(rows) -> tuple[np.ndarray, np.ndarray]:
    tool = np.asarray(rows, dtype=float).reshape(-1, 8)
    if len(tool) < 2:
        return tool[:, 0].astype(np.int64), np.zeros(len(tool), bool)
    step = np.linalg.norm(np.diff(tool[:, 1:4], axis=0), axis=1)
    dq = np.abs(np.sum(tool[1:, 4:] * tool[:-1, 4:], axis=1)).clip(max=1.0)
    turn = 2 * np.arccos(dq)
    moving = np.r_[False, (step > MOTION_EPS_M) | (turn > MOTION_EPS_RAD)]
    return tool[:, 0].astype(np.int64), moving


def _percentiles(values_s) -> dict:
    values = np.asarray(values_s, dtype=float) * 1e3
    if not len(values):
        return {"n": 0, "p50_ms": None, "p99_ms": None, "max_ms": None}
    return {"n": int(len(values)), "p50_ms": float(np.percentile(values, 50)),
            "p99_ms": float(np.percentile(values, 99)), "max_ms": float(values.max())}


def motion_latencies(record: RunRecord, window_s: float = 0.5) -> list[dict]:
    """Per decision: triggering frame -> decision received, -> first twist, -> first robot motion.

    A decision's robot response is looked for from ``MONITOR_LAG_S`` before the
    monitor received it (the task manager and the robot may act on it before the
    monitor has it), not before its triggering frame, until ``window_s`` after it or
    the next decision's start. The robot counts as starting for a decision only if
    it was still then and a non-zero twist followed that the task manager did not send in
    joystick mode (its /task/state up to ``MONITOR_LAG_S`` after the twist; a joystick
    twist follows the hand past its deadband: when it comes is the hand's doing, not the
    graph's latency); otherwise the motion fields are None (stop, gripper, joystick,
    unmapped gestures, or a robot already moving).
    """
    twists = np.asarray([t for t in record.twists if np.any(np.asarray(t[2:]) != 0.0)], dtype=float).reshape(-1, 8)
    stamps, moving = tool_motion(record)
    task_ns = np.asarray([row[0] for row in record.task], dtype=np.int64)
    out = []
    window, lag = int(window_s * 1e9), int(MONITOR_LAG_S * 1e9)
    triggers = [record.publish_time_ns(d.stamp_ns) for d in record.decisions]
    # (a static gesture decided after the end-pose dwell shares its DG's trigger: it starts at its own receipt)
    starts = [max(t, d.receive_ns - lag) for t, d in zip(triggers, record.decisions)]
    for k, d in enumerate(record.decisions):
        trigger, start = triggers[k], starts[k]
        entry = {"label": d.label, "early": d.early, "trigger_ns": trigger,
                 "decision_s": (d.receive_ns - trigger) * 1e-9, "twist_s": None, "motion_s": None}
        # a twist or motion belongs to the decision that started latest before it
        until = min([d.receive_ns + window] + [s for j, s in enumerate(starts) if j != k and s > start])
        after = twists[(twists[:, 0] >= start) & (twists[:, 0] <= until)]
        before = np.flatnonzero(stamps < start)
        still = len(before) == 0 or not moving[before[-1]]
        # (the task manager sends a decision's first twist before its /task/state: the mode it switched to is
        # the one in effect shortly after that twist)
        if len(after) and still and not _in_mode(record.task, task_ns, int(after[0, 0]) + lag, JOYSTICK):
            entry["twist_s"] = (after[0, 0] - trigger) * 1e-9
            started = stamps[(stamps >= start) & moving]
            if len(started) and started[0] <= until:
                entry["motion_s"] = (started[0] - trigger) * 1e-9
        out.append(entry)
    return out


def _in_mode(task_rows, task_ns, at_ns: int, mode: str) -> bool:
    """Whether the task manager's latest /task/state at or before ``at_ns`` was in ``mode``."""
    k = int(np.searchsorted(task_ns, at_ns, side="right")) - 1
    return k >= 0 and task_rows[k][1] == mode


def moving_seconds(stamps, moving) -> float:
    """Time the tool moved: the spacing before each sample that moved, the spacing before a motion's first
    sample at most that of the moving samples (iiwa_sim publishes a still arm's pose at a low rate)."""
    if len(stamps) < 2:
        return 0.0
    dt = np.diff(stamps).astype(float)
    runs = moving[1:] & moving[:-1]
    onset = moving[1:] & ~moving[:-1]
    if runs.any():
        dt[onset] = np.minimum(dt[onset], np.median(dt[runs]))
    return float(np.sum(dt[moving[1:]]) * 1e-9)


def robot_motion(record: RunRecord) -> dict:
    """Path length, displacement, rotation, top speed and status codes of the tool."""
    tool = np.asarray(record.tool, dtype=float).reshape(-1, 8)
    codes = {}
    for _, code in record.status:
        name = ServoCode(code).name if code in ServoCode._value2member_map_ else str(code)
        codes[name] = codes.get(name, 0) + 1
    stamps, moving = tool_motion(record)
    result = {"tool_samples": int(len(tool)), "status_codes": codes,
              "moving_s": moving_seconds(stamps, moving),
              "last_motion_ns": int(stamps[moving][-1]) if moving.any() else None,
              "still_at_end": still_at_end(record)}
    if len(tool) < 2:
        return result
    from scipy.spatial.transform import Rotation

    p = tool[:, 1:4]
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    dt = np.diff(tool[:, 0]) * 1e-9
    speed = np.divide(steps, dt, out=np.zeros_like(steps), where=dt > 0)
    turned = (Rotation.from_quat(tool[0, 4:]).inv() * Rotation.from_quat(tool[-1, 4:])).magnitude()
    result.update({
        "start_position_m": p[0].tolist(), "end_position_m": p[-1].tolist(),
        "displacement_m": (p[-1] - p[0]).tolist(), "path_length_m": float(steps.sum()),
        "max_speed_m_s": float(np.percentile(speed, 99.5)) if len(speed) else 0.0,
        "rotation_deg": float(np.degrees(turned)),
    })
    return result


def summarize(record: RunRecord, tolerance_s: float = 0.6) -> dict:
    """The run summary as plain numbers (JSON-ready)."""
    events = truth_events(record)
    latencies = motion_latencies(record)
    scored = [ScoredDecision(d.stamp_ns, d.label, d.early) for d in record.decisions]
    gestures = {"ground_truth": [e.label for e in events], "decided": [d.label for d in record.decisions]}
    if events:
        score = score_stream(scored, events, record.truth_stamps_ns, record.truth_phase, tolerance_s)
        numbers = score.summary()
        gestures.update({k: numbers[k] for k in ("events", "decisions", "true_positives", "precision", "recall",
                                                  "f1", "false_activations", "early_commits", "confusion",
                                                  "held_from_start")})
    origin = record.start_wall_ns or (record.decisions[0].receive_ns if record.decisions else 0)
    gestures["timeline"] = [
        {"t_s": round((lat["trigger_ns"] - origin) * 1e-9, 3), "label": d.label, "score": round(d.score, 3),
         "early": d.early, "motion_ms": None if lat["motion_s"] is None else round(1e3 * lat["motion_s"], 1)}
        for d, lat in zip(record.decisions, latencies)]
    nonzero = [t for t in record.twists if np.any(np.asarray(t[2:]) != 0.0)]
    commands = {"twists": len(record.twists), "nonzero_twists": len(nonzero),
                "gripper": ["close" if c else "open" for _, c in record.gripper],
                "task_commands": [c for _, _, _, c, _ in _changes(record.task, 3) if c]}
    seqs = np.asarray(record.hand_seq, dtype=np.int64)
    frames = {"expected_glove_frames": record.expected_frames, "fused_frames_received": int(len(seqs)),
              "fused_frames_produced": int(seqs.max() + 1) if len(seqs) else 0}
    if record.expected_frames and not record.failure and not record.interrupted:
        frames["dropped_frames"] = max(record.expected_frames - frames["fused_frames_produced"], 0)
    summary = {
        "source": record.source, "rate": record.rate, "failure": record.failure or None,
        "interrupted": record.interrupted or None, "warnings": list(record.warnings),
        "duration_s": (record.end_ns - origin) * 1e-9 if record.end_ns and origin else None,
        "gestures": gestures, "commands": commands, "robot": robot_motion(record), "frames": frames,
        "latency": {
            "frame_to_decision": _percentiles([e["decision_s"] for e in latencies]),
            "frame_to_twist": _percentiles([e["twist_s"] for e in latencies if e["twist_s"] is not None]),
            "frame_to_motion": _percentiles([e["motion_s"] for e in latencies if e["motion_s"] is not None]),
        },
    }
    if record.operator_events:
        summary["task"] = task_metrics(record, events, summary["robot"])
    return summary


def wrong_commands(record: RunRecord, events: list[GestureEvent], command_of: dict, tolerance_s: float = 0.6) -> list:
    """Decisions the task manager turned into a command other than the one performed: the decided label is
    mapped (``command_of``: label -> command) and differs from every gesture performed within ``tolerance_s``
    of its triggering frame and from the last one begun before it (the hand keeps its shape while waiting)."""
    wrong = []
    margin = int(tolerance_s * 1e9)
    for d in record.decisions:
        if d.label not in command_of:
            continue
        near = [e.label for e in events if e.start_stamp - margin <= d.stamp_ns <= e.end_stamp + margin]
        begun = [e.label for e in events if e.start_stamp <= d.stamp_ns]
        if d.label not in near + begun[-1:]:
            wrong.append({"label": d.label, "command": command_of[d.label], "performed": near})
    return wrong


def task_metrics(record: RunRecord, events: list[GestureEvent], robot: dict) -> dict:
    """Task success, completion time, gestures performed, repeats, wrong commands, goals, robot path length."""
    ops = record.operator_events
    started = next((e for e in ops if e["event"] == "task_started"), {})
    done = next((e for e in ops if e["event"] == "task_done"), None)
    gestures = [e for e in ops if e["event"] == "gesture"]
    wrong = wrong_commands(record, events, started.get("gestures", {}))
    return {
        "task": started.get("task", ""), "reaction_s": started.get("reaction_s"),
        "success": bool(done and done["success"]), "done": done is not None,
        "completion_s": done["completion_s"] if done else None,
        "gestures_performed": len(gestures), "repeats": sum(bool(e["repeat"]) for e in gestures),
        "wrong_way_stops": sum(e["event"] == "wrong_motion" for e in ops),
        "wrong_commands": len(wrong), "wrong_command_list": wrong,
        "goals_reached": [e["goal"] for e in ops if e["event"] == "goal_reached"],
        "gave_up": [e["goal"] for e in ops if e["event"] == "gave_up"],
        "path_length_m": robot.get("path_length_m", 0.0),
    }


def _changes(rows, column: int):
    """Rows whose ``column`` differs from the previous row's."""
    last = object()
    for row in rows:
        if row[column] != last:
            last = row[column]
            yield row


def format_summary(summary: dict) -> str:
    """Human-readable summary (what run_pipeline.sh prints at the end)."""
    g, c, r, lat, f = (summary[k] for k in ("gestures", "commands", "robot", "latency", "frames"))
    lines = [f"run summary ({summary['source']}, rate {summary['rate']:g})"]
    if summary.get("failure"):
        lines.append(f"  FAILURE: {summary['failure']}")
    interrupted = summary.get("interrupted")
    if interrupted:
        lines.append("  INTERRUPTED " + ("before the replay started: no frame was replayed"
                                         if interrupted == "before_replay" else "during the replay"))
    lines += [f"  warning: {w}" for w in summary.get("warnings", [])]
    task = summary.get("task")
    if task:
        outcome = "SUCCESS" if task["success"] else (f"FAILED (gave up on: {', '.join(task['gave_up'])})"
                                                      if task["gave_up"] else "NOT DONE")
        completion = f"{task['completion_s']:.1f} s" if task["completion_s"] is not None else "-"
        lines.append(f"  task {task['task']}: {outcome}, completion {completion}, {len(task['goals_reached'])} goals "
                     f"reached, {task['gestures_performed']} gestures performed ({task['repeats']} repeats), "
                     f"{task['wrong_commands']} wrong commands executed ({task['wrong_way_stops']} wrong-way stops), "
                     f"robot path {task['path_length_m']:.3f} m")
    lines.append(f"  ground truth ({len(g['ground_truth'])}): {' '.join(g['ground_truth']) or '-'}")
    lines.append(f"  decided      ({len(g['decided'])}): {' '.join(g['decided']) or '-'}")
    if "f1" in g:
        lines.append(f"  correct {g['true_positives']}/{g['events']}, precision {g['precision']:.2f}, "
                     f"recall {g['recall']:.2f}, false activations {g['false_activations']}, "
                     f"early commits {g['early_commits']}" + (
                         f" ({g['held_from_start']} held from the start, not decided: not counted)"
                         if g.get("held_from_start") else ""))
    lines.append(f"  commands: {c['nonzero_twists']} jog twists ({c['twists']} incl. stops), gripper "
                 f"{' '.join(c['gripper']) or '-'}; task: {' '.join(c['task_commands']) or '-'}")
    if "path_length_m" in r:
        d = ", ".join(f"{v:+.3f}" for v in r["displacement_m"])
        lines.append(f"  robot: path {r['path_length_m']:.3f} m, displacement ({d}) m, rotation "
                     f"{r['rotation_deg']:.1f} deg, moving {r['moving_s']:.1f} s, "
                     f"{'still' if r['still_at_end'] else 'MOVING'} at the end")
    lines.append("  servo status: " + (", ".join(f"{k} x{v}" for k, v in sorted(r["status_codes"].items())) or "-"))
    for name, entry in lat.items():
        if entry["n"]:
            lines.append(f"  latency {name.replace('_', ' ')}: p50 {entry['p50_ms']:.1f} ms, "
                         f"p99 {entry['p99_ms']:.1f} ms (n={entry['n']})")
    if f.get("expected_glove_frames") and interrupted == "before_replay":
        lines.append(f"  frames: none replayed of {f['expected_glove_frames']} glove frames (interrupted first)")
    elif f.get("expected_glove_frames"):
        lines.append(f"  frames: {f['fused_frames_produced']} fused of {f['expected_glove_frames']} glove frames "
                     + (f"({f['dropped_frames']} dropped)" if "dropped_frames" in f else "(run stopped early)"))
    return "\n".join(lines)
