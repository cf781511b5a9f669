"""Benchmark of the whole loop: scripts/run_pipeline.sh, separate processes and composed, at several rates.

For each mode (``separate``: one process per node; ``composed``: the groups of
params/pipeline.yaml, ``--composed``; ``composed-dds``: the same groups with no
in-process delivery, their messages over DDS) and rate: end-to-end latency from a gesture's
triggering frame (the frame whose arrival made the decision) to the robot's first
motion and to the decision (p50 / p99), dropped frames, whether the decisions equal
the first rate's run of the same mode (and, for composed, the separate run at that
rate), CPU per process (psutil, % of one core over the run), the machine's load
average before and after, and a CPU probe (`cpu_probe_ms`) before and after all runs. A rate counts as held when no frame is dropped and the
decisions are those of the reference run. CPU is averaged from the graph being up to
the end of the run (start delay, replay and settle time), so at high rates it
understates the load during the replay itself; the whole graph's CPU is also given
per second of replay. ``--out DIR/bench_pipeline.json``: ``{"cpu_probe_ms": {"before", "after"}, "runs": [...]}``.

    .venv/bin/python bench/pipeline.py [--modes separate composed [composed-dds]] [--rates 1 5 10 20]
        [--executor events|single] [--fusion-policy nearest|preceding|latest] [--start-delay S] [--repeat N]
        [--models models] [--out DIR]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

REPO = Path(__file__).resolve().parents[1]


def cpu_probe_ms(repeats: int = 7) -> float:
    """Median ms of a fixed single-thread workload of the nodes' kind (small numpy operations and Python calls,
    no I/O), printed before and after the runs: the graph took 2.5x the CPU on one session's 2-core VM of the
    same type as on another's, so runs of different days and machines compare only by such a measure."""
    rng = np.random.default_rng(0)
    frames, weights = rng.normal(size=(15, 28)), rng.normal(size=(15, 2))
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(2000):
            measures = frames.T @ weights
            np.linalg.norm(measures[:3, 0]), float(np.abs(measures).max())
            {"seq": 1, "stamp": 2.0, "values": list(frames[0, :6])}.get("values")
        times.append(time.perf_counter() - start)
    return float(np.median(times) * 1e3)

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
# issue 11's targets (2 cores)
TARGETS = {"motion_p99_ms": 30.0, "decision_p99_ms": {"separate": 10.0, "composed": 5.0},
           "rate_held": {"separate": 5.0, "composed": 10.0}, "cpu_1x": {"separate": 60.0, "composed": 40.0}}
MODES = ("separate", "composed", "composed-dds")


def target(name: str, mode: str) -> float:
    return TARGETS[name]["composed" if mode.startswith("composed") else mode]


def dds_only_pipeline(path: Path) -> Path:
    """params/pipeline.yaml with every group's in-process delivery off, written to ``path``."""
    import yaml

    data = yaml.safe_load((REPO / "params" / "pipeline.yaml").read_text())
    data["groups"] = {name: {"nodes": members["nodes"] if isinstance(members, dict) else members,
                             "intra_process": False} for name, members in (data.get("groups") or {}).items()}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def process_name(cmdline) -> str | None:
    """The node (``gesture-hri run [--executor K] NODE``), group (``run-group --name G``) or monitor of a process."""
    if "run-group" in cmdline and "--name" in cmdline:
        return cmdline[cmdline.index("--name") + 1]
    if "run" in cmdline and "--ros-args" in cmdline:
        rest = cmdline[cmdline.index("run") + 1:]
        while rest and rest[0].startswith("-"):
            rest = rest[2:] if rest[0] == "--executor" else rest[1:]
        return rest[0] if rest else None
    if "pipeline" in cmdline and "monitor" in cmdline:
        return "monitor"
    return None


def run_once(mode: str, rate: float, scenario: Path, args, run_dir: Path) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.executor:
        env["GESTURE_HRI_EXECUTOR"] = args.executor
    cmd = [str(REPO / "scripts" / "run_pipeline.sh"), "--scenario", str(scenario), "--rate", str(rate),
           "--models", args.models, "--run-dir", str(run_dir), "--no-image", "--start-delay", str(args.start_delay)]
    cmd += ["--composed"] if mode.startswith("composed") else []
    if mode == "composed-dds":
        cmd += ["--pipeline", str(dds_only_pipeline(run_dir.parent / "pipeline_dds.yaml"))]
    cmd += ["--set", f"fusion:policy:={args.fusion_policy}"] if args.fusion_policy else []
    load_before = os.getloadavg()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    cpu = {}
    started, last = None, time.monotonic()
    while proc.poll() is None:
        for child in psutil.Process(proc.pid).children(recursive=True) if psutil.pid_exists(proc.pid) else []:
            try:
                name = process_name(child.cmdline())
                if name:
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
        raise RuntimeError(f"{mode} run at rate {rate} failed ({proc.returncode}):\n{out[-3000:]}")
    summary = json.loads((run_dir / "summary.json").read_text())
    ready = json.loads((run_dir / "ready.json").read_text())
    replay_s = ready["duration_s"] / rate
    base, t_ready = started if started else ({}, last)
    window_s = max(last - t_ready, 1e-3)  # graph up -> end of the run: start delay, replay, settle
    per_process, cpu_s = {}, 0.0
    for pid, (name, total) in cpu.items():
        used = total - base.get(pid, 0.0)
        cpu_s += used if name != "monitor" else 0.0
        per_process[name] = per_process.get(name, 0.0) + 100.0 * used / window_s
    return {"mode": mode, "rate": rate, "summary": summary, "cpu_percent": per_process, "replay_s": replay_s,
            "window_s": window_s, "graph_cpu_s": cpu_s, "load_before": load_before, "load_after": os.getloadavg()}


def decided(result) -> list[str]:
    return result["summary"]["gestures"]["decided"]


def equal(r: dict, reference: dict) -> str:
    """Whether ``r`` decided what ``reference`` did ("no decisions" when neither decided anything: no evidence)."""
    if not decided(reference) and not decided(r):
        return "no decisions"
    return "yes" if decided(r) == decided(reference) else "NO"


def held(r: dict, reference: dict) -> bool:
    """No frame dropped, and the reference's decisions (there were some)."""
    return r["summary"]["frames"].get("dropped_frames", 1) == 0 and equal(r, reference) == "yes"


def report(r: dict, reference: dict | None, separate: dict | None) -> None:
    s = r["summary"]
    lat, frames = s["latency"], s["frames"]
    print(f"\n{r['mode']} {r['rate']:g}x ({r['replay_s']:.1f} s replay; load average {r['load_before'][0]:.1f} "
          f"before, {r['load_after'][0]:.1f} after): decided {' '.join(decided(r))}")
    same = "reference" if reference is None else equal(r, reference)
    vs = "" if separate is None else f"; equal to separate at {r['rate']:g}x: {equal(r, separate)}"
    print(f"  correct {s['gestures'].get('true_positives', 0)}/{s['gestures'].get('events', 0)}, dropped frames "
          f"{frames.get('dropped_frames')} of {frames['expected_glove_frames']}; decisions equal to "
          f"{r['mode']} {r.get('reference_rate', r['rate']):g}x: {same}{vs}")
    for key in ("frame_to_decision", "frame_to_twist", "frame_to_motion"):
        e = lat[key]
        if e["n"]:
            print(f"  {key:<18} p50 {e['p50_ms']:6.1f} ms  p99 {e['p99_ms']:6.1f} ms  (n={e['n']})")
    print(f"  CPU % of one core over the {r['window_s']:.1f} s from graph up to the end: "
          + ", ".join(f"{k} {v:.0f}" for k, v in sorted(r["cpu_percent"].items()))
          + f"; graph total {sum(v for k, v in r['cpu_percent'].items() if k != 'monitor'):.0f} "
            f"(monitor excluded), {r['graph_cpu_s']:.1f} CPU-s")


def main(argv=None) -> int:
    from gesture_hri.atomic_io import write_text_atomic

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", nargs="+", choices=MODES, default=["separate", "composed"])
    parser.add_argument("--rates", type=float, nargs="+", default=[1.0, 5.0, 10.0, 20.0],
                        help="replay rates; the first is each mode's reference (default 1 5 10 20)")
    parser.add_argument("--executor", choices=["events", "single"], default=None,
                        help="GESTURE_HRI_EXECUTOR of every node (default: the nodes' default)")
    parser.add_argument("--fusion-policy", choices=["nearest", "preceding", "latest"], default=None,
                        help="fusion's policy parameter (default: the node's default)")
    parser.add_argument("--start-delay", type=float, default=5.0,
                        help="run_pipeline.sh --start-delay: s from the graph up to the first frame (raise it on a "
                             "loaded machine, where the drivers start slowly and miss the first frames)")
    parser.add_argument("--repeat", type=int, default=2,
                        help="times the scenario's block of five gestures repeats (default 2: 11 decisions, whose "
                             "p99 is their slowest; 20: 101 decisions, 4 min per run at 1x)")
    parser.add_argument("--models", default=str(REPO / "models"))
    parser.add_argument("--domain", type=int, default=64)
    parser.add_argument("--out", default=None, help="keep the run directories here")
    args = parser.parse_args(argv)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_pipeline_"))
    out.mkdir(parents=True, exist_ok=True)
    scenario = out / "bench_pipeline.yaml"
    scenario.write_text(SCENARIO.replace("repeat: 2", f"repeat: {args.repeat}"))
    freq = psutil.cpu_freq()
    probe_before = cpu_probe_ms()
    print(f"machine: {os.cpu_count()} CPUs, {freq.max if freq else '?'} MHz; load average "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}; date {time.strftime('%Y-%m-%d %H:%M')}; executor "
          f"{args.executor or 'default'}, fusion policy {args.fusion_policy or 'default'}; runs in {out}")
    print(f"CPU probe (a fixed single-thread workload, lower is faster): {probe_before:.1f} ms")
    results = {mode: [] for mode in args.modes}
    for rate in args.rates:
        for mode in args.modes:
            r = run_once(mode, rate, scenario, args, out / f"{mode}_rate_{rate:g}")
            reference = results[mode][0] if results[mode] else None
            r["reference_rate"] = args.rates[0]
            separate = next((s for s in results.get("separate", []) if s["rate"] == rate), None) \
                if mode.startswith("composed") else None
            results[mode].append(r)
            report(r, reference, separate)
    probe_after = cpu_probe_ms()
    print(f"\nCPU probe: {probe_before:.1f} ms before the runs, {probe_after:.1f} ms after")
    print(f"\nagainst the targets (each mode's reference rate {args.rates[0]:g}x):")
    for mode, runs in results.items():
        ref = runs[0]
        rates = [r["rate"] for r in runs if held(r, ref)]
        lat = ref["summary"]["latency"]
        motion, decision = lat["frame_to_motion"]["p99_ms"], lat["frame_to_decision"]["p99_ms"]
        cpu = sum(v for k, v in ref["cpu_percent"].items() if k != "monitor")
        print(f"  {mode}: frame -> robot motion p99 {motion if motion is None else round(motion, 1)} ms "
              f"(target <= {TARGETS['motion_p99_ms']:g}); frame -> decision p99 "
              f"{decision if decision is None else round(decision, 1)} ms (target <= "
              f"{target('decision_p99_ms', mode):g}); graph CPU {cpu:.0f} % of a core (target <= "
              f"{target('cpu_1x', mode):g}); rates held {rates}, fastest {max(rates) if rates else None}x "
              f"(target >= {target('rate_held', mode):g}x)")
    write_text_atomic(out / "bench_pipeline.json", json.dumps(
        {"cpu_probe_ms": {"before": probe_before, "after": probe_after},
         "runs": [{k: v for k, v in r.items() if k != "summary"} | {"latency": r["summary"]["latency"],
                                                                     "frames": r["summary"]["frames"],
                                                                     "decided": decided(r)}
                  for runs in results.values() for r in runs]}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
