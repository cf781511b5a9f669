"""Benchmark of the graph across hosts (network namespaces, gesture_hri.netns), each number next to its target.

    sudo .venv/bin/python bench/hosts.py [--trials 10] [--sections equal outage throttle kill] [--models DIR]

1. equal: the same bag through scripts/run_pipeline.sh (one host) and scripts/run_hosts.sh (three): decisions,
   robot displacement, dropped frames; packets of the test LAN seen on the machine's own interfaces;
2. outage: the robot host's link down during a jog, N trials per layout: the task manager on the recognition
   host (twists cross the link: the servo's stale-command halt) and on the robot host (run_hosts.sh's layout:
   decisions cross the link); halt time, stale twists / late decisions executed after the link returns,
   time until the graph resumes; and one outage longer than the DDS participant lease (rediscovery);
3. throttle: the sensor host's link limited (tbf) during a run_hosts.sh replay: frames lost, fusion's stale
   frames, wrong decisions;
4. kill: every process of the recognition host killed during a jog: the robot halts and reports it.
Needs root.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from gesture_hri import netns
from gesture_hri.ros.graph import fresh_domain_id
from gesture_hri.ros.host_graph import Feeder, HostGraph, jog_outage_trial

REPO = Path(__file__).resolve().parents[1]
STALE_S = 0.1  # params/iiwa_sim.yaml incoming_command_timeout
START_DELAY = 15.0  # s from the graph being up to the replay's first frame
THROTTLE = (3.0, 11.0)  # s of the replay during which the sensor link is limited
SCENARIO = """
name: bench_hosts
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
  - {static: SG4, hold_s: 1.5}
  - {static: SG3, hold_s: 1.5}
  - {static: SG24, hold_s: 1.0}
"""


def line(name, value, target="", ok=None):
    verdict = "" if ok is None else ("OK" if ok else "MISSED")
    print(f"{name:<60} {value:<34} {target:<22} {verdict}", flush=True)


def run_script(script, args, on_line=None, timeout=400):
    """Run a pipeline script; its stdout lines go to ``on_line`` as they come; (rc, stdout)."""
    proc = subprocess.Popen([str(REPO / "scripts" / script), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    out = []
    for text in proc.stdout:
        out.append(text)
        if on_line:
            on_line(text)
    return proc.wait(timeout), "".join(out)


def summary_of(run_dir):
    return json.loads((Path(run_dir) / "summary.json").read_text())


def section_equal(tmp, models):
    print("\n## decisions across hosts vs one host (same bag)")
    scenario = tmp / "bench_hosts.yaml"
    scenario.write_text(SCENARIO)
    common = ["--models", str(models), "--start-delay", str(START_DELAY), "--no-image"]
    rc, out = run_script("run_pipeline.sh", ["--scenario", str(scenario), "--run-dir", str(tmp / "one"), *common])
    if rc:
        sys.exit(f"run_pipeline.sh failed ({rc}):\n{out[-3000:]}")
    with netns.RealInterfaceWatch(netns.Topology("ghri1").subnet) as watch:
        rc, out = run_script("run_hosts.sh", ["--bag", str(tmp / "one" / "stream"), "--run-dir", str(tmp / "hosts"),
                                              *common])
    if rc:
        sys.exit(f"run_hosts.sh failed ({rc}):\n{out[-3000:]}")
    one, hosts = summary_of(tmp / "one"), summary_of(tmp / "hosts")
    same = one["gestures"]["decided"] == hosts["gestures"]["decided"]
    line("decisions, one host", " ".join(one["gestures"]["decided"]))
    line("decisions across hosts", " ".join(hosts["gestures"]["decided"]), "identical", same)
    gap = np.abs(np.subtract(one["robot"]["displacement_m"], hosts["robot"]["displacement_m"])).max()
    line("robot displacement, max difference", f"{gap * 1000:.1f} mm", "< 15 mm (half a jog)", gap < 0.015)
    line("dropped frames one host / across hosts",
         f"{one['frames'].get('dropped_frames')} / {hosts['frames'].get('dropped_frames')}", "0", 
         hosts["frames"].get("dropped_frames") == 0)
    for name in ("frame_to_decision", "frame_to_motion"):
        a, b = one["latency"][name], hosts["latency"][name]
        if a["n"] and b["n"]:
            line(f"latency {name.replace('_', ' ')} p50, one host / across hosts",
                 f"{a['p50_ms']:.1f} / {b['p50_ms']:.1f} ms")
    line("packets of the test LAN on the machine's own interfaces",
         f"{watch.count} (of {watch.seen} seen there)", "0", watch.count == 0)


def outage_trials(tmp, layout, trials, outage_s):
    hosts = dict(netns.NODE_HOSTS, feed="recognition", watch="robot")
    remote = layout == "remote"
    if remote:
        hosts["task_manager"] = "recognition"
    graph = HostGraph(tmp / f"outage_{layout}", fresh_domain_id(), hosts, suffix="b")
    results = []
    try:
        graph.start("iiwa_sim", "iiwa_sim", "--params-file", "params/iiwa_sim.yaml")
        graph.start("task_manager", "task_manager", "--params-file", "params/task_manager.yaml")
        watch = graph.probe("watch", "--watch")
        feeder = Feeder(graph.probe("feed", "--feed"), "SG6", 0.2)
        if not graph.wait_for(lambda: watch.of("ready"), 90):
            sys.exit("iiwa_sim did not come up:\n" + graph.nodes.log("iiwa_sim")[-2000:])
        for k in range(trials):
            feeder.label = ("SG6", "SG7")[k % 2]  # up, then down: the arm does not drift to the workspace limit
            try:
                results.append(jog_outage_trial(graph, feeder, watch, "robot", outage_s, STALE_S,
                                                feed_during_outage=remote, timeout=60))
            except RuntimeError as exc:  # a starved servo rejecting every twist as old: no jog to cut
                feeder.on.clear()
                print(f"  trial {k + 1}: {exc} (not counted)", flush=True)
                continue
            print(f"  trial {k + 1}: {json.dumps(results[-1])}", flush=True)
            graph.wait_for(lambda: watch.of("motion") and not watch.of("motion")[-1]["moving"], 10)
        if remote and outage_s < 25:
            feeder.label = ("SG6", "SG7")[trials % 2]
            long = jog_outage_trial(graph, feeder, watch, "robot", 25.0, STALE_S, feed_during_outage=True,
                                    timeout=90)
            print(f"  outage beyond the participant lease: {json.dumps(long)}", flush=True)
            results.append(dict(long, long=True))
        feeder.close()
    finally:
        graph.close()
    rejected = re.findall(r"old_stamp (\d+)", graph.nodes.log("iiwa_sim"))
    return results, int(rejected[-1]) if rejected else 0


def halt_lines(results, bound_ms, bound_name):
    """Print the halt times of the trials whose robot was moving when the link went down; those times."""
    moving = [r for r in results if r["moving_at_down"]]
    halts = np.array([r["halt_ms"] if r["halt_ms"] is not None else np.inf for r in moving])
    if len(moving) < len(results):
        line("  trials where the robot had paused by itself at link down", f"{len(results) - len(moving)}",
             "(load: not counted)")
    if len(halts):
        within = int(np.sum(halts <= bound_ms))
        line("  halt after link down, median / max", f"{np.median(halts):.0f} / {halts.max():.0f} ms",
             f"<= {bound_ms:.0f} ms")
        line(f"  trials halted within {bound_name}", f"{within} of {len(halts)}", "all", within == len(halts))
    still = sum(r["still_before_up"] for r in results)
    line("  trials still when the link came back", f"{still} of {len(results)}", "all", still == len(results))
    return halts


def section_outage(tmp, trials):
    print(f"\n## robot host's link down during a jog ({trials} trials per layout, outage 2 s)")
    remote, rejected = outage_trials(tmp, "remote", trials, 2.0)
    short = [r for r in remote if not r.get("long")]
    print("task manager on the recognition host (the twist stream crosses the link):")
    halts = halt_lines(short, STALE_S * 1e3 + 100, "stale timeout + 100 ms")
    late = sum(r["moved_on_late"] for r in short)
    line("  twists older than the stale timeout on arrival (at the watcher)",
         f"{sum(r['late_twists'] for r in remote)}", "(the reliable backlog)")
    line("  twists the servo rejected as stale (its own count)", f"{rejected}", "every stale one")
    line("  trials the robot moved before the watcher got a fresh twist", f"{late} of {len(short)}",
         "(estimate: the servo gets the backlog first; not a verdict)")
    dup = sum(r["duplicate_twists"] for r in short)
    line("  twists received twice", f"{dup}", "0", dup == 0)
    for key, name in (("resume_ms", "first twist"), ("first_fresh_ms", "first fresh twist"),
                      ("moving_again_ms", "robot moving again")):
        values = np.array([r[key] for r in short if r[key] is not None])
        line(f"  link up -> {name}, median / max",
             f"{np.median(values):.0f} / {values.max():.0f} ms" if len(values) else "never",
             "<= 5 s" if key == "resume_ms" else "",
             bool(len(values) == len(short) and values.max() <= 5000) if key == "resume_ms" else None)
    for r in remote:
        if r.get("long"):
            line("  outage 25 s (> 20 s lease): link up -> first twist / moving again",
                 f"{r['resume_ms']:.0f} / {r['moving_again_ms']:.0f} ms" if r["moving_again_ms"] is not None
                 else "never", "<= 5 s", r["resume_ms"] is not None and r["resume_ms"] <= 5000)
    local, _ = outage_trials(tmp, "local", trials, 2.0)
    print("task manager on the robot host (run_hosts.sh's layout; decisions cross the link):")
    halt_lines(local, 700, "jog_hold_time 600 ms + 100")
    line("  decisions queued in the outage, delivered late", f"{sum(r['late_decisions'] for r in local)}",
         "(dropped: decision_timeout)")
    moved = sum(r["moved_after_up"] for r in local)
    line("  trials where a late decision moved the robot", f"{moved}", "0", moved == 0)
    dup = sum(r["duplicate_decisions"] for r in local)
    line("  decisions received twice", f"{dup}", "0", dup == 0)


def section_throttle(tmp, models, rate_kbit, queue_bytes):
    print(f"\n## sensor host's link limited to {rate_kbit:g} kbit/s, queue {queue_bytes} B (tbf), during the replay")
    scenario = tmp / "bench_hosts.yaml"
    scenario.write_text(SCENARIO)
    tag = {}

    def on_line(text):
        if "building hosts " in text:
            tag["tag"] = text.split("building hosts ", 1)[1].split(":", 1)[0]
        if "replaying" in text and "tag" in tag:  # the replay starts START_DELAY s later
            topology = netns.Topology(tag["tag"])

            def release():
                tag["counters"] = netns.link_counters(topology, "sensor")
                netns.run_commands(topology.unthrottle_commands("sensor"))

            threading.Timer(START_DELAY + THROTTLE[0], netns.run_commands,
                            [topology.throttle_commands("sensor", rate_kbit, queue_bytes)]).start()
            threading.Timer(START_DELAY + THROTTLE[1], release).start()

    rc, out = run_script("run_hosts.sh", ["--scenario", str(scenario), "--run-dir", str(tmp / "throttle"),
                                          "--models", str(models), "--start-delay", str(START_DELAY), "--no-image"],
                         on_line)
    summary = summary_of(tmp / "throttle")
    g, f = summary["gestures"], summary["frames"]
    counters = [ln for ln in (tmp / "throttle" / "logs" / "fusion.log").read_text().splitlines()
                if "counters at exit" in ln]
    line("run_hosts.sh exit status", f"{rc}", "0", rc == 0)
    line(f"tbf drops on the sensor link (replay s {THROTTLE[0]:g}-{THROTTLE[1]:g})",
         f"{tag.get('counters', {}).get('qdisc_dropped', '?')}")
    line("glove frames lost (not fused) of the replayed", f"{f.get('dropped_frames')} of {f['expected_glove_frames']}")
    line("fusion counters at exit", counters[-1].split("counters at exit:", 1)[1].strip() if counters else "?")
    wrong = g.get("decisions", 0) - g.get("true_positives", 0)
    line("decisions / right / wrong", f"{g.get('decisions')} / {g.get('true_positives')} / {wrong}",
         "0 wrong", wrong == 0)
    line("ground truth", " ".join(g["ground_truth"]))
    line("decided", " ".join(g["decided"]))


def section_kill(tmp):
    print("\n## recognition host killed during a jog (task manager and operator feed on it)")
    hosts = dict(netns.NODE_HOSTS, feed="recognition", watch="robot", task_manager="recognition")
    graph = HostGraph(tmp / "kill", fresh_domain_id(), hosts, suffix="k")
    try:
        graph.start("iiwa_sim", "iiwa_sim", "--params-file", "params/iiwa_sim.yaml")
        graph.start("task_manager", "task_manager", "--params-file", "params/task_manager.yaml")
        watch = graph.probe("watch", "--watch")
        feeder = Feeder(graph.probe("feed", "--feed"), "SG6", 0.2)
        feeder.on.set()
        if not graph.wait_for(lambda: watch.of("motion") and watch.of("motion")[-1]["moving"], 90):
            sys.exit("the robot did not start jogging")
        graph.wait_for(lambda: False, 1.0)  # jogging for a second
        killed_at = time.time_ns()
        killed = graph.kill_host("recognition")
        still = lambda: [e for e in watch.of("motion", killed_at, key="stamp") if not e["moving"]]  # noqa: E731
        stale = lambda: [e for e in watch.of("status", killed_at) if e["code"] == 6]  # noqa: E731
        graph.wait_for(lambda: still() and stale(), 10)
        line("killed", " ".join(sorted(killed)))
        line("halt after the kill", f"{(still()[0]['stamp'] - killed_at) * 1e-6:.0f} ms" if still() else "never",
             f"<= {STALE_S * 1e3 + 100:.0f} ms", bool(still()) and (still()[0]["stamp"] - killed_at) <= 2e8)
        line("servo reports STALE_COMMAND", f"after {(stale()[0]['rx'] - killed_at) * 1e-6:.0f} ms" if stale()
             else "no", "yes", bool(stale()))
        alive = graph.nodes.procs["iiwa_sim"][0].poll() is None and watch.proc.poll() is None
        line("robot host's processes still running", "yes" if alive else "NO", "yes", alive)
        feeder.close()
    finally:
        graph.close()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--sections", nargs="+", default=["equal", "outage", "throttle", "kill"],
                        choices=["equal", "outage", "throttle", "kill"])
    parser.add_argument("--models", default=None, help="models directory (default: data discovery's)")
    parser.add_argument("--rate-kbit", type=float, default=300.0)
    parser.add_argument("--queue-bytes", type=int, default=8192)
    args = parser.parse_args()
    reason = netns.unavailable_reason()
    if reason:
        sys.exit(f"bench/hosts.py: {reason}")
    from gesture_hri.data.sources import default_models_dir

    models = Path(args.models) if args.models else REPO / default_models_dir()
    os.chdir(REPO)
    print(f"bench/hosts.py, {time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} CPUs, load "
          f"{os.getloadavg()[0]:.1f}; qdiscs missing in this kernel: {', '.join(netns.missing_qdiscs()) or 'none'}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_hosts_"))
    if "equal" in args.sections:
        section_equal(tmp, models)
    if "outage" in args.sections:
        section_outage(tmp, args.trials)
    if "throttle" in args.sections:
        section_throttle(tmp, models, args.rate_kbit, args.queue_bytes)
    if "kill" in args.sections:
        section_kill(tmp)
    print(f"\nlogs in {tmp}")


if __name__ == "__main__":
    main()
