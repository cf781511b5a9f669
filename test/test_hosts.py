"""The graph across hosts: network namespaces on a private subnet (gesture_hri.netns), faults on their links.

- the plan (names, addresses, commands) without root;
- scripts/run_hosts.sh: the whole graph on three hosts decides what the single-host code path
  decides (offline scorer, same bag), moves the robot, leaves the same outputs, sends no packet
  on the machine's own interfaces and removes every namespace;
- the sensor host's link limited (tbf) during one gesture of a run_hosts.sh replay: best-effort
  frames are lost, fusion counts them, no decision is wrong and the gestures after it are decided;
- the robot-host link down during a jog (one graph: iiwa_sim on the robot host, an operator feed
  on the recognition host, the task manager on either): the robot halts while the link is down,
  nothing queued during the outage is executed when it comes back (stale twists rejected by the
  servo, late decisions dropped by the task manager), the graph resumes; a host killed: the robot
  halts, reports the stale command, and its host keeps running.

The integration tests need root (network namespaces); without it they skip with the reason. Halt
and rediscovery times are measured by bench/hosts.py, not asserted here.
"""
import ast
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from gesture_hri import netns

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts" / "run_hosts.sh"
NO_HOSTS = netns.unavailable_reason()
needs_root = pytest.mark.skipif(NO_HOSTS is not None, reason=f"cross-host tests: {NO_HOSTS}")


# ---- the plan, without root ----

def test_topology_names_start_with_the_run_tag_fit_the_kernel_limit_and_addresses_share_one_subnet():
    t = netns.Topology("ghri4194304a")
    names = [t.bridge] + [f(h) for h in t.hosts for f in (t.host_link, t.bridge_port)]
    assert all(n.startswith("ghri4194304a") and len(n) <= 15 for n in names), names
    assert len(set(names)) == len(names)
    assert all(ns.startswith("ghri4194304a-") for ns in t.namespaces())
    addresses = [t.address(h) for h in t.hosts]
    assert len(set(addresses)) == 3 and all(a.startswith("10.213.7.") for a in addresses)
    for bad in ("gh123", "ghri", "ghri12-x", "eth0"):
        with pytest.raises(ValueError):
            netns.Topology(bad)
    with pytest.raises(ValueError):
        netns.Topology("ghri1", subnet="192.168.1")
    with pytest.raises(ValueError):
        t.netns("laptop")


def test_every_command_acts_inside_the_topology_namespaces_never_on_the_machine_itself():
    t = netns.Topology("ghri77")
    ours = set(t.namespaces())
    cmds = (t.setup_commands() + t.cleanup_commands() + t.link_commands("robot", False)
            + t.throttle_commands("sensor", 200, 8192) + t.unthrottle_commands("sensor"))
    for cmd in cmds:
        assert cmd[0] in ("ip", "tc")
        if cmd[1] == "netns":
            assert cmd[2] in ("add", "del") and cmd[3] in ours, cmd
        else:
            assert cmd[1] == "-n" and cmd[2] in ours, cmd
    # every namespace built is removed; the fault hits the switch's port of that host only
    assert {c[3] for c in t.setup_commands() if c[1] == "netns"} == {c[3] for c in t.cleanup_commands()}
    assert t.link_commands("robot", False) == [["ip", "-n", "ghri77-lan", "link", "set", "ghri77p2", "down"]]
    assert "tbf" in t.throttle_commands("sensor", 200, 8192)[0]
    with pytest.raises(ValueError):
        t.throttle_commands("sensor", 0, 8192)
    prefix = t.exec_prefix("robot")
    assert prefix[:4] == ["ip", "netns", "exec", "ghri77-robot"]
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET" in prefix and "FASTDDS_BUILTIN_TRANSPORTS=UDPv4" in prefix


def test_every_process_of_the_pipeline_has_a_host_and_an_unknown_one_is_refused(tmp_path):
    from gesture_hri.pipeline.config import load_pipeline

    config = load_pipeline()
    processes = {s.name for s in config.nodes + config.drivers} | {config.operator.name, "monitor", "recorder"}
    assert processes == set(netns.NODE_HOSTS)
    assert netns.host_of("iiwa_sim") == "robot" and netns.host_of("glove_driver") == "sensor"
    # --composed: each group runs on the host of its nodes; one spanning hosts is refused
    hosts = netns.process_hosts(config.groups)
    assert {g.name: hosts[g.name] for g in config.groups} == {"recognition": "recognition", "robot": "robot"}
    spanning = tmp_path / "pipeline.yaml"
    spanning.write_text((REPO / "params" / "pipeline.yaml").read_text().replace(
        "robot: [iiwa_sim, task_manager]", "robot: [iiwa_sim, task_manager, decision]").replace(
        "recognition: {nodes: [fusion, segmentation, sg_classifier, dg_classifier, decision]",
        "recognition: {nodes: [fusion, segmentation, sg_classifier, dg_classifier]"))
    with pytest.raises(ValueError, match="group 'robot' spans hosts"):
        netns.process_hosts(load_pipeline(spanning, root=REPO).groups)
    mapped = subprocess.run([sys.executable, "-m", "gesture_hri.netns", "--tag", "ghri1", "map", "--pipeline",
                             str(spanning)], capture_output=True, text=True, cwd=REPO)
    assert mapped.returncode == 1 and "spans hosts" in mapped.stderr and not mapped.stdout
    with pytest.raises(ValueError, match="no host for 'intruder'"):
        netns.host_of("intruder")
    result = subprocess.run([str(REPO / "scripts" / "in_host.sh"), "intruder", "true"], capture_output=True,
                            text=True, env=dict(os.environ, GESTURE_HRI_HOST_MAP="fusion=ghri1-recognition"))
    assert result.returncode == 2 and "no host for process 'intruder'" in result.stderr


def test_stale_topologies_are_those_of_dead_owners_with_our_prefix_only():
    dead = 4_000_000  # above pid_max's default: no such process
    found = netns.stale_tags([f"ghri{dead}-robot", f"ghri{dead}-lan", f"ghri{os.getpid()}-robot", "other-ns",
                              f"ghri{dead}", "ghrix-robot"])
    assert found == [f"ghri{dead}"]
    # a live pid that started after the namespace was made is not its owner (the pid was reused)
    started = psutil.Process().create_time()
    mine = [f"ghri{os.getpid()}-robot", f"ghri{os.getpid()}-lan"]
    assert netns.stale_tags(mine, created=lambda ns: started + 5.0) == []
    assert netns.stale_tags(mine, created=lambda ns: started - 60.0) == [f"ghri{os.getpid()}"]
    assert netns.stale_tags(mine, created=lambda ns: None) == []  # creation unknown: the pid decides


def test_the_real_interface_watch_counts_frames_of_the_test_subnet_and_rtps_only():
    def frame(src, dst, proto=17, payload=b""):
        ip = bytes([0x45, 0, 0, 0, 0, 0, 0, 0, 64, proto, 0, 0, *src, *dst])
        return b"\x00" * 12 + b"\x08\x00" + ip + b"\x00" * 8 + payload

    subnet = [10, 213, 7]
    match = netns.RealInterfaceWatch.matches
    assert match(frame((10, 213, 7, 10), (239, 255, 0, 1)), subnet)
    assert match(frame((8, 8, 8, 8), (10, 213, 7, 12)), subnet)
    assert match(frame((172, 17, 0, 2), (172, 17, 0, 1), payload=b"RTPS\x02\x03"), subnet)  # DDS, any address
    assert not match(frame((172, 17, 0, 2), (172, 17, 0, 1), payload=b"HTTP"), subnet)
    assert not match(frame((172, 17, 0, 2), (172, 17, 0, 1), proto=6, payload=b"RTPS"), subnet)
    assert not match(b"\x00" * 12 + b"\x86\xdd" + b"\x00" * 60, subnet)  # IPv6


def _others_can_run(path: Path) -> bool:
    """Whether a user other than the owner can reach and run ``path`` (every parent directory searchable)."""
    return all(p.stat().st_mode & 0o001 for p in path.parents) and path.stat().st_mode & 0o005 == 0o005


@pytest.mark.parametrize("who", ["nobody", "root without capabilities"])
def test_run_hosts_without_root_says_so_and_changes_nothing(tmp_path, who):
    if os.geteuid() != 0:
        pytest.skip("runs the script with fewer privileges than root's")
    if who == "nobody" and not _others_can_run(SCRIPT):
        pytest.skip(f"{SCRIPT} is not reachable by other users here (a private checkout)")
    drop = (["--reuid=65534", "--regid=65534", "--clear-groups"] if who == "nobody"
            else ["--bounding-set=-all", "--inh-caps=-all"])  # uid 0 without CAP_NET_ADMIN
    before = set(netns.existing_namespaces())
    result = subprocess.run(["setpriv", *drop, str(SCRIPT), "--scenario", "short", "--run-dir", str(tmp_path / "run")],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 4, result.stdout + result.stderr
    assert "not started" in result.stderr
    assert ("need root" if who == "nobody" else "could not build the hosts") in result.stderr
    assert not (tmp_path / "run").exists()
    # New namespaces of a live owner belong to a run beside this one (CI runs its two parts at once).
    left = set(netns.existing_namespaces()) - before
    assert not netns.stale_tags(left), f"the script left a namespace behind: {sorted(left)}"


# ---- the whole graph across hosts ----

SCENARIO_HEAD = """
subjects: [3]
start: {position_cm: [90.0, -10.0, 10.0], yaw_deg: -80.0}
glove: {rate_hz: 100, jitter_ms: 1.0}
tracker: {rate_hz: 120, jitter_ms: 1.0, clock_offset_ms: 3.0}
transition: {duration_s: [0.5, 0.7], move_cm: [2.0, 4.0], turn_deg: [0.0, 5.0]}
"""
E2E = "name: hosts\nseed: 3" + SCENARIO_HEAD + """sequence:
  - {idle: 0.5}
  - {static: SG24, hold_s: 1.2}
  - {static: SG6, hold_s: 1.5}
  - {static: SG2, hold_s: 1.5}
  - {static: SG24, hold_s: 1.0}
"""


@pytest.fixture(scope="module")
def models_dir(deployed_models_dir):
    return deployed_models_dir


def _offline_labels(bag, models_dir) -> list[str]:
    """The labels the single-host code path decides on ``bag`` (in-process, as `score-stream --offline`)."""
    from gesture_hri.cli.score_stream_cmd import decision_params, offline_decisions
    from gesture_hri.online.offline import fuse_stream
    from gesture_hri.online.params_file import read_node_parameters, shipped_params_file
    from gesture_hri.online.segmentation import SegmentationParams
    from gesture_hri.stream.stream_bag import read_stream_bag

    seg_file = shipped_params_file("segmentation.yaml")
    seg = SegmentationParams.from_dict(read_node_parameters(seg_file, "segmentation"), seg_file)
    decisions, _, _ = offline_decisions(models_dir, seg, decision_params(shipped_params_file("decision.yaml")),
                                        fuse_stream(read_stream_bag(bag)))
    return [d.label for d in decisions]


@needs_root
@pytest.mark.ros
@pytest.mark.timeout(300)
def test_run_hosts_decides_as_the_single_host_code_path_and_no_packet_leaves_the_namespaces(tmp_path, models_dir):
    scenario = tmp_path / "hosts.yaml"
    scenario.write_text(E2E)
    run_dir = tmp_path / "run"
    with netns.RealInterfaceWatch(netns.Topology("ghri1").subnet) as watch:
        result = subprocess.run([str(SCRIPT), "--scenario", str(scenario), "--models", str(models_dir),
                                 "--run-dir", str(run_dir)], capture_output=True, text=True,
                                timeout=280, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    tag = result.stdout.split("building hosts ", 1)[1].split(":", 1)[0]
    assert not [ns for ns in netns.existing_namespaces() if ns.startswith(tag + "-")], "namespaces left"
    assert watch.count == 0, watch.examples
    summary = json.loads((run_dir / "summary.json").read_text())
    offline = _offline_labels(run_dir / "stream", models_dir)
    assert summary["gestures"]["decided"] == offline == ["SG6", "SG2", "SG24"], (summary["gestures"], offline)
    assert summary["frames"]["dropped_frames"] == 0
    dx, dy, dz = summary["robot"]["displacement_m"]  # SG6: +z, SG2: +x, 0.6 s at 0.05 m/s each
    assert 0.02 < dz < 0.04 and 0.02 < dx < 0.04 and abs(dy) < 0.005, (dx, dy, dz)
    for name in ("fusion", "decision", "task_manager", "iiwa_sim", "glove_driver", "monitor"):
        assert (run_dir / "logs" / f"{name}.log").is_file(), name
    assert (run_dir / "final_scene.png").is_file() and (run_dir / "summary.txt").is_file()


THROTTLED = "name: hosts_throttled\nseed: 4" + SCENARIO_HEAD + """sequence:
  - {idle: 0.5}
  - {static: SG24, hold_s: 1.2}
  - {static: SG6, hold_s: 1.5}
  - {static: SG2, hold_s: 2.0}
  - {static: SG1, hold_s: 1.5}
  - {static: SG24, hold_s: 1.0}
"""
THROTTLE_KBIT = 120  # about half of what the two sensor streams need (~250 kbit/s with RTPS headers)


def _throttle_during(topology, start_at_s, window_s, done):
    """Limit the sensor host's link during ``window_s`` (s of the replay that starts at ``start_at_s``, wall time);
    ``done`` gets the link's counters at the end of the window."""
    from gesture_hri.replay import sleep_until

    sleep_until(int((start_at_s + window_s[0]) * 1e9))
    netns.run_commands(topology.throttle_commands("sensor", THROTTLE_KBIT, 4096))
    try:
        sleep_until(int((start_at_s + window_s[1]) * 1e9))
        done.update(netns.link_counters(topology, "sensor"))
    finally:
        netns.run_commands(topology.unthrottle_commands("sensor"))
        done["released"] = True


@needs_root
@pytest.mark.ros
@pytest.mark.timeout(300)
def test_a_throttled_sensor_link_loses_frames_that_fusion_counts_and_no_wrong_decision_is_taken(tmp_path, models_dir):
    """The sensor host's link limited (tbf) during one static gesture of a replay: best-effort frames are lost,
    fusion counts them from the stamp gaps, no decision is wrong, and the gestures after the fault are decided."""
    import threading

    if netns.missing_qdiscs(("tbf",)):
        pytest.skip("this kernel has no tbf qdisc")
    from gesture_hri.stream.compose import compose
    from gesture_hri.stream.stream_bag import write_stream_bag

    (tmp_path / "throttled.yaml").write_text(THROTTLED)
    stream = compose(tmp_path / "throttled.yaml")
    write_stream_bag(stream, tmp_path / "bag")
    sg2 = next(e for e in stream.events if e.label == "SG2")
    window = ((sg2.start_stamp - stream.start_ns) * 1e-9 - 0.2, (sg2.end_stamp - stream.start_ns) * 1e-9)
    run_dir, counters, threads = tmp_path / "run", {}, []
    proc = subprocess.Popen([str(SCRIPT), "--bag", str(tmp_path / "bag"), "--models", str(models_dir),
                             "--run-dir", str(run_dir), "--no-image"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    out = []
    try:
        for text in proc.stdout:
            out.append(text)
            if "building hosts " in text:
                topology = netns.Topology(text.split("building hosts ", 1)[1].split(":", 1)[0])
            elif "[pipeline] replaying " in text:
                start_at = float(text.split(" from ", 1)[1].split()[0])
                threads.append(threading.Thread(target=_throttle_during, args=(topology, start_at, window, counters),
                                                daemon=True))
                threads[-1].start()
        rc = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    log = "".join(out)
    assert rc == 0 and threads, log[-3000:]
    threads[0].join(timeout=30)
    assert counters.get("released") and not threads[0].is_alive(), counters  # throttled and released again
    assert counters.get("qdisc_dropped", 0) > 0, (counters, log[-2000:])  # the link did drop frames
    fusion_log = (run_dir / "logs" / "fusion.log").read_text()
    at_exit = [ln for ln in fusion_log.splitlines() if "counters at exit:" in ln]
    assert at_exit and "frames missing before" in fusion_log, fusion_log[-2000:]
    missing = ast.literal_eval(at_exit[-1].split("counters at exit:", 1)[1].strip()).get("glove_missing", 0)
    summary = json.loads((run_dir / "summary.json").read_text())
    g = summary["gestures"]
    assert missing == summary["frames"]["dropped_frames"] > 0, (missing, summary["frames"])
    assert g["ground_truth"] == ["SG24", "SG6", "SG2", "SG1", "SG24"], g
    assert g["decisions"] == g["true_positives"], g  # not one wrong decision (SG2 may be missed)
    assert [d for d in g["decided"] if d != "SG2"] == ["SG6", "SG1", "SG24"], g  # the graph goes on after it


# ---- faults on the robot host's link, one graph ----

# The servo's stale-command timeout in these tests: 0.3 s instead of the shipped 0.1 s, so that a loaded machine
# (twists taken late by a starved servo) still lets the robot jog; bench/hosts.py measures with the shipped value.
STALE_S = 0.3
HOSTS = dict(netns.NODE_HOSTS, feed="recognition", watch="robot", tm_remote="recognition")


@pytest.fixture(scope="module")
def robot_graph(tmp_path_factory):
    from gesture_hri.ros.graph import fresh_domain_id
    from gesture_hri.ros.host_graph import Feeder, HostGraph

    graph = HostGraph(tmp_path_factory.mktemp("hosts_faults"), fresh_domain_id(), HOSTS, suffix="t")
    try:
        graph.start("iiwa_sim", "iiwa_sim", "--params-file", "params/iiwa_sim.yaml",
                    "-p", f"incoming_command_timeout:={STALE_S}")  # after the file: it wins
        watch = graph.probe("watch", "--watch")
        feeder = Feeder(graph.probe("feed", "--feed"), "SG6", 0.2)  # SG6: jog +z, renewed while held
        assert graph.wait_for(lambda: watch.of("ready"), 60), graph.nodes.log("iiwa_sim")[-2000:]
        yield graph, watch, feeder
        feeder.close()
    finally:
        graph.close()


def _task_manager(graph, name):
    graph.start(name, "task_manager", "--params-file", "params/task_manager.yaml")
    return name


@needs_root
@pytest.mark.ros
@pytest.mark.timeout(240)  # includes the module fixture's start of the host graph (a minute on a loaded machine)
def test_decisions_queued_while_the_robot_link_was_down_are_not_executed_when_it_returns(robot_graph):
    """Task manager on the robot host (run_hosts.sh's layout): the decisions cross the link. The operator lets
    go during the outage; the reliable transport delivers the queued decisions when the link returns: dropped."""
    from gesture_hri.ros.host_graph import jog_outage_trial

    graph, watch, feeder = robot_graph
    name = _task_manager(graph, "task_manager")
    try:
        r = jog_outage_trial(graph, feeder, watch, "robot", outage_s=2.0, stale_timeout_s=STALE_S,
                             feed_during_outage=False, quiet_s=1.0, timeout=60)
        assert r["still_before_up"], r  # halted while the link was down (the jog's hold time ran out)
        assert r["late_decisions"] > 0, r  # the backlog did arrive ...
        assert not r["moved_after_up"], r  # ... and moved nothing
        assert r["duplicate_decisions"] == 0 and r["duplicate_twists"] == 0, r
        graph.nodes.assert_alive()
    finally:
        graph.nodes.stop(name)
    assert "dropped decision SG6" in graph.nodes.log(name)


@needs_root
@pytest.mark.ros
@pytest.mark.timeout(240)
def test_robot_link_down_halts_on_stale_commands_rejects_the_backlog_and_resumes(robot_graph):
    """Task manager on the recognition host: the twist stream crosses the link; the operator keeps the jog."""
    from gesture_hri.ros.host_graph import jog_outage_trial

    graph, watch, feeder = robot_graph
    name = _task_manager(graph, "tm_remote")
    try:
        r = jog_outage_trial(graph, feeder, watch, "robot", outage_s=1.5, stale_timeout_s=STALE_S,
                             feed_during_outage=True, timeout=60)
        assert r["still_before_up"], r  # halted while the link was down (stale commands)
        assert r["late_twists"] > 0, r  # the reliable backlog arrived, stale ...
        assert "rejected jog command [old_stamp]" in graph.nodes.log("iiwa_sim")  # ... and the servo rejected it
        # (whether the robot moved before the first fresh twist, r["moved_on_late"], is not asserted: the watcher
        # receives the burst later than the servo does, and the backlog's newest twists are fresh on arrival)
        assert r["resume_ms"] is not None and r["moved_after_up"], r  # fresh twists move it again
        assert r["duplicate_twists"] == 0, r
        # a host killed (all its processes): the robot halts, reports the stale command, and keeps running
        feeder.on.set()
        assert graph.wait_for(lambda: watch.of("motion") and watch.of("motion")[-1]["moving"], 20)
        killed_at = time.time_ns()
        assert sorted(graph.kill_host("recognition")) == ["feed", "tm_remote"]
        assert graph.wait_for(lambda: [e for e in watch.of("motion", killed_at, key="stamp") if not e["moving"]],
                              10)
        assert graph.wait_for(lambda: any(e["code"] == 6 for e in watch.of("status", killed_at)), 10)  # STALE
        assert graph.nodes.procs["iiwa_sim"][0].poll() is None and watch.proc.poll() is None
    finally:
        feeder.on.clear()
