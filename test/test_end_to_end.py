"""End to end: scripts/run_pipeline.sh runs the whole graph (separate processes) on a composed stream.

- a short stream of gestures that map to robot moves: the recognised sequence and the motion;
- the recorded sensor topics replayed into a fresh graph, composed (each group of the pipeline file in one
  process), give the same decisions, and the script's stop closes every node of each group;
- a node killed mid-run: the robot halts and the script names the node and exits non-zero.

Models: $GESTURE_HRI_TEST_MODELS, else models/ (models-synthetic/ without the UC2017 files: the
stream is then composed on the SYNTHETIC static set) if trained, else the session's models of
`deployed_models_dir` (test/conftest.py: the deployed SG model, small DG models; these streams
hold static gestures only). Latencies are measured by bench/pipeline.py and
bench/robot.py, not asserted here.
"""
import json
import os
import re
import signal
import subprocess
from pathlib import Path

import numpy as np
import psutil
import pytest
from geometry_msgs.msg import PoseStamped

from gesture_hri.ros import qos

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts" / "run_pipeline.sh"

# The first gesture after the opening pause has no movement before it, hence no static sample:
# SG24 (unmapped) opens the stream. Then jog up (SG6), jog +x (SG2), stop (SG1), jog -y (SG5).
SCENARIO = """
name: e2e
subjects: [3]
seed: 3
start: {position_cm: [90.0, -10.0, 10.0], yaw_deg: -80.0}
glove: {rate_hz: 100, jitter_ms: 1.0}
tracker: {rate_hz: 120, jitter_ms: 1.0, clock_offset_ms: 3.0}
transition: {duration_s: [0.5, 0.7], move_cm: [2.0, 4.0], turn_deg: [0.0, 5.0]}
sequence:
  - {idle: 0.5}
  - {static: SG24, hold_s: 1.2}
  - {static: SG6, hold_s: 1.5}
  - {static: SG2, hold_s: 1.5}
  - {static: SG1, hold_s: 1.2}
  - {static: SG5, hold_s: 1.5}
  - {static: SG24, hold_s: 1.0}
"""
EXPECTED = ["SG6", "SG2", "SG1", "SG5", "SG24"]


@pytest.fixture(scope="module")
def models_dir(deployed_models_dir):
    return deployed_models_dir


def run_env(domain_id):
    return dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONUNBUFFERED="1")


def run_script(args, domain_id, timeout=200):
    return subprocess.run([str(SCRIPT), *args], env=run_env(domain_id), capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def first_run(tmp_path_factory, models_dir):
    from gesture_hri.ros.graph import fresh_domain_id

    tmp = tmp_path_factory.mktemp("e2e")
    scenario = tmp / "e2e.yaml"
    scenario.write_text(SCENARIO)
    run_dir = tmp / "run"
    result = run_script(["--scenario", str(scenario), "--models", str(models_dir), "--run-dir", str(run_dir),
                         "--record"], fresh_domain_id())
    return run_dir, result


@pytest.mark.timeout(300)
def test_whole_graph_recognises_the_gestures_and_moves_the_robot(first_run):
    run_dir, result = first_run
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert "run summary" in result.stdout and "correct" in result.stdout
    g = summary["gestures"]
    assert g["ground_truth"] == ["SG24"] + EXPECTED[:-1] + ["SG24"]
    assert g["decided"] == EXPECTED, g
    assert g["false_activations"] == 0 and summary["frames"]["dropped_frames"] == 0
    assert summary["warnings"] == []  # the drivers were up (armed) before the start time was sent
    assert "they wait for the start time" in result.stdout
    # SG6: +z, SG2: +x, SG5: -y, each for jog_hold_time (0.6 s) at 0.05 m/s = 3 cm
    dx, dy, dz = summary["robot"]["displacement_m"]
    assert 0.02 < dz < 0.04 and 0.02 < dx < 0.04 and -0.04 < dy < -0.02, (dx, dy, dz)
    assert summary["robot"]["still_at_end"]
    assert summary["commands"]["task_commands"][:2] == ["jog_z_pos", "jog_x_pos"]
    assert summary["latency"]["frame_to_motion"]["n"] >= 2  # measured (bench/pipeline.py reports it)
    for name in ("final_scene.png", "trajectory.png", "record.json", "summary.txt"):
        assert (run_dir / name).is_file(), name
    assert (run_dir / "final_scene.png").read_bytes()[:4] == b"\x89PNG"
    for node in ("fusion", "segmentation", "sg_classifier", "dg_classifier", "decision", "task_manager",
                 "iiwa_sim", "glove_driver", "tracker_driver"):
        assert (run_dir / "logs" / f"{node}.log").is_file(), node


@pytest.mark.timeout(300)
def test_recorded_run_replayed_into_a_fresh_graph_gives_the_same_decisions(first_run, models_dir, tmp_path,
                                                                          domain_id):
    run_dir, first = first_run
    assert first.returncode == 0, first.stderr[-3000:]
    from gesture_hri.stream.bag import bag_info

    recorded = run_dir / "recorded"
    counts = {t: e["count"] for t, e in bag_info(recorded)["topics"].items()}
    original = {t: e["count"] for t, e in bag_info(run_dir / "stream")["topics"].items()}
    assert counts == original, "bag record lost messages"
    # composed (each group of params/pipeline.yaml in one process): it decides as the separate processes did
    result = run_script(["--bag", str(recorded), "--models", str(models_dir), "--run-dir", str(tmp_path / "replay"),
                         "--no-image", "--composed"], domain_id)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    replayed = json.loads((tmp_path / "replay" / "summary.json").read_text())
    before = json.loads((run_dir / "summary.json").read_text())
    assert replayed["gestures"]["decided"] == before["gestures"]["decided"]
    # the script's stop reached every node of each group: each one's close() ran (its counters at exit)
    logs = {group: (tmp_path / "replay" / "logs" / f"{group}.log").read_text() for group in ("recognition", "robot")}
    for node in ("fusion", "segmentation", "sg_classifier", "dg_classifier"):
        assert any(f"[{node}]" in line and "at exit" in line for line in logs["recognition"].splitlines()), \
            (node, logs["recognition"][-3000:])
    assert "[iiwa_sim]" in logs["robot"] and "control periods in" in logs["robot"], logs["robot"][-3000:]
    assert not any("Traceback" in text or "FATAL" in text for text in logs.values()), logs
    # the recognition group's nodes handed each other their messages in-process (params/pipeline.yaml)
    delivered = re.search(r"run-group recognition: (\d+) messages delivered in-process", logs["recognition"])
    assert delivered and int(delivered.group(1)) > 1000 and "in-process delivery off" not in logs["recognition"]
    assert "messages delivered in-process" not in logs["robot"]
    # The robot's motion follows the decisions' wall-clock timing (jog hold time, stale-command
    # halts when a loaded machine delays the twist stream), so it matches to within half a jog (3 cm).
    np.testing.assert_allclose(replayed["robot"]["displacement_m"], before["robot"]["displacement_m"], atol=0.015)


KILL_SCENARIO = SCENARIO.replace("""  - {static: SG6, hold_s: 1.5}
  - {static: SG2, hold_s: 1.5}
  - {static: SG1, hold_s: 1.2}
  - {static: SG5, hold_s: 1.5}
  - {static: SG24, hold_s: 1.0}""", """  - {static: SG6, hold_s: 4.0}
  - {idle: 3.0}""")


@pytest.mark.timeout(300)
def test_a_node_killed_mid_run_halts_the_robot_and_fails_the_script(tmp_path, models_dir, domain_id, probe):
    scenario = tmp_path / "kill.yaml"
    scenario.write_text(KILL_SCENARIO)
    poses = probe.collect(PoseStamped, "/tool_pose", qos.SENSOR)
    proc = subprocess.Popen([str(SCRIPT), "--scenario", str(scenario), "--models", str(models_dir),
                             "--run-dir", str(tmp_path / "run"), "--no-image",
                             "--set", "task_manager:jog_hold_time:=5.0"],
                            env=run_env(domain_id), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def moving():
        recent = [m.pose.position for _, m in list(poses)[-3:]]
        return len(recent) == 3 and abs(recent[-1].z - recent[0].z) > 1e-6

    try:
        assert probe.wait_for(moving, timeout=120.0), "the robot never started moving"
        victim = next(p for p in psutil.Process(proc.pid).children(recursive=True)
                      if "task_manager" in p.cmdline() and "run" in p.cmdline())
        victim.send_signal(signal.SIGKILL)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, out[-2000:] + err[-2000:]
    assert "node 'task_manager' died" in err and "last lines of" in err and "task_manager.log" in err
    # The robot stopped by itself because the commands went stale, long before the 5 s jog (25 cm at
    # 0.05 m/s) would have ended: it was killed as soon as the tool moved (how fast it halts: bench/robot.py).
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert "task_manager" in summary["failure"] and summary["robot"]["still_at_end"]
    assert "STALE_COMMAND" in summary["robot"]["status_codes"]
    assert 0.0 < summary["robot"]["displacement_m"][2] < 0.1, summary["robot"]["displacement_m"]
