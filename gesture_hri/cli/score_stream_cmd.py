"""`gesture-hri score-stream`: replay a composed bag through the recognition graph and score its decisions.

Live (default): the drivers, fusion, segmentation, SG / DG classifiers and decision
run as separate processes on a private ROS domain, at real time; decisions are
received with their arrival time (latency = arrival - stamp of the triggering
frame, which at rate 1 is that frame's publication time). ``--offline`` runs the
same pipeline in-process instead (latency = compute time). Prints event
precision / recall / F1, confusion, false activations, earliness, latency, frame
drops and the frame-level segmentation accuracy.
"""
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from gesture_hri.cli.arg_types import non_negative_float
from gesture_hri.fusion import DEFAULT_POLICY, POLICIES
from gesture_hri.online.calibration import score_segmentation
from gesture_hri.online.decision import DecisionParams
from gesture_hri.online.offline import fuse_stream
from gesture_hri.online.params_file import read_node_parameters, shipped_params_file
from gesture_hri.online.pipeline import OnlineRecognizer
from gesture_hri.online.scoring import ScoredDecision, score_stream, stream_blocks
from gesture_hri.online.segmentation import SegmentationParams, segment_frames
from gesture_hri.stream.stream_bag import read_stream_bag


def register(subparsers):
    p = subparsers.add_parser("score-stream", help="replay a composed bag through the recognition graph and score it")
    p.add_argument("--bag", required=True, help="bag written by `gesture-hri compose` (with ground truth)")
    p.add_argument("--models", default="models", help="models directory (gesture-hri train)")
    p.add_argument("--segmentation", default=None,
                   help="segmentation parameter file (default: the shipped params/segmentation.yaml)")
    p.add_argument("--decision", default=None, help="decision parameter file (default: the shipped params/decision.yaml)")
    p.add_argument("--offline", action="store_true", help="run the pipeline in-process instead of the live nodes")
    p.add_argument("--domain-id", type=int, default=57, help="ROS_DOMAIN_ID of the live run (default 57)")
    p.add_argument("--fusion-policy", choices=POLICIES, default=DEFAULT_POLICY,
                   help=f"fusion's policy parameter (default {DEFAULT_POLICY}; docs/pipeline.md)")
    p.add_argument("--tolerance", type=non_negative_float, default=1.0,
                   help="s after a gesture's end a decision still matches")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    args.segmentation = args.segmentation or shipped_params_file("segmentation.yaml")
    args.decision = args.decision or shipped_params_file("decision.yaml")
    stream = read_stream_bag(args.bag, require_truth=True)
    seg = SegmentationParams.from_dict(read_node_parameters(args.segmentation, "segmentation"), args.segmentation)
    dec = decision_params(args.decision)
    fused = fuse_stream(stream, policy=args.fusion_policy)
    results = {"bag": str(args.bag), "duration_s": stream.duration_s, "mode": "offline" if args.offline else "live",
               "segmentation": score_segmentation(segment_frames(fused.frames, seg), stream.truth.phase).as_dict()}
    blocks = None
    if args.offline:
        decisions, extra, segment_events = offline_decisions(args.models, seg, dec, fused)
        blocks = stream_blocks(segment_events, fused.stamps_ns, stream.glove_stamps, stream.truth)
    else:
        decisions, extra = live_decisions(args, stream)
    score = score_stream(decisions, stream.events, stream.glove_stamps, stream.truth.phase, args.tolerance, blocks)
    results.update(score.summary(), **extra)
    print(json.dumps(json_safe(results), indent=1, allow_nan=False) if args.json else format_results(results))
    return 0


def json_safe(value):
    """``value`` with NaN / inf numbers as None (null): strict JSON, e.g. a latency percentile of no decisions."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def decision_params(path) -> DecisionParams:
    """The decision parameters of ``path``; unknown names are an error naming the file."""
    values = read_node_parameters(path, "decision")
    unknown = sorted(set(values) - set(DecisionParams.names()))
    if unknown:
        raise ValueError(f"{path}: unknown decision parameter(s) {unknown}; expected {list(DecisionParams.names())}")
    try:
        return DecisionParams(**values)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def offline_decisions(models_dir, seg, dec, fused):
    """Decisions of the in-process pipeline (latency = compute time of the triggering frame), extras, segment events."""
    from gesture_hri.online.dynamic_block import shipped_block_settings
    from gesture_hri.recognition.deployed import load_deployed

    out = OnlineRecognizer(load_deployed(models_dir), seg, dec, **shipped_block_settings()).run(
        fused.stamps_ns, fused.frames)
    decisions = [ScoredDecision(d.stamp_ns, d.label, d.early, t, d.segment_id)
                 for d, t in zip(out.decisions, out.processing_s)]
    return decisions, {"frames_in": len(fused), "frames_dropped": 0}, out.events


def live_decisions(args, stream):
    """Decisions of the live graph on the bag replayed at real time."""
    from gesture_hri_msgs.msg import GestureDecision, HandFrame, MotionState

    from gesture_hri.ros import qos
    from gesture_hri.ros.graph import NodeProcesses, Probe
    from gesture_hri.ros.time import to_ns

    logs = Path(tempfile.mkdtemp(prefix="score_stream_"))
    procs, probe = NodeProcesses(args.domain_id, logs), Probe(args.domain_id, "score_stream")
    try:
        decisions = probe.collect(GestureDecision, "/gesture/decision", qos.RELIABLE)
        frames = probe.collect(HandFrame, "/hand/frame", qos.SENSOR)
        states = probe.collect(MotionState, "/motion/state", qos.SENSOR)
        models = str(Path(args.models).resolve())
        procs.start("fusion", "fusion", params={"policy": args.fusion_policy})
        procs.start("segmentation", "segmentation", "--params-file", str(Path(args.segmentation).resolve()))
        procs.start("sg_classifier", "sg_classifier", params={"models_dir": models})
        procs.start("dg_classifier", "dg_classifier", params={"models_dir": models})
        procs.start("decision", "decision", "--params-file", str(Path(args.decision).resolve()))
        for topic in ("/gesture/decision", "/gesture/static_scores", "/gesture/dynamic_scores", "/motion/state"):
            probe.wait_for(lambda topic=topic: probe.node.count_publishers(topic) >= 1 or procs.dead() is not None,
                           60)
            if procs.dead() is not None:  # e.g. a classifier refusing its models: its own line, at once
                raise ValueError(f"{procs.dead()} (node logs in {logs})")
            if probe.node.count_publishers(topic) < 1:
                raise ValueError(f"no publisher on {topic} after 60 s; node logs in {logs}")
        start_at = time.time() + 3.0
        drivers = {"bag": str(Path(args.bag).resolve()), "start_at": start_at}
        procs.start("glove_driver", "glove_driver", params=drivers)
        procs.start("tracker_driver", "tracker_driver", params=drivers)
        n = len(stream.glove_stamps)
        probe.wait_for(lambda: len(states) >= n, timeout=start_at + stream.duration_s + 10 - time.time())
        time.sleep(1.0)
        if procs.dead() is not None:
            raise ValueError(f"{procs.dead()} during the replay (node logs in {logs})")
        offset = int(start_at * 1e9) - min(int(stream.glove_stamps[0]), int(stream.tracker_stamps[0]))
        out = [ScoredDecision(to_ns(m.header.stamp) - offset, m.label, m.early, (t - to_ns(m.header.stamp)) * 1e-9)
               for t, m in decisions]
        seqs = np.array([m.seq for _, m in states])
        extra = {"frames_in": n, "hand_frames_received": len(frames), "motion_states_received": len(states),
                 "frames_dropped": int(n - len(np.unique(seqs))), "logs": str(logs)}
        return out, extra
    finally:
        procs.stop_all()
        probe.close()


def format_results(r) -> str:
    s = r["segmentation"]
    lines = [
        f"{r['mode']} run of {r['bag']} ({r['duration_s']:.1f} s)",
        f"segmentation: frame accuracy {100 * s['accuracy']:.2f} % (over {100 * s['over_segmentation']:.2f} %, "
        f"under {100 * s['under_segmentation']:.2f} %; {s['detected_blocks']} blocks, {s['true_blocks']} true)",
        f"events {r['events']}, decisions {r['decisions']}, correct {r['true_positives']}: precision "
        f"{r['precision']:.3f}, recall {r['recall']:.3f}, F1 {r['f1']:.3f}" + (
            f" ({r['held_from_start']} gesture(s) held from the stream's start, not decided: not counted)"
            if r.get("held_from_start") else ""),
        f"false activations {r['false_activations']} in {r['idle_transition_min']:.2f} min of idle+transitions "
        f"({r['false_activations_per_10min']:.2f} per 10 min)",
        f"dynamic gestures decided correctly {r['dynamic_correct']} of {r['dynamic_events']}; non-gesture blocks "
        f"accepted as gestures {r['non_gesture_accepted']} of {r['non_gesture_blocks']}"
        + ("" if r["mode"] == "offline" else " (counted offline only)"),
        f"early commits {r['early_commits']} ({100 * r['early_correct_fraction']:.0f} % correct), median completion "
        f"at decision {100 * r['earliness_median']:.0f} % of the gesture",
        f"latency frame in -> decision out: p50 {r['latency_ms_p50']:.1f} ms, p99 {r['latency_ms_p99']:.1f} ms",
        f"frames: {r['frames_in']} in, {r['frames_dropped']} dropped",
        "confusion (true->decided, off-diagonal): " + ", ".join(
            f"{k} x{v}" for k, v in r["confusion"].items() if k.split("->")[0] != k.split("->")[1]),
    ]
    return "\n".join(lines)
