"""Composition: several nodes in one process on one executor (`gesture-hri run-group`, run_pipeline.sh --composed).

- the groups of params/pipeline.yaml and their command lines (pure);
- the recognition group decides on a bag exactly as the same nodes as separate processes do,
  and stops cleanly on Ctrl-C (one module-scoped pair of runs);
- a node failing in a group (in a callback, or at start-up under run_pipeline.sh) is named,
  and the other nodes of the group are closed.
"""
import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from gesture_hri.pipeline.config import load_pipeline
from gesture_hri.ros.graph import REPO, NodeProcesses, Probe, fresh_domain_id, ros_env, wait_until
from gesture_hri.ros.node_main import FAILED_LINE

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
    cmd = recognition.command("/m", {"decision": {"tau_static": "0.9"}})
    assert cmd[:4] == ["gesture-hri", "run-group", "--name", "recognition"]
    assert cmd[4:4 + len(RECOGNITION)] == list(RECOGNITION)
    # -p applies to one node of the group only (rcl's NODE:NAME:=VALUE); each node keeps its parameter file
    assert "sg_classifier:models_dir:=/m" in cmd and "dg_classifier:models_dir:=/m" in cmd
    assert "decision:tau_static:=0.9" in cmd and "models_dir:=/m" not in cmd
    assert str(REPO / "params" / "segmentation.yaml") in cmd and str(REPO / "params" / "decision.yaml") in cmd


def test_nodes_command_prints_the_groups_with_the_overrides_of_their_nodes(capsys):
    from gesture_hri.cli.main import main as cli_main

    assert cli_main(["pipeline", "nodes", "--composed", "--models", "/m", "--set", "task_manager:jog_hold_time:=2.0",
                     "--set", "fusion:policy:=latest"]) == 0
    lines = {fields[0]: fields[1:] for fields in (line.split("\t") for line in capsys.readouterr().out.splitlines())}
    assert list(lines) == ["robot", "recognition"]
    assert "task_manager:jog_hold_time:=2.0" in lines["robot"] and "fusion:policy:=latest" in lines["recognition"]
    assert "fusion:policy:=latest" not in lines["robot"]


# -- the recognition group against separate processes --------------------------------------------------------

@pytest.fixture(scope="module")
def bag_and_models(tmp_path_factory):
    from gesture_hri.stream.compose import compose
    from gesture_hri.stream.stream_bag import write_stream_bag
    from graph_models import train_small_models
    from test_recognition_graph import SCENARIO  # (its stream without the tracker dropout)

    stream = compose(SCENARIO)
    bag = tmp_path_factory.mktemp("bag") / "stream"
    write_stream_bag(stream, bag)
    return stream, bag, train_small_models(tmp_path_factory.mktemp("models"), stream.subject_map)


def replay(stream, bag, start_graph, log_dir: Path) -> dict:
    """Start the recognition graph (``start_graph(nodes, models_args)``), replay ``bag`` at real time; the
    decisions (stamps relative to the stream), frames segmented, and the graph's processes."""
    from gesture_hri_msgs.msg import GestureDecision, MotionState

    from gesture_hri.ros import qos
    from gesture_hri.ros.time import to_ns

    domain = fresh_domain_id()
    nodes, probe = NodeProcesses(domain, log_dir), Probe(domain, "composition_probe")
    try:
        decisions = probe.collect(GestureDecision, "/gesture/decision", qos.RELIABLE)
        states = probe.collect(MotionState, "/motion/state", qos.SENSOR)
        graph = start_graph(nodes)
        for topic in ("/gesture/decision", "/gesture/static_scores", "/gesture/dynamic_scores", "/motion/state",
                      "/hand/frame"):
            assert probe.wait_for_publishers(topic, timeout=90), (topic, [nodes.log(n)[-2000:] for n in nodes.procs])
        start_at = time.time() + 3.0
        drivers = {"bag": str(bag), "start_at": start_at, "exit_when_done": True}
        replayed = [nodes.start(name, name, params=drivers) for name in ("glove_driver", "tracker_driver")]
        n = len(stream.glove_stamps)
        assert probe.wait_for(lambda: all(p.poll() is not None for p in replayed),
                              timeout=start_at + stream.duration_s + 60 - time.time())
        # every frame segmented (or the stream is over and nothing arrives any more), then the last decision
        probe.wait_for(lambda: len(states) >= n, timeout=20)
        last = stream.events[-1]
        offset = int(start_at * 1e9) - min(int(stream.glove_stamps[0]), int(stream.tracker_stamps[0]))
        probe.wait_for(lambda: any(to_ns(m.header.stamp) - offset >= last.start_stamp for _, m in list(decisions)),
                       timeout=20)
        return {"decisions": [(m.label, int(m.kind), to_ns(m.header.stamp) - offset, bool(m.early))
                              for _, m in list(decisions)],
                "frames": len({m.seq for _, m in list(states)}), "n": n, "graph": graph, "nodes": nodes}
    finally:
        probe.close()


@pytest.fixture(scope="module")
def runs(bag_and_models, tmp_path_factory):
    """The same bag through the recognition nodes as separate processes, then as the pipeline's group."""
    stream, bag, models = bag_and_models
    params = {name: str(REPO / "params" / f"{name}.yaml") for name in ("segmentation", "decision")}

    def separate(nodes):
        nodes.start("fusion", "fusion")
        nodes.start("segmentation", "segmentation", "--params-file", params["segmentation"])
        nodes.start("sg_classifier", "sg_classifier", params={"models_dir": models})
        nodes.start("dg_classifier", "dg_classifier", params={"models_dir": models})
        nodes.start("decision", "decision", "--params-file", params["decision"])

    def composed(nodes):
        group = next(g for g in load_pipeline().groups if g.name == "recognition")
        log = open(nodes.log_dir / "recognition.log", "w")
        proc = subprocess.Popen(gh_command(group.command(models)), env=nodes.env, stdout=log,
                                stderr=subprocess.STDOUT, cwd=REPO)
        nodes.procs["recognition"] = (proc, log)
        return proc

    out = {}
    for mode, start in (("separate", separate), ("composed", composed)):
        out[mode] = replay(stream, bag, start, tmp_path_factory.mktemp(mode))
        if mode == "separate":
            out[mode]["nodes"].stop_all()
    yield out
    out["composed"]["nodes"].stop_all()


@pytest.mark.ros
@pytest.mark.timeout(400)
def test_recognition_group_decides_as_separate_processes(runs):
    separate, composed = runs["separate"], runs["composed"]
    seen = {mode: {k: r[k] for k in ("decisions", "frames", "n")} for mode, r in runs.items()}
    assert len(separate["decisions"]) >= 4, seen
    if separate["frames"] == composed["frames"] == separate["n"]:
        assert composed["decisions"] == separate["decisions"]
    else:  # a frame lost (best-effort sensor QoS on a loaded machine) may move a decision by a frame or two
        assert [d[:2] for d in composed["decisions"]] == [d[:2] for d in separate["decisions"]], seen
        assert np.allclose([d[2] for d in composed["decisions"]], [d[2] for d in separate["decisions"]], atol=5e7)
    assert composed["graph"].poll() is None, composed["nodes"].log("recognition")[-3000:]


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_ctrl_c_closes_every_node_of_the_group(runs):
    composed = runs["composed"]
    proc, nodes = composed["graph"], composed["nodes"]
    assert nodes.stop("recognition", timeout=30) == 0
    log = nodes.log("recognition")
    for name in RECOGNITION:  # each node's close() ran: its counters at exit (decision: its report)
        assert f"[{name}]" in log, name
    for name in ("fusion", "segmentation", "sg_classifier", "dg_classifier"):
        assert any(f"[{name}]" in line and "at exit" in line for line in log.splitlines()), (name, log[-3000:])
    assert "Traceback" not in log and "FATAL" not in log, log[-3000:]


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
