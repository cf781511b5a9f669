"""Composition: several nodes in one process on one executor (`gesture-hri run-group`, run_pipeline.sh --composed).

- the groups of params/pipeline.yaml and their command lines (pure);
- (the composed graph decides as the separate processes do and its stop closes every node of each
  group: test_end_to_end's replay, which runs with run_pipeline.sh --composed);
- a node failing in a group (in a callback, or at start-up under run_pipeline.sh) is named,
  and the other nodes of the group are closed.
"""
import io
import json
import re
import signal
import subprocess
import sys
import textwrap
import threading

import psutil
import pytest

from gesture_hri.pipeline.config import PipelineConfigError, load_pipeline
from gesture_hri.ros.graph import REPO, STACK_DUMP, fresh_domain_id, ros_env, wait_until
from gesture_hri.ros.node_main import FAILED_LINE, print_stacks

SCRIPT = REPO / "scripts" / "run_pipeline.sh"
RECOGNITION = ("fusion", "segmentation", "sg_classifier", "dg_classifier", "decision")
def gh_command(cmd: list[str]) -> list[str]:
    """A ``gesture-hri ...`` command line with this interpreter (as NodeProcesses starts nodes)."""
    assert cmd[0] == "gesture-hri"
    return [sys.executable, "-m", "gesture_hri.cli.main", *cmd[1:]]


# -- the pipeline file's groups -------------------------------------------------------------------------------

def test_groups_of_the_pipeline_file_and_their_command_lines():
    config = load_pipeline()
    groups = {g.name: [s.name for s in g.nodes] for g in config.groups}
    assert groups == {"recognition": list(RECOGNITION), "robot": ["iiwa_sim", "task_manager"]}
    processes = [p.name for p in config.processes(composed=True)]
    assert processes == ["robot", "recognition"]  # each group where its first node is in the node list
    assert [p.name for p in config.processes()] == [s.name for s in config.nodes]
    recognition = next(g for g in config.groups if g.name == "recognition")
    assert recognition.intra_process and not next(g for g in config.groups if g.name == "robot").intra_process
    cmd = recognition.command("/m", {"decision": {"tau_static": "0.9"}})
    assert cmd[:5] == ["gesture-hri", "run-group", "--name", "recognition", "--intra-process"]
    assert cmd[5:5 + len(RECOGNITION)] == list(RECOGNITION)
    # -p applies to one node of the group only (rcl's NODE:NAME:=VALUE); each node keeps its parameter file
    assert "sg_classifier:models_dir:=/m" in cmd and "dg_classifier:models_dir:=/m" in cmd
    assert "decision:tau_static:=0.9" in cmd and "models_dir:=/m" not in cmd
    assert str(REPO / "params" / "segmentation.yaml") in cmd and str(REPO / "params" / "decision.yaml") in cmd


def test_group_entries_are_validated(tmp_path):
    nodes = "nodes:\n  - {name: fusion}\n  - {name: segmentation, params: params/segmentation.yaml}\n"
    cases = {"  g: {nodes: [fusion, segmentation], intra_process: maybe}": "g.intra_process: expected true or false",
             "  g: {nodes: [fusion], shared: true}": "g: unknown field(s) ['shared']",
             "  g: {intra_process: true}": "g: expected a non-empty list of node names",
             "  g: {nodes: [fusion, decision]}": "'decision' is not one of the pipeline's nodes"}
    for entry, message in cases.items():
        path = tmp_path / "pipeline.yaml"
        path.write_text(nodes + "groups:\n" + entry + "\n")
        with pytest.raises(PipelineConfigError, match=re.escape(message)):
            load_pipeline(path)
    path.write_text(nodes + "groups:\n  g: {nodes: [segmentation, fusion], intra_process: true}\n  h: [fusion]\n")
    with pytest.raises(PipelineConfigError, match="already in group 'g'"):
        load_pipeline(path)
    path.write_text(nodes + "groups:\n  g: {nodes: [segmentation, fusion], intra_process: true}\n")
    (group,) = load_pipeline(path).groups
    assert group.intra_process and [s.name for s in group.nodes] == ["segmentation", "fusion"]


def test_nodes_command_prints_the_groups_with_the_overrides_of_their_nodes(capsys):
    from gesture_hri.cli.main import main as cli_main

    assert cli_main(["pipeline", "nodes", "--composed", "--models", "/m", "--set", "task_manager:jog_hold_time:=2.0",
                     "--set", "fusion:policy:=latest"]) == 0
    lines = {fields[0]: fields[1:] for fields in (line.split("\t") for line in capsys.readouterr().out.splitlines())}
    assert list(lines) == ["robot", "recognition"]
    assert "task_manager:jog_hold_time:=2.0" in lines["robot"] and "fusion:policy:=latest" in lines["recognition"]
    assert "fusion:policy:=latest" not in lines["robot"]


# -- a node failing in a group ------------------------------------------------------------------------------

CRASHING_GROUP = textwrap.dedent("""
    import sys
    from rclpy.node import Node
    from gesture_hri.nodes.fusion import Fusion
    from gesture_hri.ros.node_main import spin_nodes

    class Crasher(Node):
        def __init__(self):
            super().__init__("crasher")
            self.create_timer(0.2, self.tick)
            self.ticks = 0

        def tick(self):
            self.ticks += 1
            if self.ticks == 3:
                raise RuntimeError("crasher gave up")

    sys.exit(spin_nodes([Fusion, Crasher], args=sys.argv[:1], executor=sys.argv[1], group="pair"))
""")


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_a_node_failing_in_a_callback_is_named_and_the_others_are_closed():
    result = subprocess.run([sys.executable, "-c", CRASHING_GROUP, "events"], env=ros_env(fresh_domain_id()),
                            capture_output=True, text=True, timeout=100, cwd=REPO)
    assert result.returncode == 1, result.stderr[-3000:]
    assert result.stderr.rstrip().endswith(FAILED_LINE.format(group="pair", node="crasher")), result.stderr[-3000:]
    assert "RuntimeError: crasher gave up" in result.stderr
    assert "fusion counters at exit" in result.stderr  # the other node was closed


FINISHING_GROUP = textwrap.dedent("""
    import os, signal, sys, threading
    from rclpy.node import Node
    from gesture_hri.nodes.fusion import Fusion
    from gesture_hri.ros.node_main import spin_nodes

    class Finisher(Node):
        \"\"\"Once spun, asks for its stacks, then ends the process, from a thread of its own (as a replay driver
        does while the executor waits).\"\"\"
        def __init__(self):
            super().__init__("finisher")
            self.exit_requested, self.spun = threading.Event(), threading.Event()
            self.timer = self.create_timer(0.05, self.spun.set)
            self.worker = threading.Thread(target=self.work, name="finisher_work")
            self.worker.start()

        def work(self):
            if not self.spun.wait(60):
                raise SystemExit("never spun")
            self.timer.cancel()  # nothing wakes the executor now: the loop must see the request by itself
            os.kill(os.getpid(), signal.SIGUSR1)
            self.exit_requested.set()

        def close(self):
            self.worker.join()
            print("finisher closed", file=sys.stderr, flush=True)

    sys.exit(spin_nodes([Fusion, Finisher], args=sys.argv[:1], executor=sys.argv[1], group="pair"))
""")


def test_print_stacks_shows_every_thread_by_name_with_its_frames():
    parked, release = threading.Event(), threading.Event()

    def park():
        parked.set()
        release.wait(30)

    worker = threading.Thread(target=park, name="parked_worker")
    worker.start()
    try:
        assert parked.wait(30)
        out = io.StringIO()
        print_stacks(file=out)
    finally:
        release.set()
        worker.join()
    text = out.getvalue()
    assert f"Thread parked_worker {STACK_DUMP}:" in text and " in park" in text, text
    assert f"Thread MainThread {STACK_DUMP}:" in text and " in test_print_stacks_shows_every_thread" in text, text


@pytest.mark.ros
@pytest.mark.timeout(120)
@pytest.mark.parametrize("executor", ["events", "single"])
def test_a_node_ends_its_process_from_its_own_thread_and_usr1_prints_the_stacks(executor):
    result = subprocess.run([sys.executable, "-c", FINISHING_GROUP, executor], env=ros_env(fresh_domain_id()),
                            capture_output=True, text=True, timeout=100, cwd=REPO)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "finisher closed" in result.stderr and "fusion counters at exit" in result.stderr, result.stderr[-3000:]
    # the dump of the threads (`print_stacks`), with the script's frames; the process went on after it
    assert "(most recent call first)" in result.stderr and 'File "<string>", line' in result.stderr, \
        result.stderr[-3000:]


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_a_test_reports_the_stacks_of_a_node_that_does_not_end(nodes, probe):
    nodes.start("fusion", "fusion")
    assert probe.wait_for_publishers("/hand/frame", timeout=60)
    report = nodes.not_ended("fusion")
    assert "fusion still runs" in report and STACK_DUMP in report and "spin_nodes" in report, report
    assert nodes.exited() is None  # it goes on after printing them
    assert nodes.stop("fusion") == 0 and nodes.not_ended("fusion") == " (all ended)"


ROBOT_GROUP = """
nodes:
  - {name: iiwa_sim, params: params/iiwa_sim.yaml, publishes: [/tool_pose], subscribes: [/servo/twist_cmd]}
  - {name: task_manager, params: params/task_manager.yaml, publishes: [/servo/twist_cmd], subscribes: [/tool_pose]}
  - {name: fusion, publishes: [/hand/frame], subscribes: [/glove/raw]}
groups:
  robot: [iiwa_sim, task_manager, fusion]
"""


def cmdline(process) -> list[str]:
    try:
        return process.cmdline()
    except psutil.NoSuchProcess:  # one of the script's short-lived helpers, gone (or a zombie) meanwhile
        return []


LIGHT_GROUP = """
nodes:
  - {name: segmentation, params: params/segmentation.yaml, publishes: [/motion/state], subscribes: [/hand/frame]}
  - {name: fusion, publishes: [/hand/frame], subscribes: [/glove/raw]}
groups:
  light: [segmentation, fusion]
"""


def start_script(tmp_path, *args, pipeline_text=ROBOT_GROUP):
    tmp_path.mkdir(parents=True, exist_ok=True)
    pipeline = tmp_path / "pipeline.yaml"
    pipeline.write_text(pipeline_text)
    env = dict(ros_env(fresh_domain_id()))
    return subprocess.Popen([str(SCRIPT), "--pipeline", str(pipeline), "--run-dir", str(tmp_path / "run"),
                             "--composed", "--no-image", "--live", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


@pytest.mark.ros
@pytest.mark.timeout(150)
def test_composed_script_comes_up_stops_on_term_and_names_a_node_that_fails(tmp_path):
    # up: task_manager reads iiwa_sim's parameters while both are being constructed in one process
    proc = start_script(tmp_path / "up")
    run_dir = tmp_path / "up" / "run"
    try:
        assert wait_until(lambda: (run_dir / "ready.json").exists() or proc.poll() is not None, 100, 0.2), \
            "graph not up"
        assert proc.poll() is None, proc.communicate()
        group = [c for c in psutil.Process(proc.pid).children(recursive=True) if "run-group" in cmdline(c)]
        assert len(group) == 1
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, out + err
    gone, alive = psutil.wait_procs(group, timeout=10)
    assert not alive
    log = (run_dir / "logs" / "robot.log").read_text()
    assert "[iiwa_sim]" in log and "[task_manager]" in log and "fusion counters at exit" in log, log[-3000:]
    # a node of the group that cannot start: reported by name, like a dead process
    proc = start_script(tmp_path / "bad", "--set", "fusion:policy:=newest", pipeline_text=LIGHT_GROUP)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, out + err
    assert "node 'fusion' (in group 'light': segmentation fusion) died (exit status 1)" in err, err
    assert "fusion: error: fusion policy 'newest'" in err  # the log tail
    assert "segmentation counters at exit" in err  # the other node of the group was closed
    failure = json.loads((tmp_path / "bad" / "run" / "summary.json").read_text())["failure"]
    assert "fusion" in failure and "light" in failure
