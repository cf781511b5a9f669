"""Benchmark: fusion throughput and driver -> fusion latency (issue 2).

Runs the glove driver, tracker driver and fusion as separate processes over DDS
(loopback, private domain) on a composed scenario and prints:

- fusion throughput (fused frames/s, frames lost) at replay rates up to the fastest
  one tried, and the in-process throughput of the fusion core alone;
- per fusion policy, in stream time (the core fed in stamp order): the share of glove
  frames fused as they arrive and how long the others wait for their tracker frame;
- driver -> fusion latency at real time (p50 / p99), measured as the time a fused
  frame arrives at a subscriber minus its glove stamp (the stamp is the time the
  glove driver published the frame at rate 1).

Usage: .venv/bin/python bench/fusion.py [--scenario short] [--rates 1 5 10 20 40]
"""
import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from gesture_hri.fusion import POLICIES, FrameFusion  # noqa: E402
from gesture_hri.replay import load_recording  # noqa: E402
from gesture_hri.ros.graph import NodeProcesses, Probe, fresh_domain_id  # noqa: E402
from gesture_hri.ros.time import to_ns  # noqa: E402
from gesture_hri.stream.compose import compose  # noqa: E402
from gesture_hri.stream.stream_bag import write_stream_bag  # noqa: E402


def feed_in_stamp_order(recording, fusion):
    """Feed a recording to a fusion core in stamp order (arrival = stamp); yields (stamp of the message whose arrival
    released them, fused frames), the end-of-stream flush last (stamp None)."""
    events = sorted([(int(s), 0, i) for i, s in enumerate(recording.glove_stamps_ns)]
                    + [(int(s), 1, i) for i, s in enumerate(recording.tracker_stamps_ns)])
    for stamp, kind, i in events:
        if kind == 0:
            fusion.add_glove(stamp, recording.glove[i], arrival_ns=stamp)
        else:
            fusion.add_tracker(stamp, recording.tracker[i])
        yield stamp, fusion.release(stamp)
    yield None, fusion.flush()


def core_throughput(recording) -> float:
    """Fused frames per second of FrameFusion alone, fed in stamp order."""
    start = time.perf_counter()
    fused = sum(len(frames) for _, frames in feed_in_stamp_order(recording, FrameFusion()))
    return fused / (time.perf_counter() - start)


def core_waits(recording, policy: str) -> dict:
    """Per policy, in stream time (no transport delay): the share of glove frames fused as they arrive, and the
    wait (ms) of a glove frame for its tracker frame, mean / p99 / max."""
    waits = [(at - f.stamp_ns) * 1e-6 for at, frames in feed_in_stamp_order(recording, FrameFusion(policy=policy))
             if at is not None for f in frames]
    waits = np.asarray(waits)
    return {"at_once": float(np.mean(waits == 0)), "mean_ms": float(waits.mean()),
            "p99_ms": float(np.percentile(waits, 99)), "max_ms": float(waits.max())}


def run_graph(bag: str, rate: float, log_dir: Path) -> dict:
    from gesture_hri_msgs.msg import HandFrame

    from gesture_hri.ros import qos

    recording = load_recording(bag=bag)
    domain = fresh_domain_id()
    procs = NodeProcesses(domain, log_dir / f"rate_{rate:g}")
    probe = Probe(domain, "bench_probe")
    try:
        fused = probe.collect(HandFrame, "/hand/frame", qos.SENSOR)
        start_at = time.time() + 6.0
        params = {"bag": bag, "start_at": start_at, "rate": rate}
        procs.start("fusion", "fusion")
        procs.start("glove_driver", "glove_driver", params=params)
        procs.start("tracker_driver", "tracker_driver", params=params)
        n = len(recording.glove_stamps_ns)
        wall = recording.duration_s / rate
        probe.wait_for(lambda: len(fused) >= n, timeout=start_at - time.time() + wall + 20.0)
        procs.assert_alive()
        arrivals = np.array([t for t, _ in fused], dtype=np.int64)
        stamps = np.array([to_ns(m.header.stamp) for _, m in fused], dtype=np.int64)
        span = (arrivals[-1] - arrivals[0]) * 1e-9 if len(arrivals) > 1 else float("nan")
        latency_ms = (arrivals - stamps) * 1e-6
        procs.stop("fusion")
        return {"fusion_counters": procs.exit_counters("fusion"), "rate": rate, "glove_frames": n, "fused": len(fused),
                "lost": n - len(fused), "frames_per_s": (len(fused) - 1) / span, "latency_ms": latency_ms}
    finally:
        probe.close()
        procs.stop_all()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="short")
    parser.add_argument("--rates", type=float, nargs="+", default=[1, 5, 10, 20, 40])
    args = parser.parse_args()
    recording = load_recording(scenario=args.scenario)
    print(f"fusion benchmark — {time.strftime('%Y-%m-%d %H:%M')} — {platform.node()}, "
          f"{os.cpu_count()} CPUs, {platform.processor() or platform.machine()}")
    print(f"scenario {args.scenario}: {len(recording.glove_stamps_ns)} glove + "
          f"{len(recording.tracker_stamps_ns)} tracker frames, {recording.duration_s:.1f} s")
    print(f"fusion core alone: {core_throughput(recording):,.0f} fused frames/s (in-process)")
    for policy in POLICIES:
        w = core_waits(recording, policy)
        print(f"  policy {policy:9s}: {w['at_once']:.0%} of glove frames fused as they arrive; wait for the tracker "
              f"frame mean {w['mean_ms']:.2f} ms, p99 {w['p99_ms']:.2f} ms, max {w['max_ms']:.2f} ms (stream time)")
    print()
    print(f"{'rate':>6} {'glove frames':>12} {'fused':>7} {'lost':>5} {'fused frames/s':>15} "
          f"{'latency p50 ms':>15} {'p99 ms':>8}")
    real_time = None
    with tempfile.TemporaryDirectory() as tmp:
        bag = str(Path(tmp) / "bench_bag")
        write_stream_bag(compose(args.scenario), bag)
        for rate in args.rates:
            r = run_graph(bag, rate, Path(tmp))
            real_time = r if rate == 1 else real_time
            lat = r["latency_ms"]
            p50, p99 = (np.percentile(lat, 50), np.percentile(lat, 99)) if rate == 1 else (np.nan, np.nan)
            print(f"{rate:>6g} {r['glove_frames']:>12} {r['fused']:>7} {r['lost']:>5} "
                  f"{r['frames_per_s']:>15.1f} {p50:>15.2f} {p99:>8.2f}   fusion: {r['fusion_counters']}",
                  flush=True)
    print("\nlatency = arrival of /hand/frame at a subscriber - glove stamp (real time only); "
          "includes the fusion's wait for the tracker frame after the glove frame (a few ms).")
    if real_time is not None:
        fps = real_time["frames_per_s"]
        print(f"at real time: fused frames delivered at {fps:.1f} /s (target 100 /s +- 3 %: "
              f"{'OK' if abs(fps - 100) <= 3 else 'MISSED'}), lost {real_time['lost']} (target 0: "
              f"{'OK' if real_time['lost'] == 0 else 'MISSED'})")


if __name__ == "__main__":
    main()
