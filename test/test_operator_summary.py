"""The task part of the run summary (wrong commands, repeats, success) and the run's pictures, from a small
hand-made record (no ROS)."""
import json

import numpy as np

from gesture_hri.pipeline.summary import DecisionRecord, RunRecord, format_summary, summarize
from gesture_hri.pipeline.video import render_run
from gesture_hri.robot.model import load_robot
from gesture_hri.stream.compose import IDLE, STATIC

T0 = 1_800_000_000 * 10**9
S = 10**9


def _record():
    record = RunRecord(start_wall_ns=T0, source="operator, task t")
    # performed: SG6 during 1-2 s, SG3 during 3-4 s (100 Hz truth)
    for k in range(500):
        t = T0 + k * S // 100
        gesture = 0 if 100 <= k < 200 else 1 if 300 <= k < 400 else -1
        record.truth_stamps_ns.append(t)
        record.truth_phase.append(STATIC if gesture >= 0 else IDLE)
        record.truth_label.append(["SG6", "SG3"][gesture] if gesture >= 0 else "")
        record.truth_index.append(gesture)
    # decided: SG6 right, SG2 while SG3 was performed (a wrong command), SG24 unmapped
    for t_s, label in ((1.3, "SG6"), (3.3, "SG2"), (4.5, "SG24")):
        stamp = T0 + int(t_s * S)
        record.decisions.append(DecisionRecord(stamp + 20_000_000, stamp, label, 0, 0.9, False, 0, 0))
    gestures = {"SG6": "jog_z_pos", "SG3": "jog_x_neg", "SG2": "jog_x_pos", "SG1": "stop"}
    record.operator_events = [
        {"t": 0.0, "event": "task_started", "task": "t", "reaction_s": 0.5, "gestures": gestures, "start_ns": T0},
        {"t": 0.0, "event": "goal_started", "goal": "up", "index": 0},
        {"t": 1.0, "event": "gesture", "label": "SG6", "command": "jog_z_pos", "reason": "up", "repeat": False},
        {"t": 3.0, "event": "gesture", "label": "SG3", "command": "jog_x_neg", "reason": "up", "repeat": True},
        {"t": 3.6, "event": "wrong_motion", "goal": "up", "velocity": [0.03, 0, 0, 0, 0, 0]},
        {"t": 4.8, "event": "goal_reached", "goal": "up", "after_s": 4.8},
        {"t": 4.8, "event": "task_done", "success": True, "completion_s": 4.8, "gestures": 2, "repeats": 1},
    ]
    q = load_robot("kuka_iiwa").home
    for k in range(6):
        t = T0 + k * S // 10
        record.tool.append((t, 0.58, 0.0, 0.32 + 0.01 * k, 1.0, 0.0, 0.0, 0.0))
        record.joints.append((t, *q))
        record.objects.setdefault("cereal_box", []).append((t, 0.55, -0.25, 0.11, 0, 0, 0, 1.0))
    record.end_ns = T0 + 5 * S
    return record


def test_task_summary_counts_wrong_commands_repeats_and_success():
    summary = summarize(_record())
    task = summary["task"]
    assert task["success"] and task["completion_s"] == 4.8
    assert task["gestures_performed"] == 2 and task["repeats"] == 1 and task["wrong_way_stops"] == 1
    assert task["wrong_commands"] == 1 and task["wrong_command_list"][0]["label"] == "SG2"
    assert task["goals_reached"] == ["up"] and task["gave_up"] == []
    assert task["path_length_m"] == summary["robot"]["path_length_m"] > 0.04
    text = format_summary(summary)
    assert "task t: SUCCESS, completion 4.8 s" in text and "1 wrong commands executed" in text
    json.dumps(summary)


def test_pictures_of_a_run(tmp_path):
    out = render_run(_record(), tmp_path)
    from PIL import Image

    assert Image.open(out["final_scene"]).size == (1280, 720)
    assert Image.open(out["timeline"]).size[0] > 800
    import imageio.v2 as imageio

    reader = imageio.get_reader(out["video"])
    frames = [f for f in reader]
    assert out["video"].suffix == ".mp4" and len(frames) == 6 and frames[0].shape[:2] == (288, 512)
    assert not np.all(frames[0] == frames[0][0, 0])  # a scene, not a blank frame
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left behind
