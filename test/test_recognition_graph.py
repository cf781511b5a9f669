"""Integration: drivers, fusion, segmentation, SG and DG classifiers and decision as separate processes.

One short composed stream (subjects the models were not trained on) is replayed
at real time through the live graph, with a tracker dropout in the middle of a
dynamic gesture. Checked on that one run: the decisions against the ground truth
and against the same pipeline run offline, nothing decided for the interrupted
gesture and nobody crashed, per-frame motion states and segment events. Runs on UC2017 or,
without the files, on the SYNTHETIC static set (as compose does); latencies are measured by
bench/pipeline.py, not asserted here.
"""
import dataclasses
import time
from collections import Counter

import numpy as np
import pytest
from gesture_hri_msgs.msg import GestureDecision, GestureScores, MotionState, SegmentEvent

from gesture_hri.online.decision import DecisionParams
from gesture_hri.online.offline import fuse_stream
from gesture_hri.online.params_file import read_node_parameters
from gesture_hri.online.pipeline import OnlineRecognizer
from gesture_hri.online.scoring import ScoredDecision, score_stream
from gesture_hri.online.segmentation import SegmentationParams
from gesture_hri.recognition.deployed import load_deployed
from gesture_hri.ros import qos
from gesture_hri.ros.graph import REPO, first_stamp
from gesture_hri.ros.time import to_ns
from gesture_hri.stream.compose import compose
from gesture_hri.stream.stream_bag import write_stream_bag
from graph_models import train_small_models

pytestmark = pytest.mark.ros

SCENARIO = {
    "name": "recognition_graph", "subjects": [6, 7], "dg_subjects": [105, 106], "seed": 3,
    "start": {"position_cm": [90.0, -10.0, 10.0], "yaw_deg": -80.0},
    "transition": {"rest_after_dynamic_s": [0.3, 0.5]},  # users pause after a dynamic gesture (docs/online.md)
    "sequence": [{"idle": 1.0}, {"static": "SG2", "hold_s": 1.5}, {"dynamic": "DG3"},
                 {"static": "SG7", "hold_s": 1.5}, {"dynamic": "DG4"},
                 {"static": "SG12", "hold_s": 1.5}, {"dynamic": "DG1"}, {"static": "SG24", "hold_s": 1.5},
                 {"idle": 1.0}],
}
DROPOUT_EVENT = 5  # the DG1: the tracker goes silent in its middle


@pytest.fixture(scope="module")
def stream_with_dropout(tmp_path_factory):
    """The composed stream with 0.3 s of tracker frames removed in the middle of a dynamic gesture."""
    stream = compose(SCENARIO)
    event = stream.events[DROPOUT_EVENT]
    assert event.kind == "dynamic"
    middle = (event.start_stamp + event.end_stamp) // 2
    keep = np.abs(stream.tracker_stamps - middle) > 150_000_000
    stream = dataclasses.replace(stream, tracker_stamps=stream.tracker_stamps[keep], tracker=stream.tracker[keep])
    bag = tmp_path_factory.mktemp("bag") / "stream"
    write_stream_bag(stream, bag)
    return stream, bag, (middle - 150_000_000, middle + 150_000_000)


@pytest.fixture(scope="module")
def models_dir(tmp_path_factory, stream_with_dropout):
    """Small, fast models of the deployed kinds, trained without the stream's subjects (6 and 7, or the
    synthetic subjects that play them)."""
    return train_small_models(tmp_path_factory.mktemp("models"), stream_with_dropout[0].subject_map)


def test_live_graph_decides_like_ground_truth_and_survives_a_tracker_dropout(nodes, probe, models_dir,
                                                                          stream_with_dropout):
    stream, bag, (gap_start, gap_end) = stream_with_dropout
    decisions = probe.collect(GestureDecision, "/gesture/decision", qos.RELIABLE)
    events = probe.collect(SegmentEvent, "/segment/events", qos.RELIABLE)
    states = probe.collect(MotionState, "/motion/state", qos.SENSOR)
    dyn_scores = probe.collect(GestureScores, "/gesture/dynamic_scores", qos.RELIABLE)
    static_scores = probe.collect(GestureScores, "/gesture/static_scores", qos.RELIABLE)
    params = {name: REPO / f"params/{name}.yaml" for name in ("segmentation", "decision")}
    started = time.monotonic()
    nodes.start("fusion", "fusion")
    assert probe.wait_for_publishers("/hand/frame", timeout=60)
    startup_s = time.monotonic() - started  # how long a light node takes to come up on this machine now
    nodes.start("segmentation", "segmentation", "--params-file", str(params["segmentation"]))
    nodes.start("sg_classifier", "sg_classifier", params={"models_dir": models_dir})
    nodes.start("dg_classifier", "dg_classifier", params={"models_dir": models_dir})
    nodes.start("decision", "decision", "--params-file", str(params["decision"]))
    for topic in ("/gesture/decision", "/gesture/static_scores", "/gesture/dynamic_scores", "/segment/events"):
        assert probe.wait_for_publishers(topic, timeout=30), topic
    # Both drivers start at start_at; a late one would send its overdue frames in one burst.
    start_at = time.time() + 2.0 + 2 * startup_s
    drivers = {"bag": str(bag), "start_at": start_at, "exit_when_done": True}
    replay = [nodes.start(name, name, params=drivers) for name in ("glove_driver", "tracker_driver")]
    assert probe.wait_for_publishers("/glove/raw", timeout=20)
    n_frames = len(stream.glove_stamps)
    assert probe.wait_for(lambda: all(p.poll() is not None for p in replay),
                          timeout=start_at + stream.duration_s + 60 - time.time()), \
        "the drivers did not finish" + nodes.not_ended("glove_driver", "tracker_driver")
    assert [p.returncode for p in replay] == [0, 0], nodes.log("glove_driver")[-2000:]

    def last_segment_answered():
        """Each scored segment has its score, and the last one (a static sample) its decision."""
        scored = {m.segment_id for _, m in list(events) if m.event in (SegmentEvent.STATIC_SAMPLE,
                                                                        SegmentEvent.DYNAMIC_END)}
        answered = ({m.segment_id for _, m in list(static_scores)}
                    | {m.segment_id for _, m in list(dyn_scores) if m.final})
        return bool(scored) and scored <= answered and any(m.segment_id == max(scored) for _, m in list(decisions))

    probe.wait_for(last_segment_answered, timeout=30)  # (if the last sample is rejected: the deadline)
    for name in ("fusion", "segmentation", "sg_classifier", "dg_classifier", "decision"):
        assert nodes.procs[name][0].poll() is None, f"{name} died:\n{nodes.log(name)[-3000:]}"

    offset = int(start_at * 1e9) - min(int(stream.glove_stamps[0]), int(stream.tracker_stamps[0]))
    live = [(t, m) for t, m in decisions]
    scored = [ScoredDecision(to_ns(m.header.stamp) - offset, m.label, m.early) for _, m in live]
    # Against the ground truth (tiny models, unseen subjects): most gestures right, nothing in idle.
    score = score_stream(scored, stream.events, stream.glove_stamps, stream.truth.phase)
    assert score.true_positives >= 4, score.summary()
    assert score.false_activations == 0, score.summary()
    # The tracker dropout: the interrupted gesture is aborted, never classified at its end, never decided.
    aborts = [m for _, m in events if m.event == SegmentEvent.DYNAMIC_ABORT]
    assert len(aborts) == 1
    aborted = aborts[0].segment_id
    assert not any(m.segment_id == aborted and m.kind == GestureDecision.DYNAMIC for _, m in live)
    assert not any(m.final and m.segment_id == aborted for _, m in dyn_scores)
    # Each dynamic gesture's rest is a pause of its block: classified there (pause=true, never final).
    pauses = [m for _, m in dyn_scores if m.pause]
    assert pauses and not any(m.final for m in pauses) and all(m.model for m in pauses)
    gap = (gap_start + offset, gap_end + offset)
    assert not any(gap[0] <= to_ns(m.header.stamp) <= gap[1] + 200_000_000 for _, m in live)
    # The same pipeline offline on the same stream gives the same decisions.
    seg = SegmentationParams.from_dict(read_node_parameters(params["segmentation"], "segmentation"))
    dec = DecisionParams(**read_node_parameters(params["decision"], "decision"))
    fused = fuse_stream(stream)
    offline = OnlineRecognizer(load_deployed(models_dir), seg, dec).run(fused.stamps_ns, fused.frames)
    live_labels, offline_labels = [m.label for _, m in live], [d.label for d in offline.decisions]
    assert len(offline_labels) >= 4
    assert sum((Counter(live_labels) - Counter(offline_labels)).values()) <= 1, (live_labels, offline_labels)
    assert sum((Counter(offline_labels) - Counter(live_labels)).values()) <= 1, (live_labels, offline_labels)
    # The static samples' pose_change goes out with them, as offline (float32 on the wire).
    live_change = {m.segment_id: m.pose_change for _, m in events if m.event == SegmentEvent.STATIC_SAMPLE}
    offline_change = {e.segment_id: e.pose_change for e in offline.events if e.event == SegmentEvent.STATIC_SAMPLE}
    same = [k for k, v in live_change.items() if abs(offline_change.get(k, -1.0) - v) < 1e-3]
    assert max(live_change.values()) > 5.0 and len(same) >= 0.8 * len(live_change), (live_change, offline_change)
    for name in ("segmentation", "dg_classifier", "decision"):
        assert nodes.stop(name) == 0
    # Fusion fuses every glove frame from the first one it received (the frames a driver published before
    # discovery matched it with fusion never reach it: a loaded machine's discovery may outlast the start delay),
    # and segmentation processes each fused frame (best-effort QoS: a loaded machine may lose a few), giving no
    # more motion states than frames.
    assert nodes.stop("fusion") == 0
    first_glove = first_stamp(nodes.log("fusion"), "glove")
    assert first_glove is not None, nodes.log("fusion")[-2000:]
    after_first = int(np.sum(stream.glove_stamps + offset >= first_glove))
    n_fused = nodes.exit_counters("fusion")["fused"]
    assert 0.98 * after_first <= n_fused <= after_first, (n_fused, after_first, n_frames)
    counters = nodes.exit_counters("segmentation")
    assert 0.98 * n_fused <= counters["frames"] <= n_fused, (counters, n_fused)
    assert 0 < len(states) <= counters["frames"]
    assert "aborted" in nodes.log("segmentation")
