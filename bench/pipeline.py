"""Benchmark of the whole loop: scripts/run_pipeline.sh at real time and faster replay rates.

For each rate: end-to-end latency from a gesture's triggering frame (the frame whose
arrival made the decision) to the robot's first motion (p50 / p99), frame -> decision,
dropped frames, decisions equal to the real-time run's, CPU per node (psutil, % of one
core over the run). A rate counts as held when no frame is dropped and the decisions
are those of the real-time run. CPU is averaged from the graph being up to the end of
the run (start delay, replay and settle time), so at high rates it understates the load
during the replay itself.

    .venv/bin/python bench/pipeline.py [--rates 1 2 5 10] [--models models] [--domain 64] [--out DIR]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

REPO = Path(__file__).resolve().parents[1]
SCENARIO = """
name: bench_pipeline
subjects: [3]
seed: 5
start: {position_cm: [90.0, -10.0, 10.0], yaw_deg: -80.0}
transition: {duration_s: [0.5, 0.7], move_cm: [2.0, 4.0], turn_deg: [0.0, 5.0], rest_after_dynamic_s: [0.3, 0.5]}
hold_s: [1.2, 1.5]
sequence:
  - {idle: 0.5}
  - {static: SG24}
  - repeat: 2
    items: [{static: SG6}, {static: SG7}, {static: SG2}, {static: SG3}, {dynamic: DG4}]
  - {static: SG24}
  - {idle: 1.0}
"""
TARGETS = {"latency_p99_ms": 50.0, "decision_p50_ms": 100.0, "dropped_at_real_time": 0, "rate_held": 5.0}


def node_name(cmdline) -> str | None:
    if "run" in cmdline and "--ros-args" in cmdline:
        return cmdline[cmdline.index("run") + 1]
    if "pipeline" in cmdline and "monitor" in cmdline:
        return "monitor"
    return None


def run_once(rate: float, scenario: Path, models: str, run_dir: Path, domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    cmd = [str(REPO / "scripts" / "run_pipeline.sh"), "--scenario", str(scenario), "--rate", str(rate),
           "--models", models, "--run-dir", str(run_dir), "--no-image"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    cpu, procs = {}, {}
    started, last = None, time.monotonic()
    while proc.poll() is None:
        for child in psutil.Process(proc.pid).children(recursive=True) if psutil.pid_exists(proc.pid) else []:
            try:
                name = node_name(child.cmdline())
                if name:
                    procs.setdefault(child.pid, (name, child))
                    t = child.cpu_times()
                    cpu[child.pid] = (name, t.user + t.system)
            except psutil.Error:
                continue
        if started is None and (run_dir / "ready.json").exists():
            started = {pid: c for pid, (_, c) in cpu.items()}, time.monotonic()
        last = time.monotonic()
        time.sleep(0.25)
    out = proc.stdout.read()
    if proc.returncode != 0:
        raise RuntimeError(f"run at rate {rate} failed ({proc.returncode}):\n{out[-3000:]}")
    summary = json.loads((run_dir / "summary.json").read_text())
    ready = json.loads((run_dir / "ready.json").read_text())
    replay_s = ready["duration_s"] / rate
    base, t_ready = started if started else ({}, last)
    window_s = max(last - t_ready, 1e-3)  # graph up -> end of the run: start delay, replay, settle
    per_node = {}
    for pid, (name, total) in cpu.items():
        per_node[name] = per_node.get(name, 0.0) + 100.0 * (total - base.get(pid, 0.0)) / window_s
    return {"rate": rate, "summary": summary, "cpu_percent": per_node, "replay_s": replay_s, "window_s": window_s}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[1.0, 2.0, 5.0, 10.0])
    parser.add_argument("--models", default=str(REPO / "models"))
    parser.add_argument("--domain", type=int, default=64)
    parser.add_argument("--out", default=None, help="keep the run directories here")
    args = parser.parse_args(argv)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_pipeline_"))
    out.mkdir(parents=True, exist_ok=True)
    scenario = out / "bench_pipeline.yaml"
    scenario.write_text(SCENARIO)
    print(f"machine: {os.cpu_count()} CPUs, {psutil.cpu_freq().max if psutil.cpu_freq() else '?'} MHz; "
          f"date {time.strftime('%Y-%m-%d %H:%M')}; runs in {out}")
    results = []
    for rate in args.rates:
        results.append(run_once(rate, scenario, args.models, out / f"rate_{rate:g}", args.domain))
        r = results[-1]
        s = r["summary"]
        lat, frames = s["latency"], s["frames"]
        print(f"\nrate {rate:g}x ({r['replay_s']:.1f} s replay): decided {' '.join(s['gestures']['decided'])}")
        print(f"  correct {s['gestures'].get('true_positives', 0)}/{s['gestures'].get('events', 0)}, "
              f"dropped frames {frames.get('dropped_frames')} of {frames['expected_glove_frames']}")
        for key in ("frame_to_decision", "frame_to_twist", "frame_to_motion"):
            e = lat[key]
            if e["n"]:
                print(f"  {key:<18} p50 {e['p50_ms']:6.1f} ms  p99 {e['p99_ms']:6.1f} ms  (n={e['n']})")
        print(f"  CPU % of one core over the {r['window_s']:.1f} s from graph up to the end: " + ", ".join(f"{k} {v:.0f}" for k, v in sorted(r["cpu_percent"].items())))
    reference = results[0]["summary"]["gestures"]["decided"]
    held = [r["rate"] for r in results
            if r["summary"]["frames"].get("dropped_frames", 1) == 0 and r["summary"]["gestures"]["decided"] == reference]
    real = results[0]["summary"]
    p99 = real["latency"]["frame_to_motion"]["p99_ms"]
    print("\nagainst the targets (rate %gx is the reference):" % results[0]["rate"])
    print(f"  triggering frame -> robot motion p99 at real time: {p99 if p99 is None else round(p99, 1)} ms "
          f"(target <= {TARGETS['latency_p99_ms']:g} ms; paper ~300 ms)")
    p50 = real["latency"]["frame_to_decision"]["p50_ms"]
    print(f"  triggering frame -> decision p50 at real time: {p50 if p50 is None else round(p50, 1)} ms "
          f"(target <= {TARGETS['decision_p50_ms']:g} ms)")
    print(f"  dropped frames at real time: {real['frames'].get('dropped_frames')} "
          f"(target {TARGETS['dropped_at_real_time']})")
    print(f"  rates held (no drop, same decisions as real time): {held}; fastest {max(held) if held else None}x "
          f"(target >= {TARGETS['rate_held']:g}x)")
    (out / "bench_pipeline.json").write_text(json.dumps(
        [{k: v for k, v in r.items() if k != "summary"} | {"latency": r["summary"]["latency"],
                                                            "frames": r["summary"]["frames"],
                                                            "decided": r["summary"]["gestures"]["decided"]}
         for r in results], indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
