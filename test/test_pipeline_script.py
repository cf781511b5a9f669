"""scripts/run_pipeline.sh and its helpers: pipeline file, node command lines, run summary, clean shutdown."""
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import psutil
import pytest
import yaml

from gesture_hri.cli.main import main as cli_main
from gesture_hri.nodes import NODES
from gesture_hri.pipeline.config import PipelineConfigError, load_pipeline
from gesture_hri.pipeline.summary import DecisionRecord, RunRecord, format_summary, summarize
from gesture_hri.stream.compose import DYNAMIC, IDLE, STATIC

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts" / "run_pipeline.sh"


def test_default_pipeline_has_every_node_with_a_matching_params_file_and_a_closed_topic_graph():
    config = load_pipeline()
    names = [s.name for s in config.nodes + config.drivers]
    assert sorted(names) == sorted(NODES)
    assert {s.name for s in config.drivers} == {"glove_driver", "tracker_driver"}
    for spec in config.nodes:
        if spec.params is not None:
            assert spec.params.is_file()
            assert list(yaml.safe_load(spec.params.read_text())) == [spec.name], spec.params
    published = {t for s in config.nodes + config.drivers for t in s.publishes}
    for spec in config.nodes:
        assert set(spec.subscribes) <= published, (spec.name, set(spec.subscribes) - published)
    assert {s.name for s in config.nodes if s.models} == {"sg_classifier", "dg_classifier"}


def test_pipeline_file_errors_name_the_file_and_the_field(tmp_path):
    cases = {
        "nodes: [{name: no_such_node}]": "nodes[0].name",
        "nodes: [{name: fusion, params: params/missing.yaml}]": "nodes[0].params",
        "nodes: [{name: fusion, publishes: hand/frame}]": "nodes[0].publishes",
        "nodes: [{name: fusion, colour: red}]": "unknown field",
        "nodes: [{name: fusion}, {name: fusion}]": "listed twice",
        "drivers: []": "non-empty 'nodes'",
    }
    for text, expected in cases.items():
        path = tmp_path / "bad.yaml"
        path.write_text(text)
        with pytest.raises(PipelineConfigError, match="bad.yaml") as info:
            load_pipeline(path)
        assert expected in str(info.value), (text, str(info.value))


def test_nodes_command_prints_one_command_line_per_node_with_models_and_overrides(capsys):
    rc = cli_main(["pipeline", "nodes", "--models", "/m", "--set", "task_manager:jog_hold_time:=2.0"])
    assert rc == 0
    lines = [line.split("\t") for line in capsys.readouterr().out.splitlines()]
    by_name = {fields[0]: fields[1:] for fields in lines}
    assert list(by_name) == [s.name for s in load_pipeline().nodes]
    assert by_name["sg_classifier"][:4] == ["gesture-hri", "run", "sg_classifier", "--ros-args"]
    assert "models_dir:=/m" in by_name["sg_classifier"] and "models_dir:=/m" not in by_name["fusion"]
    tm = by_name["task_manager"]
    assert tm[tm.index("--params-file") + 1].endswith("params/task_manager.yaml")
    assert tm[-2:] == ["-p", "jog_hold_time:=2.0"]
    assert cli_main(["pipeline", "nodes", "--set", "nobody:x:=1"]) == 2
    assert cli_main(["pipeline", "nodes", "--set", "task_manager=1"]) == 2


def _record():
    """2 s replay from t = 10 s: a static SG6 then a dynamic DG1; the robot starts 30 ms after the SG6 decision."""
    start = 10_000_000_000
    ms = 1_000_000
    stamps = [start + k * 10 * ms for k in range(200)]
    phase = [IDLE] * 20 + [STATIC] * 60 + [IDLE] * 40 + [DYNAMIC] * 60 + [IDLE] * 20
    label = [""] * 20 + ["SG6"] * 60 + [""] * 40 + ["DG1"] * 60 + [""] * 20
    index = [-1] * 20 + [0] * 60 + [-1] * 40 + [1] * 60 + [-1] * 20
    trigger = stamps[50]
    decisions = [DecisionRecord(stamps[10] + 20 * ms, stamps[10], "SG3", 0, 0.85, False, 1, 0),
                 DecisionRecord(trigger + 20 * ms, trigger, "SG6", 0, 0.95, False, 1, 1),
                 DecisionRecord(stamps[150] + 20 * ms, stamps[150], "DG1", 1, 0.9, True, 30, 2)]
    twists = [(trigger + 25 * ms + k * 20 * ms, 0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0) for k in range(30)]
    tool = []
    for k in range(400):  # 250 Hz
        t = start + k * 4 * ms
        z = 0.3 + max(0, t - (trigger + 30 * ms)) * 1e-9 * 0.05 if t < trigger + 630 * ms else 0.33
        tool.append((t, 0.5, 0.0, z, 0.0, 1.0, 0.0, 0.0))
    return RunRecord(start_wall_ns=start, rate=1.0, source="test", truth_stamps_ns=stamps, truth_phase=phase,
                     truth_label=label, truth_index=index, decisions=decisions, twists=twists, tool=tool,
                     status=[(start, 6), (trigger + 30 * ms, 0)], hand_seq=list(range(190)), expected_frames=200)


def test_summary_scores_gestures_against_truth_and_measures_latency(tmp_path):
    record = _record()
    record.save(tmp_path / "record.json")
    summary = summarize(RunRecord.load(tmp_path / "record.json"))
    g = summary["gestures"]
    assert g["ground_truth"] == ["SG6", "DG1"] and g["decided"] == ["SG3", "SG6", "DG1"]
    assert g["true_positives"] == 2 and g["false_activations"] == 1 and g["early_commits"] == 1
    lat = summary["latency"]
    assert lat["frame_to_decision"]["n"] == 3 and lat["frame_to_decision"]["p50_ms"] == pytest.approx(20.0)
    assert lat["frame_to_twist"]["n"] == 1 and lat["frame_to_twist"]["p50_ms"] == pytest.approx(25.0)
    # first pose sample that moved: the 250 Hz sample after trigger + 30 ms
    assert lat["frame_to_motion"]["n"] == 1 and 30.0 < lat["frame_to_motion"]["p50_ms"] <= 34.0
    robot = summary["robot"]
    assert robot["displacement_m"] == pytest.approx([0.0, 0.0, 0.03], abs=1e-3)
    assert robot["still_at_end"] and robot["status_codes"] == {"STALE_COMMAND": 1, "NO_WARNING": 1}
    assert summary["frames"]["dropped_frames"] == 10
    text = format_summary(summary)
    assert "decided      (3): SG3 SG6 DG1" in text and "10 dropped" in text


def test_summary_replayed_at_a_rate_maps_stamps_to_publish_times():
    record = _record()
    record.rate = 2.0
    # at rate 2 the frame stamped start + 0.5 s is published at start + 0.25 s
    assert record.publish_time_ns(record.start_wall_ns + 500_000_000) == record.start_wall_ns + 250_000_000


def test_script_rejects_bad_arguments():
    for args, message in [(["--rate", "fast"], "--rate fast"), (["--colour"], "unknown argument"),
                          (["--bag", "/nonexistent/bag"], "no such bag")]:
        result = subprocess.run([str(SCRIPT), *args], capture_output=True, text=True, timeout=30)
        assert result.returncode == 2 and message in result.stderr, (args, result.stderr)
    result = subprocess.run([str(SCRIPT), "--help"], capture_output=True, text=True, timeout=30)
    assert result.returncode == 0 and "--scenario" in result.stdout and "Exit status" in result.stdout


ROBOT_ONLY = """
nodes:
  - {name: iiwa_sim, params: params/iiwa_sim.yaml, publishes: [/tool_pose], subscribes: [/servo/twist_cmd]}
  - {name: task_manager, params: params/task_manager.yaml, publishes: [/servo/twist_cmd], subscribes: [/tool_pose]}
  - {name: fusion, publishes: [/hand/frame], subscribes: [/glove/raw]}
"""


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_term_shuts_every_process_of_the_run_down(tmp_path, domain_id):
    pipeline = tmp_path / "robot_only.yaml"
    pipeline.write_text(ROBOT_ONLY)
    run_dir = tmp_path / "run"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([str(SCRIPT), "--live", "--pipeline", str(pipeline), "--run-dir", str(run_dir),
                             "--no-image"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 80
        while not (run_dir / "ready.json").exists():
            assert proc.poll() is None, proc.stdout.read()
            assert time.monotonic() < deadline, "graph did not come up"
            time.sleep(0.2)
        children = psutil.Process(proc.pid).children(recursive=True)
        names = " ".join(" ".join(c.cmdline()) for c in children)
        for node in ("iiwa_sim", "task_manager", "fusion", "pipeline monitor"):
            assert node in names
        assert json.loads((run_dir / "ready.json").read_text())["start_at"] == 0.0
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=40)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, out
    assert "interrupted (TERM)" in out
    gone, alive = psutil.wait_procs(children, timeout=5)
    assert not alive, [p.cmdline() for p in alive]
    assert (run_dir / "summary.json").is_file() and "run summary (live input" in out
    for node in ("iiwa_sim", "task_manager", "fusion", "monitor"):
        assert (run_dir / "logs" / f"{node}.log").is_file()
