"""scripts/run_pipeline.sh and its helpers: pipeline file, node command lines, run summary, clean shutdown."""
import json
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import psutil
import pytest
import yaml

from gesture_hri.cli.main import main as cli_main
from gesture_hri.nodes import NODES
from gesture_hri.pipeline.config import PipelineConfigError, load_pipeline
from gesture_hri.pipeline.summary import DecisionRecord, RunRecord, format_summary, summarize
from gesture_hri.ros.graph import wait_until
from gesture_hri.stream.compose import DYNAMIC, IDLE, STATIC

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts" / "run_pipeline.sh"


def test_default_pipeline_has_every_node_with_a_matching_params_file_and_a_closed_topic_graph():
    config = load_pipeline()
    names = [s.name for s in config.nodes + config.drivers + (config.operator,)]
    assert sorted(names) == sorted(NODES)
    assert {s.name for s in config.drivers} == {"glove_driver", "tracker_driver"}
    assert set(config.operator.publishes) >= {"/glove/raw", "/tracker/pose"}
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
        "nodes: [{name: fusion}]\ngroups: [fusion]": "expected a mapping",
        "nodes: [{name: fusion}]\ngroups: {g: [fusion, iiwa_sim]}": "'iiwa_sim' is not one of the pipeline's nodes",
        "nodes: [{name: fusion}]\ngroups: {g: [fusion], h: [fusion]}": "already in group 'g'",
        "nodes: [{name: fusion}]\ngroups: {g: []}": "non-empty list",
        "nodes: [{name: fusion}, {name: decision}]\ngroups: {fusion: [decision]}": "may not have a node's name",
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
    """2 s replay from t = 10 s: a static SG6 then a dynamic DG1; the robot starts 30 ms after the SG6 decision's
    triggering frame (10 ms after the monitor has the decision)."""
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


def test_motion_latency_is_measured_when_the_robot_moves_before_the_monitor_has_the_decision():
    from dataclasses import replace

    from gesture_hri.pipeline.summary import motion_latencies

    record = _record()  # the robot starts 30 ms after the SG6 decision's triggering frame
    late = [replace(d, receive_ns=d.receive_ns + 40_000_000) if d.label == "SG6" else d for d in record.decisions]
    (sg6,) = [e for e in motion_latencies(replace(record, decisions=late)) if e["label"] == "SG6"]
    assert sg6["decision_s"] == pytest.approx(0.060) and 0.030 < sg6["motion_s"] <= 0.034
    assert sg6["twist_s"] == pytest.approx(0.025)
    # a static gesture decided after the end-pose dwell shares the DG's trigger: the DG's motion is not its own
    dwelled = DecisionRecord(late[1].receive_ns + 1_500_000_000, late[1].stamp_ns, "SG7", 0, 0.9, False, 1, 1)
    entries = motion_latencies(replace(record, decisions=late[:2] + [dwelled] + late[2:]))
    assert [e["label"] for e in entries if e["motion_s"] is not None] == ["SG6"]


def test_a_joystick_twist_is_the_hands_doing_not_a_reaction_to_the_decision():
    from dataclasses import replace

    from gesture_hri.pipeline.summary import motion_latencies

    record = _record()
    sg6 = record.decisions[1]
    ms = 1_000_000
    for mode, expected in (("JOG", 0.025), ("JOYSTICK", None)):
        task = [(record.start_wall_ns, "IDLE", "", "", ""), (sg6.receive_ns, mode, "SG6", "x", "")]
        (entry,) = [e for e in motion_latencies(replace(record, task=task)) if e["label"] == "SG6"]
        assert entry["twist_s"] == (None if expected is None else pytest.approx(expected)), mode
        assert (entry["motion_s"] is None) == (expected is None), mode
    twist_ns = record.twists[0][0]
    # the task manager sends a decision's first twist, then its state: leaving joystick mode for a jog counts
    task = [(record.start_wall_ns, "JOYSTICK", "DG3", "joystick", ""), (twist_ns + ms, "JOG", "SG6", "x", "")]
    (entry,) = [e for e in motion_latencies(replace(record, task=task)) if e["label"] == "SG6"]
    assert entry["twist_s"] == pytest.approx(0.025) and entry["motion_s"] is not None
    # the mode is the one the decision put it in, not a later decision's
    task = [(record.start_wall_ns, "IDLE", "", "", ""), (sg6.receive_ns, "JOG", "SG6", "x", ""),
            (sg6.receive_ns + 100 * ms, "JOYSTICK", "DG3", "joystick", "")]
    (entry,) = [e for e in motion_latencies(replace(record, task=task)) if e["label"] == "SG6"]
    assert entry["twist_s"] == pytest.approx(0.025)


def test_moving_time_does_not_count_the_still_rate_gap_before_a_motion():
    from gesture_hri.pipeline.summary import moving_seconds

    ms = 1_000_000
    # still at 10 Hz, then 0.2 s of motion sampled at 250 Hz (4 ms), then still again
    stamps = np.r_[np.arange(0, 500, 100), 504 + np.arange(50) * 4, 704 + np.arange(0, 500, 100)] * ms
    moving = np.r_[np.zeros(5, bool), np.ones(50, bool), np.zeros(5, bool)]
    assert moving_seconds(stamps, moving) == pytest.approx(0.200)
    assert moving_seconds(stamps[:1], moving[:1]) == 0.0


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


def test_summary_of_a_run_interrupted_before_the_replay_reports_no_drops(tmp_path):
    record = RunRecord(rate=1.0, source="bag b", expected_frames=500, interrupted="before_replay")
    summary = summarize(record)
    assert summary["interrupted"] == "before_replay" and "dropped_frames" not in summary["frames"]
    text = format_summary(summary)
    assert "INTERRUPTED before the replay started: no frame was replayed" in text and "dropped" not in text
    record.save(tmp_path / "record.json")
    assert RunRecord.load(tmp_path / "record.json").interrupted == "before_replay"
    record = _record()
    record.interrupted = "during_replay"
    summary = summarize(record)
    assert "dropped_frames" not in summary["frames"]
    assert "INTERRUPTED during the replay" in format_summary(summary)


def test_monitor_rejects_bad_numbers():
    for option, value in [("--rate", "0"), ("--rate", "inf"), ("--start-delay", "abc"), ("--start-delay", "-1"),
                          ("--ready-timeout", "nan"), ("--settle", "-0.5")]:
        with pytest.raises(SystemExit) as info:
            cli_main(["pipeline", "monitor", "--run-dir", "/nonexistent/run", "--live", option, value])
        assert info.value.code == 2, (option, value)


def test_summary_replayed_at_a_rate_maps_stamps_to_publish_times():
    record = _record()
    record.rate = 2.0
    # at rate 2 the frame stamped start + 0.5 s is published at start + 0.25 s
    assert record.publish_time_ns(record.start_wall_ns + 500_000_000) == record.start_wall_ns + 250_000_000


def test_script_rejects_bad_arguments(tmp_path):
    for args, message in [(["--rate", "fast"], "--rate fast"), (["--colour"], "unknown argument"),
                          (["--bag", "/nonexistent/bag"], "no such bag"),
                          (["--rate", "0"], "--rate 0: must be > 0"), (["--rate", "0.0"], "--rate 0.0: must be > 0"),
                          (["--rate", "-2"], "--rate -2: expected a number > 0"),
                          (["--rate", "nan"], "--rate nan: expected a number"),
                          (["--start-delay", "abc"], "--start-delay abc: expected a number >= 0"),
                          (["--start-delay", "-1"], "--start-delay -1: expected a number >= 0"),
                          (["--ready-timeout", "0"], "--ready-timeout 0: must be > 0")]:
        # nothing starts: the run directory is not even created
        run_dir = tmp_path / "run"
        result = subprocess.run([str(SCRIPT), "--live", "--run-dir", str(run_dir), *args], capture_output=True,
                                text=True, timeout=30)
        assert result.returncode == 2 and message in result.stderr, (args, result.stderr)
        assert not run_dir.exists(), args
    result = subprocess.run([str(SCRIPT), "--help"], capture_output=True, text=True, timeout=30)
    assert result.returncode == 0 and "--scenario" in result.stdout and "Exit status" in result.stdout


def test_demo_rejects_bad_arguments_before_the_set_up():
    for args, message in [(["--rate", "fast"], "--rate fast"), (["--start-delay", "soon"], "--start-delay soon")]:
        result = subprocess.run([str(REPO / "scripts" / "demo.sh"), *args], capture_output=True, text=True,
                                timeout=60)
        assert result.returncode == 2 and message in result.stderr, (args, result.stderr)
        assert "[demo] set-up" not in result.stdout, args


ROBOT_ONLY = """
nodes:
  - {name: iiwa_sim, params: params/iiwa_sim.yaml, publishes: [/tool_pose], subscribes: [/servo/twist_cmd]}
  - {name: task_manager, params: params/task_manager.yaml, publishes: [/servo/twist_cmd], subscribes: [/tool_pose]}
  - {name: fusion, publishes: [/hand/frame], subscribes: [/glove/raw]}
"""


def _start_robot_only(tmp_path, domain_id, *args):
    pipeline = tmp_path / "robot_only.yaml"
    pipeline.write_text(ROBOT_ONLY)
    run_dir = tmp_path / "run"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([str(SCRIPT), "--pipeline", str(pipeline), "--run-dir", str(run_dir), "--no-image",
                             *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wait_until(lambda: (run_dir / "ready.json").exists() or proc.poll() is not None, timeout=80, interval=0.2)
    if not (run_dir / "ready.json").exists():
        proc.kill()
        pytest.fail(f"graph did not come up: {proc.communicate()[0]}")
    return proc, run_dir


def _run_processes(proc) -> list:
    """The long-lived processes the script started: every node of ROBOT_ONLY and the monitor (the script's own
    short-lived helpers, which may exit while we look, are left out)."""
    children, names = [], ""
    for child in psutil.Process(proc.pid).children(recursive=True):
        try:
            cmdline = " ".join(child.cmdline())
        except psutil.NoSuchProcess:
            continue
        if "gesture" in cmdline:
            children.append(child)
            names += " " + cmdline
    for node in ("iiwa_sim", "task_manager", "fusion", "pipeline monitor"):
        assert node in names
    return children


def _stop(proc, sig=signal.SIGTERM, timeout=60) -> str:
    """Send ``sig`` to the script and return its output once it has exited."""
    try:
        proc.send_signal(sig)
        return proc.communicate(timeout=timeout)[0]
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_term_shuts_every_process_of_the_run_down(tmp_path, domain_id):
    proc, run_dir = _start_robot_only(tmp_path, domain_id, "--live")
    try:
        children = _run_processes(proc)
        assert json.loads((run_dir / "ready.json").read_text())["start_at"] == 0.0
    finally:
        out = _stop(proc, timeout=40)
    assert proc.returncode == 143, out
    assert "interrupted (TERM)" in out
    gone, alive = psutil.wait_procs(children, timeout=5)
    assert not alive, [p.cmdline() for p in alive]
    assert (run_dir / "summary.json").is_file() and "run summary (live input" in out
    for node in ("iiwa_sim", "task_manager", "fusion", "monitor"):
        assert (run_dir / "logs" / f"{node}.log").is_file()


@pytest.mark.ros
@pytest.mark.timeout(150)
def test_sigkill_of_the_script_leaves_no_node_running(tmp_path, domain_id):
    proc, run_dir = _start_robot_only(tmp_path, domain_id, "--live")
    children = _run_processes(proc)
    try:
        assert all(c.environ().get("ROS_DOMAIN_ID") == str(domain_id) for c in children)
        proc.send_signal(signal.SIGKILL)  # the script cannot stop its children: they must notice by themselves
        proc.wait(timeout=10)
        gone, alive = psutil.wait_procs(children, timeout=60)
        assert not alive, [p.cmdline() for p in alive]
    finally:
        for child in children:
            if child.is_running():
                child.kill()
    # they shut down cleanly (SIGINT), not killed: the monitor still wrote the summary
    assert (run_dir / "summary.json").is_file()
    assert "is gone: shutting down" in (run_dir / "logs" / "monitor.log").read_text()


@pytest.mark.ros
@pytest.mark.timeout(150)
def test_term_before_the_replay_starts_is_reported_as_such(tmp_path, domain_id):
    from gesture_hri.stream.bag import open_writer
    from gesture_hri.stream.typestore import make_typestore

    bag = tmp_path / "bag"
    types = make_typestore().types
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="g")
    frame = types["gesture_hri_msgs/msg/GloveFrame"](header=header, sensors=np.zeros(22))
    with open_writer(bag, {"/glove/raw": "gesture_hri_msgs/msg/GloveFrame"}) as writer:
        for k in range(100):
            writer.write("/glove/raw", 10**18 + k * 10_000_000, frame)
    proc, run_dir = _start_robot_only(tmp_path, domain_id, "--bag", str(bag), "--start-delay", "600")
    out = _stop(proc)
    assert proc.returncode == 143, out
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["interrupted"] == "before_replay" and "dropped_frames" not in summary["frames"], out
    assert "INTERRUPTED before the replay started" in out and "dropped" not in out


class _PoseFeed:
    """An executor stand-in for the monitor's drain: each spin receives the next /tool_pose sample."""

    def __init__(self, record, z_values):
        self.record, self.z_values, self.spins = record, list(z_values), 0

    def spin_once(self, timeout_sec):
        if self.spins < len(self.z_values):
            stamp = self.record.tool[-1][0] + 4_000_000  # a later stamp than the last one
            self.record.tool.append((stamp, 0.5, 0.0, self.z_values[self.spins], 0.0, 0.0, 0.0, 1.0))
        self.spins += 1


def test_after_a_node_died_the_record_goes_on_until_the_robot_is_still_or_the_simulator_is_gone():
    import time

    from gesture_hri.cli.pipeline_cmd import drain
    from gesture_hri.pipeline.summary import still_at_end

    def halting_record():  # moving when the run stops, stamped after the stop: no catch-up needed
        record = RunRecord()
        for k, z in enumerate((0.29, 0.30)):
            record.tool.append((time.time_ns() + 10**9 + k * 4_000_000, 0.5, 0.0, z, 0.0, 0.0, 0.0, 1.0))
        assert not still_at_end(record)
        return record

    # the robot halts on stale commands: 5 more moving samples, then still ones
    halting = [0.31, 0.32, 0.33, 0.335, 0.336] + [0.336] * 10
    record = halting_record()
    feed = _PoseFeed(record, halting)
    drain(feed, record, until_still_s=5.0)
    assert still_at_end(record) and feed.spins == 8  # 5 moving + 3 still samples

    record = halting_record()  # no failure: only the catch-up (none needed here)
    feed = _PoseFeed(record, halting)
    drain(feed, record)
    assert feed.spins == 0

    record = halting_record()  # the simulator is gone: no pose will come
    feed = _PoseFeed(record, halting)
    drain(feed, record, until_still_s=5.0, robot_alive=lambda: False)
    assert feed.spins == 0
