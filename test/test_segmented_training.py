"""Training on segmented streams: block ground truth, the new stream metrics, the sample builder, `train`."""
import dataclasses
import functools
import json

import numpy as np
import pytest

from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.data.synthetic_static import generate_static
from gesture_hri.data.uc2017 import DG_CLASS_NAMES, NON_GESTURE
from gesture_hri.online.decision import DecisionRule
from gesture_hri.online.dynamic_block import TRAINING_MIN_EXCURSION_CM, excursion_cm, training_excursion_cm
from gesture_hri.online.offline import fuse_stream
from gesture_hri.online.scoring import ScoredDecision, block_truth, score_stream
from gesture_hri.online.segmentation import Segmenter
from gesture_hri.recognition import segmented_samples as ss
from gesture_hri.recognition import training
from gesture_hri.stream.compose import DYNAMIC, IDLE, STATIC, TRANSITION, GestureEvent, compose

MS = 1_000_000

# A short stream (~25 s): static holds joined by transitions, dynamic gestures with rests, return motions.
TINY_SCENARIO = {
    "name": "tiny", "subjects": [201], "seed": 0,
    "transition": {"duration_s": [0.4, 0.8], "move_cm": [1.0, 5.0], "turn_deg": [0.0, 10.0], "home_pull": 0.5,
                   "rest_after_dynamic_s": [0.3, 0.6]},
    "sequence": [{"idle": 1.0},
                 {"repeat": 1, "shuffle": True,
                  "items": [{"static": f"SG{k}", "hold_s": 1.2} for k in (1, 5, 10, 19, 24)]
                  + [{"dynamic": f"DG{k}"} for k in range(1, 11)]},
                 {"idle": 1.0}],
}


@pytest.fixture(scope="module")
def tiny_data():
    static = generate_static(n_subjects=2, reps_per_class=4, seed=0)
    dynamic = generate_dynamic(n_subjects=2, reps_per_class=4, seed=0, static_set=static)
    return static, dynamic


def _truth_arrays():
    # frames 0-99 static SG1, 100-149 transition, 150-249 DG3 (index 1), 250-299 idle, 300-399 DG5 (index 2)
    n = 400
    phase, label, index = np.full(n, IDLE), np.full(n, "", dtype=object), np.full(n, -1)
    phase[:100], label[:100], index[:100] = STATIC, "SG1", 0
    phase[100:150] = TRANSITION
    phase[150:250], label[150:250], index[150:250] = DYNAMIC, "DG3", 1
    phase[300:400], label[300:400], index[300:400] = DYNAMIC, "DG5", 2
    return index, phase, label


def test_block_truth_labels_gestures_non_gestures_and_ambiguous_blocks():
    index, phase, label = _truth_arrays()
    assert block_truth(index, phase, label, slice(120, 260)) == "DG3"  # lead-in transition + the gesture
    assert block_truth(index, phase, label, slice(90, 160)) == NON_GESTURE  # transition, 10 % of DG3
    assert block_truth(index, phase, label, slice(250, 300)) == NON_GESTURE  # no dynamic frame at all
    assert block_truth(index, phase, label, slice(150, 180)) is None  # 30 % of DG3: a split gesture
    assert block_truth(index, phase, label, slice(150, 400)) is None  # two gestures merged
    assert block_truth(index, phase, label, slice(200, 390)) is None  # half of DG3 and 90 % of DG5


def test_stream_score_counts_dynamic_gestures_decided_and_transitions_accepted():
    events = [GestureEvent(0, "DG2", "dynamic", 100 * MS, 200 * MS, 1, 0, 101),
              GestureEvent(1, "DG4", "dynamic", 400 * MS, 500 * MS, 1, 0, 101),
              GestureEvent(2, "SG1", "static", 700 * MS, 800 * MS, 1, 0, 1)]
    stamps, phase = np.arange(900) * MS, np.full(900, IDLE)
    decisions = [ScoredDecision(210 * MS, "DG2", segment_id=1),
                 ScoredDecision(350 * MS, "DG7", segment_id=2),  # a return motion accepted as a gesture
                 ScoredDecision(450 * MS, "DG5", segment_id=3),  # DG4 decided wrongly
                 ScoredDecision(750 * MS, "SG1", segment_id=4)]  # the static sample after block 4
    blocks = [(1, "DG2"), (2, NON_GESTURE), (3, "DG4"), (4, NON_GESTURE), (5, None)]
    score = score_stream(decisions, events, stamps, phase, blocks=blocks)
    assert (score.dynamic_events, score.dynamic_correct) == (2, 1)
    assert (score.non_gesture_blocks, score.non_gesture_accepted) == (2, 1)
    merged = score.merge(score).summary()
    assert merged["dynamic_correct_fraction"] == 0.5 and merged["non_gesture_accepted_fraction"] == 0.5
    assert np.isnan(score_stream(decisions, events, stamps, phase).summary()["non_gesture_accepted_fraction"])


def test_decision_rule_never_accepts_the_non_gesture_class():
    names = DG_CLASS_NAMES + (NON_GESTURE,)
    ng = np.full(11, 0.001)
    ng[10] = 1 - ng[:10].sum()
    rule = DecisionRule()
    for k in range(60):
        assert rule.dynamic_scores(1, ng, names, k, k + 20, False) is None
    assert rule.dynamic_scores(1, ng, names, 99, 80, True) is None
    assert rule.needs_dwell(1)  # a rejected block: its end pose is no command unless held for the dwell
    dg = np.roll(ng, -8)  # DG3 at 0.99
    assert rule.dynamic_scores(2, dg, names, 100, 80, True).label == "DG3"


@pytest.fixture(scope="module")
def cut_tiny(tiny_data):
    static, dynamic = tiny_data
    spec = ss.training_scenarios(static.subjects, dynamic.subjects, 1, seed=0, scenario=TINY_SCENARIO)[0]
    stream = compose(spec, static_set=static, dynamic_set=dynamic)
    settings = ss.LiveSettings.shipped()
    names = DG_CLASS_NAMES + (NON_GESTURE,)
    blocks, statics = ss.cut_stream(stream, settings, static.class_names, names)
    return stream, settings, blocks, statics, names, static


def _overlap(a0, a1, b0, b1):
    return max(0, min(a1, b1) - max(a0, b0))


def test_cut_blocks_are_labelled_by_the_gesture_they_cover(cut_tiny):
    stream, settings, blocks, _, names, _ = cut_tiny
    period = 10 * MS
    dynamic = [e for e in stream.events if e.kind == "dynamic"]
    labels = [names[b.label - 1] for b in blocks if b.label is not None]
    assert labels.count(NON_GESTURE) >= 1 and sum(n != NON_GESTURE for n in labels) >= 8
    for b in blocks:
        if b.label is None:
            continue
        end = b.start_stamp_ns + b.length * period
        covered = {e.label: _overlap(b.start_stamp_ns, end, e.start_stamp, e.end_stamp)
                   / (e.end_stamp - e.start_stamp) for e in dynamic}
        name = names[b.label - 1]
        if name == NON_GESTURE:
            assert max(covered.values()) < 0.25
        else:
            assert covered[name] > 0.45


def test_cut_blocks_hold_the_frames_the_live_classifier_is_given(cut_tiny):
    stream, settings, blocks, _, _, _ = cut_tiny
    fused = fuse_stream(stream)
    index = {int(s): i for i, s in enumerate(fused.stamps_ns)}
    scored = [b for b in blocks if b.full is not None]
    assert scored and any(b.full is None for b in blocks)  # small transitions stay under min_excursion_cm
    for b in scored:
        first = index[b.start_stamp_ns]
        np.testing.assert_array_equal(b.online, fused.frames[first:first + len(b.online)])
        np.testing.assert_array_equal(b.full, b.online[:b.length])
        moved = np.linalg.norm(b.online[:, :3] - b.online[0, :3], axis=1).max()
        assert moved >= settings.min_excursion_cm
        assert len(b.online) > b.length  # stepped until DYNAMIC_END, after the closing still frames


def test_cut_static_samples_are_the_segmenters_and_carry_the_held_gesture(cut_tiny):
    stream, settings, _, statics, _, static = cut_tiny
    fused = fuse_stream(stream)
    seg = Segmenter(settings.segmentation)
    live = [e.frame for s, f in zip(fused.stamps_ns, fused.frames) for e in seg.process(int(s), f).events
            if e.frame is not None]
    assert len(live) == len(statics)
    for mine, theirs in zip(statics, live):
        np.testing.assert_array_equal(mine.frame, theirs)
    held = [e for e in stream.events if e.kind == "static"]
    labelled = [s for s in statics if s.label is not None]
    assert len(labelled) >= 3 and any(s.label is None for s in statics)  # end poses after DGs are left out
    for s in labelled:  # the glove of the held SG frame is the nearest to the sample's
        nearest = min(held, key=lambda e: np.linalg.norm(static.frames[e.sample, 6:] - s.frame[6:]))
        assert static.class_names[s.label - 1] == nearest.label


def test_segmented_samples_are_deterministic_and_counted(tiny_data):
    static, dynamic = tiny_data
    a = ss.segmented_samples(static, dynamic, n_streams=2, scenario=TINY_SCENARIO)
    b = ss.segmented_samples(static, dynamic, n_streams=2, scenario=TINY_SCENARIO, n_jobs=1)
    c = a.counts()
    assert c["ng_blocks"] >= 1 and c["dg_blocks"] >= 10 and c["static_samples"] == len(a.static_labels)
    assert len(a.online) == len(a.full) == len(a.dynamic_labels) == c["ng_blocks"] + c["dg_blocks"]
    assert [s["seed"] for s in a.streams] == [ss.STREAM_SEED_BASE, ss.STREAM_SEED_BASE + 1]
    assert [s["transition_move_cm"] for s in a.streams] == [[1.0, 5.0], [3.0, 15.0]]
    np.testing.assert_array_equal(a.dynamic_labels, b.dynamic_labels)
    np.testing.assert_array_equal(a.static_frames, b.static_frames)
    assert all(np.array_equal(x, y) for x, y in zip(a.online, b.online))


def test_blocks_too_small_to_train_on_are_left_out_and_counted(tiny_data):
    static, dynamic = tiny_data
    settings = dataclasses.replace(ss.LiveSettings.shipped(), min_excursion_cm=0.0)  # the classifier scores every block
    out = ss.segmented_samples(static, dynamic, n_streams=2, scenario=TINY_SCENARIO, settings=settings)
    assert out.unscored_blocks == 0 and out.small_blocks >= 1 and out.counts()["small_blocks"] == out.small_blocks
    assert out.online and all(excursion_cm(b) >= TRAINING_MIN_EXCURSION_CM for b in out.online)
    shipped = ss.segmented_samples(static, dynamic, n_streams=2, scenario=TINY_SCENARIO)
    assert len(shipped.online) == len(out.online)  # the same training blocks, whatever the live classifier scores
    assert shipped.small_blocks + shipped.unscored_blocks == out.small_blocks


def test_training_blocks_move_at_least_what_the_classifier_scores():
    assert training_excursion_cm(0.0) == TRAINING_MIN_EXCURSION_CM
    assert training_excursion_cm(TRAINING_MIN_EXCURSION_CM + 4.0) == TRAINING_MIN_EXCURSION_CM + 4.0


def _tiny_model(role, seed=0, online="lstm"):
    from gesture_hri.recognition.full_models import FullGestureClassifier
    from gesture_hri.recognition.online_sequence import SequenceNetClassifier
    from gesture_hri.recognition.static_models import StaticGestureClassifier
    if role == "sg":
        return StaticGestureClassifier("rf", seed)
    if role == "dg_full":
        return FullGestureClassifier("ci", "lda", seed=seed)
    return SequenceNetClassifier("lstm", dense=8, hidden=8, epochs=1, seed=seed)


@pytest.fixture(scope="module")
def trained(tiny_data, tmp_path_factory):
    static, dynamic = tiny_data
    mp = pytest.MonkeyPatch()
    mp.setattr(training, "make_deployable", _tiny_model)
    mp.setattr(training, "static_data", lambda data_dir, seed, log: static)
    mp.setattr(training, "locate_data_dir", lambda data_dir: None)
    mp.setattr(training, "synthetic_dynamic_training_set", lambda seed, static_set: dynamic)
    mp.setattr(training, "segmented_samples", functools.partial(ss.segmented_samples, scenario=TINY_SCENARIO))
    out = {}
    try:
        for name, segmented in (("plain", False), ("segmented", True)):
            out[name] = tmp_path_factory.mktemp(name)
            training.train_deployable(None, out[name], progress=False, log=lambda msg: None, segmented=segmented,
                                      segmented_streams=2)
    finally:
        mp.undo()
    return out


def _meta(models, role):
    return json.loads((models / role / "model.json").read_text())


def test_train_gives_the_dynamic_models_a_non_gesture_class(trained):
    from gesture_hri.recognition.deployed import load_deployed
    for role in ("dg_online", "dg_full"):
        meta = _meta(trained["segmented"], role)
        assert meta["class_names"] == list(DG_CLASS_NAMES) + [NON_GESTURE] and len(meta["classes"]) == 11
        info = meta["segmented_streams"]
        assert info["ng_blocks"] >= 1 and info["streams"][0]["seed"] == ss.STREAM_SEED_BASE
    assert _meta(trained["segmented"], "sg")["segmented_streams"]["static_samples"] >= 3
    models = load_deployed(trained["segmented"])
    assert models.dynamic_class_names[-1] == NON_GESTURE
    assert models.classify_full(np.zeros((50, 28))).shape == (11,)


def test_train_without_segmented_streams_keeps_the_old_class_set(trained):
    for role in ("dg_online", "dg_full"):
        meta = _meta(trained["plain"], role)
        assert meta["class_names"] == list(DG_CLASS_NAMES) and meta["segmented_streams"] is None


def test_train_cli_has_the_no_segmented_option():
    from gesture_hri.cli.main import build_parser
    args = build_parser().parse_args(["train", "--no-segmented", "--segmented-streams", "3"])
    assert args.no_segmented and args.segmented_streams == 3
    with pytest.raises(SystemExit):
        build_parser().parse_args(["train", "--segmented-streams", "0"])
