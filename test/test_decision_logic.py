"""Decision rule, dynamic-block classification from the block's first frame, stream scoring."""
import numpy as np
import pytest

from gesture_hri.online.decision import DYNAMIC, STATIC, DecisionParams, DecisionRule, MotionGate
from gesture_hri.online.dynamic_block import DynamicBlockClassifier
from gesture_hri.online.scoring import ScoredDecision, score_stream, stratified_interval
from gesture_hri.recognition.score_blend import geometric_blend
from gesture_hri.stream.compose import DYNAMIC as PH_DYNAMIC, IDLE, STATIC as PH_STATIC, TRANSITION, GestureEvent

SG = ["SG1", "SG2", "SG3"]
DG = ["DG1", "DG2"]
MS = 10_000_000


def test_static_decision_needs_threshold_and_static_motion_once_per_segment():
    rule = DecisionRule(DecisionParams(tau_static=0.7))
    assert rule.static_scores(1, [0.2, 0.6, 0.2], SG, 5, motion_static=True) is None  # below tau
    assert rule.static_scores(2, [0.1, 0.8, 0.1], SG, 6, motion_static=False) is None  # moving
    d = rule.static_scores(2, [0.1, 0.8, 0.1], SG, 7, motion_static=True)
    assert (d.kind, d.label, d.segment_id, d.stamp_ns, d.early) == (STATIC, "SG2", 2, 7, False)
    assert rule.static_scores(2, [0.9, 0.05, 0.05], SG, 8, motion_static=True) is None  # one per segment
    rule.params = DecisionParams(tau_static=0.95)  # thresholds change at run time
    assert rule.static_scores(3, [0.1, 0.9, 0.0], SG, 9, motion_static=True) is None


def test_early_commit_after_k_consecutive_confident_frames():
    rule = DecisionRule(DecisionParams(tau_early=0.9, early_frames=3, min_early_frames=4))
    seq = [([0.95, 0.05], 1), ([0.95, 0.05], 2), ([0.05, 0.95], 3),  # class change breaks the streak
           ([0.05, 0.95], 4), ([0.5, 0.5], 5),  # below tau breaks it
           ([0.02, 0.98], 6), ([0.02, 0.98], 7), ([0.03, 0.97], 8)]
    out = [rule.dynamic_scores(1, p, DG, 100 + n, n, final=False, motion_dynamic=True) for p, n in seq]
    assert all(d is None for d in out[:-1])
    d = out[-1]
    assert (d.kind, d.label, d.early, d.elapsed_frames, d.stamp_ns) == (DYNAMIC, "DG2", True, 8, 108)
    assert rule.dynamic_scores(1, [0.0, 1.0], DG, 200, 60, final=True) is None  # already decided


def test_early_commit_waits_for_min_frames_and_dynamic_motion():
    rule = DecisionRule(DecisionParams(tau_early=0.9, early_frames=2, min_early_frames=5))
    assert all(rule.dynamic_scores(1, [1.0, 0.0], DG, n, n, False, True) is None for n in range(1, 5))
    assert rule.dynamic_scores(1, [1.0, 0.0], DG, 5, 5, False, True).early
    assert all(rule.dynamic_scores(2, [1.0, 0.0], DG, n, n, False, motion_dynamic=False) is None
               for n in range(1, 20))


def test_final_decision_uses_tau_dynamic_and_abort_blocks_everything():
    rule = DecisionRule(DecisionParams(tau_dynamic=0.8, early_commit=False))
    assert rule.dynamic_scores(1, [1.0, 0.0], DG, 1, 30, False, True) is None  # early commits off
    assert rule.dynamic_scores(1, [0.7, 0.3], DG, 2, 90, final=True) is None  # < tau_dynamic
    d = rule.dynamic_scores(2, [0.1, 0.9], DG, 3, 70, final=True)
    assert d.label == "DG2" and not d.early and d.elapsed_frames == 70
    rule.abort(3)
    assert rule.dynamic_scores(3, [1.0, 0.0], DG, 4, 70, final=True) is None


def test_decision_parameters_are_validated():
    with pytest.raises(ValueError, match="tau_static"):
        DecisionParams(tau_static=1.5)
    with pytest.raises(ValueError, match="early_frames"):
        DecisionParams(early_frames=0)


class FakeModels:
    """Counts calls; the online score of class 0 is the number of frames seen / 100."""

    def __init__(self):
        self.steps, self.full = [], []

    def dynamic_start(self):
        return {"n": 0}

    def dynamic_step(self, state, frame):
        assert np.all(np.isfinite(frame))
        state["n"] += 1
        self.steps.append(frame[6])
        p = min(state["n"] / 100, 1.0)
        return np.array([p, 1 - p])

    def classify_full(self, sample, lead_crops=(0,)):
        self.full.append(np.asarray(sample))
        return np.array([0.9, 0.1])


def frame(i, x_cm=0.0):
    f = np.zeros(28)
    f[0], f[6] = x_cm, i
    return f


def test_block_is_stepped_from_its_first_frame_then_once_per_frame():
    models = FakeModels()
    dg = DynamicBlockClassifier(models, buffer_frames=32, min_excursion_cm=0.0, online_weight=0.0)
    for i in range(20):  # block starts at frame 10, detected at frame 19
        assert dg.add_frame(i * MS, frame(i)) is None
    scores = dg.start(1, 10 * MS)
    assert models.steps == list(range(10, 20)) and scores.elapsed_frames == 10 and scores.stamp_ns == 19 * MS
    for i in range(20, 40):
        s = dg.add_frame(i * MS, frame(i))
        assert s.elapsed_frames == i - 9 and not s.final
    assert len(models.steps) == 30  # one step per frame
    final = dg.end(1, length=25)
    assert final.final and final.elapsed_frames == 25
    np.testing.assert_array_equal(models.full[0][:, 6], np.arange(10, 35))
    assert dg.add_frame(40 * MS, frame(40)) is None and len(models.steps) == 30  # block closed


def test_nan_frames_are_never_classified_and_abort_drops_the_block():
    models = FakeModels()
    dg = DynamicBlockClassifier(models, min_excursion_cm=0.0)
    dg.start(1, 0)
    dg.add_frame(0, frame(0))
    bad = frame(1)
    bad[:6] = np.nan
    assert dg.add_frame(MS, bad) is None and dg.counters["invalid_frames"] == 1
    dg.abort(1)
    assert dg.end(1, 5) is None and models.full == []


def test_final_scores_fuse_the_full_model_with_the_online_scores_after_the_blocks_last_frame():
    models = FakeModels()  # online score of class 0 after n frames: n / 100; full model: [0.9, 0.1]
    dg = DynamicBlockClassifier(models, min_excursion_cm=0.0, online_weight=0.75)
    dg.start(1, 0)
    for i in range(40):
        dg.add_frame(i * MS, frame(i))
    final = dg.end(1, length=10)  # the online scores after frame 10 of the block, not after the last one stepped
    expected = np.array([0.9, 0.1]) ** 0.25 * np.array([0.1, 0.9]) ** 0.75
    np.testing.assert_allclose(final.proba, expected / expected.sum())
    assert final.proba.argmax() == 1  # the fused scores can overturn the full model
    alone = DynamicBlockClassifier(FakeModels(), min_excursion_cm=0.0, online_weight=0.0)
    alone.start(1, 0)
    for i in range(40):
        alone.add_frame(i * MS, frame(i))
    np.testing.assert_allclose(alone.end(1, length=25).proba, [0.9, 0.1])
    with pytest.raises(ValueError, match="online_weight"):
        DynamicBlockClassifier(models, online_weight=1.5)


def test_a_block_classified_at_its_pause_ends_with_the_same_scores_without_classifying_again():
    def stepped(models):
        dg = DynamicBlockClassifier(models, min_excursion_cm=0.0, online_weight=0.5)
        dg.start(1, 0)
        for i in range(40):
            dg.add_frame(i * MS, frame(i))
        return dg

    reference = stepped(FakeModels()).end(1, length=30)
    models = FakeModels()
    dg = stepped(models)
    first = dg.pause(1, 25)  # the hand paused, then moved on: another pause, and the end matches the second one
    second = dg.pause(1, 30)
    assert len(models.full) == 2
    assert (first.elapsed_frames, first.stamp_ns, first.pause, first.final) == (25, 24 * MS, True, False)
    assert (second.elapsed_frames, second.pause, second.final) == (30, True, False)
    final = dg.end(1, length=30)
    assert len(models.full) == 2 and dg.counters["classified_ahead"] == 2 and dg.counters["ahead_used"] == 1
    assert (final.segment_id, final.stamp_ns, final.elapsed_frames, final.final) == \
        (reference.segment_id, reference.stamp_ns, reference.elapsed_frames, reference.final) == (1, 29 * MS, 30, True)
    np.testing.assert_array_equal(final.proba, reference.proba)
    np.testing.assert_array_equal(second.proba, reference.proba)  # what the decision may take at the pause
    assert not final.pause
    other = stepped(FakeModels())
    other.pause(1, 25)
    assert other.end(1, length=30).elapsed_frames == 30 and len(other.models.full) == 2  # no match: classified
    late = stepped(FakeModels())
    assert late.pause(1, 60) is None  # more frames than it has (they have not arrived): nothing ahead
    assert late.models.full == [] and late.end(1, length=40).elapsed_frames == 40
    small = DynamicBlockClassifier(FakeModels(), min_excursion_cm=5.0)
    small.start(1, 0)
    for i in range(10):
        small.add_frame(i * MS, frame(i))  # it never moves
    assert small.pause(1, 8) is None
    assert small.models.full == [] and small.end(1, 8) is None


def test_final_scores_are_a_normalised_weighted_geometric_mean():
    full, online = np.array([0.7, 0.2, 0.1]), np.array([0.1, 0.0, 0.9])  # a zero is floored, not -inf
    fused = geometric_blend(full, online, 0.25)
    expected = full ** 0.75 * np.array([0.1, 1e-6, 0.9]) ** 0.25
    np.testing.assert_allclose(fused, expected / expected.sum())
    np.testing.assert_allclose(geometric_blend(full, online, 0.0), full)
    np.testing.assert_allclose(geometric_blend(full, online, 1.0), [0.1, 1e-6, 0.9], rtol=1e-5)


def test_short_range_blocks_are_not_scored():
    models = FakeModels()
    dg = DynamicBlockClassifier(models, min_excursion_cm=8.0)
    dg.start(1, 0)
    out = [dg.add_frame(i * MS, frame(i, x_cm=0.5 * i)) for i in range(30)]
    assert all(s is None for s in out[:16]) and all(s is not None for s in out[16:])  # 8 cm at frame 16
    dg.start(2, 30 * MS)
    assert all(dg.add_frame(i * MS, frame(i, x_cm=2.0)) is None for i in range(30, 60))
    assert dg.end(2, 30) is None and dg.counters["below_excursion"] == 1


def _events():
    return [GestureEvent(0, "SG1", "static", 100 * MS, 200 * MS, 3, 0, 3),
            GestureEvent(1, "DG2", "dynamic", 300 * MS, 400 * MS, 3, 0, 101),
            GestureEvent(2, "SG2", "static", 500 * MS, 600 * MS, 3, 0, 3)]


def _truth():
    stamps = np.arange(700) * MS
    phase = np.full(700, IDLE)
    phase[100:201] = PH_STATIC
    phase[300:401] = PH_DYNAMIC
    phase[500:601] = PH_STATIC
    phase[250:300] = TRANSITION
    return stamps, phase


def test_stream_scoring_matches_decisions_gesture_by_gesture():
    decisions = [ScoredDecision(150 * MS, "SG1", latency_s=0.004),
                 ScoredDecision(160 * MS, "SG1"),  # duplicate: false positive
                 ScoredDecision(350 * MS, "DG2", early=True, latency_s=0.006),
                 ScoredDecision(450 * MS, "SG3"),  # idle, beyond the tolerance: false activation
                 ScoredDecision(550 * MS, "SG3")]  # wrong class: confusion, SG2 missed
    score = score_stream(decisions, _events(), *_truth(), tolerance_s=0.3)
    assert (score.true_positives, score.decisions, score.events) == (2, 5, 3)
    assert score.precision == pytest.approx(0.4) and score.recall == pytest.approx(2 / 3)
    assert score.f1 == pytest.approx(2 * 0.4 * (2 / 3) / (0.4 + 2 / 3))
    assert score.false_activations == 1
    assert score.idle_transition_s == pytest.approx(3.97, abs=0.02)
    assert score.confusion[("SG2", "SG3")] == 1 and ("SG2", "none") not in score.confusion  # decided, wrongly
    unanswered = score_stream(decisions[:4], _events(), *_truth(), tolerance_s=0.3)
    assert unanswered.confusion[("SG2", "none")] == 1  # no decision in its span
    assert score.earliness == [pytest.approx(0.5)] and score.early_correct == score.early_commits == 1
    summary = score.summary()
    assert summary["latency_ms_p50"] == pytest.approx(5.0)


def test_a_static_gesture_held_from_the_stream_start_counts_only_when_decided():
    """Nothing but idle frames before SG1: no movement into it, so the segmentation cannot take it; with no
    decision in its span it is left out of the events; decided (right or wrong), it counts like any other."""
    later = [ScoredDecision(350 * MS, "DG2"), ScoredDecision(550 * MS, "SG2")]
    missed = score_stream(later, _events(), *_truth(), tolerance_s=0.3)
    assert (missed.events, missed.true_positives, missed.held_from_start) == (2, 2, 1)
    assert missed.recall == 1.0 and ("SG1", "none") not in missed.confusion
    decided = score_stream([ScoredDecision(150 * MS, "SG1"), *later], _events(), *_truth(), tolerance_s=0.3)
    assert (decided.events, decided.true_positives, decided.held_from_start) == (3, 3, 0)
    wrong = score_stream([ScoredDecision(150 * MS, "SG3"), *later], _events(), *_truth(), tolerance_s=0.3)
    assert (wrong.events, wrong.true_positives, wrong.held_from_start) == (3, 2, 0)  # a confusion counts
    assert wrong.confusion[("SG1", "SG3")] == 1
    stamps, phase = _truth()
    phase[50:100] = TRANSITION  # a movement into SG1: it must be decided like the rest
    moved_in = score_stream(later, _events(), stamps, phase, tolerance_s=0.3)
    assert (moved_in.events, moved_in.held_from_start) == (3, 0) and moved_in.confusion[("SG1", "none")] == 1
    assert missed.merge(moved_in).held_from_start == 1


def test_decision_after_gesture_end_within_tolerance_counts():
    late = ScoredDecision(430 * MS, "DG2")  # 0.3 s after the end: the segmentation's lag
    score = score_stream([late], _events(), *_truth(), tolerance_s=0.5)
    assert score.true_positives == 1 and score.after_end_s == [pytest.approx(0.3)]
    assert score_stream([late], _events(), *_truth(), tolerance_s=0.2).false_activations == 1


def test_stratified_interval_resamples_each_group_on_its_own_and_is_seeded():
    """The pooled statistic's bootstrap interval: each group keeps its size in every resample, a group of one
    item is fixed (none to resample: nan), identical items give a point, and the same seed gives the same
    interval."""
    def pooled_fraction(items):  # items: (correct, events) per stream, pooled as the bench pools streams
        return sum(c for c, _ in items) / sum(n for _, n in items)

    groups = [[(9, 10), (10, 10), (8, 10)], [(5, 10), (7, 10)]]
    low, high = stratified_interval(groups, pooled_fraction)
    assert low < pooled_fraction([x for g in groups for x in g]) < high
    assert 34 / 50 <= low and high <= 44 / 50  # sizes kept: all (8, 10) + all (5, 10) .. all (10, 10) + all (7, 10)
    assert stratified_interval(groups, pooled_fraction) == (low, high)
    narrow = stratified_interval(groups, pooled_fraction, confidence=0.5)
    assert low <= narrow[0] <= narrow[1] <= high
    marker = (7, 7)  # the one item of the second group: in every resample exactly once

    def counting(items):
        assert len(items) == 4 and items.count(marker) == 1
        return pooled_fraction(items)

    stratified_interval([[(1, 1), (0, 1), (1, 1)], [marker]], counting, n_resamples=50)
    assert np.isnan(stratified_interval([[(3, 4)], [(1, 4)]], pooled_fraction)).all()  # nothing to resample
    assert stratified_interval([[(3, 4), (3, 4)], [(3, 4)]], pooled_fraction) == (0.75, 0.75)
    for bad in ([], [[(1, 1)], []]):
        with pytest.raises(ValueError, match="at least one item"):
            stratified_interval(bad, pooled_fraction)
    with pytest.raises(ValueError, match="confidence"):
        stratified_interval(groups, pooled_fraction, confidence=1.0)


def test_late_dynamic_decision_inside_the_next_static_hold_goes_to_the_dynamic_gesture():
    events = _events()
    events[2] = GestureEvent(2, "SG2", "static", 410 * MS, 600 * MS, 3, 0, 3)  # hold right after DG2
    score = score_stream([ScoredDecision(450 * MS, "DG2"), ScoredDecision(460 * MS, "SG2")], events, *_truth())
    assert score.true_positives == 2 and score.false_activations == 0


def _calibration_record():
    """Two SGs (correct at 0.6), an idle static sample (0.5), two DGs: DG1's block first holds a wrong
    confident class (DG2 at 0.92) before the right one (0.995); block-end scores are weak (0.5)."""
    from gesture_hri.online.decision import ScoreInput
    from gesture_hri.online.decision_calibration import ScoreRecord

    events = [GestureEvent(0, "SG1", "static", 100 * MS, 200 * MS, 3, 0, 3),
              GestureEvent(1, "DG1", "dynamic", 300 * MS, 500 * MS, 3, 0, 101),
              GestureEvent(2, "DG2", "dynamic", 700 * MS, 900 * MS, 3, 0, 101),
              GestureEvent(3, "SG2", "static", 1100 * MS, 1200 * MS, 3, 0, 3)]
    phase = np.full(1600, IDLE)
    for e in events:
        phase[e.start_stamp // MS:e.end_stamp // MS + 1] = PH_STATIC if e.kind == "static" else PH_DYNAMIC
    scores = [ScoreInput(STATIC, 1, np.array([0.6, 0.4]), ("SG1", "SG2"), 110 * MS, 1, False, True)]
    for seg, start, right in ((2, 300, 0), (3, 700, 1)):
        for e in range(1, 151):
            p = np.full(2, 0.5)
            if right == 0 and 10 <= e <= 30:
                p = np.array([0.08, 0.92])
            elif e >= 40:
                p = np.eye(2)[right] * 0.99 + 0.005
            scores.append(ScoreInput(DYNAMIC, seg, p, ("DG1", "DG2"), (start + e) * MS, e, False, True))
        scores.append(ScoreInput(DYNAMIC, seg, np.array([0.5, 0.5]) + 0.01 * (np.eye(2)[right] - 0.5), ("DG1", "DG2"),
                                 (start + 200) * MS, 200, True, True))
    scores += [ScoreInput(STATIC, 4, np.array([0.4, 0.6]), ("SG1", "SG2"), 1110 * MS, 1, False, True),
               ScoreInput(STATIC, 5, np.array([0.5, 0.5]), ("SG1", "SG2"), 1500 * MS, 1, False, True)]  # idle
    return ScoreRecord(scores, events, np.arange(1600) * MS, phase)


def test_decision_calibration_maximises_f1_under_the_early_precision_constraint():
    from gesture_hri.online.decision_calibration import fit_decision_params, replay_decisions

    record = _calibration_record()
    fit = fit_decision_params([record], min_early_precision=0.95)
    p = fit.params
    assert 0.5 < p.tau_static <= 0.6  # accepts both SGs, rejects the idle sample
    assert p.early_commit and (p.tau_early > 0.92 or p.min_early_frames > 30)  # the wrong streak is skipped
    assert fit.early_precision == 1.0
    assert fit.f1 == pytest.approx(1.0) and fit.early_commits == 2
    labels = [(d.label, d.early) for d in replay_decisions(record, p)]
    assert labels == [("SG1", False), ("DG1", True), ("DG2", True), ("SG2", False)]
    # Without a usable early rule (wrong streak everywhere above tau_early) the fit turns early commits off.
    low = fit_decision_params([record], min_early_precision=0.95,
                              dynamic_grid={"tau_dynamic": (0.3, 0.9), "tau_early": (0.9,), "early_frames": (5,),
                                            "min_early_frames": (10,)})
    assert not low.params.early_commit and low.params.tau_dynamic == 0.3 and low.f1 == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no calibration streams"):
        fit_decision_params([])


def _pause_record(pause_scores, final_ms):
    """One DG1 (300-500 ms): weak online scores, the block's classification at a pause at 520 ms, its final at
    ``final_ms`` (after 1.5 s: the block ran on into the next movement, too late to count)."""
    from gesture_hri.online.decision import ScoreInput
    from gesture_hri.online.decision_calibration import ScoreRecord

    events = [GestureEvent(0, "DG1", "dynamic", 300 * MS, 500 * MS, 3, 0, 101)]
    phase = np.full(2500, IDLE)
    phase[300:501] = PH_DYNAMIC
    names = ("DG1", "DG2")
    scores = [ScoreInput(DYNAMIC, 1, np.array([0.5, 0.5]), names, (300 + e) * MS, e, False, True)
              for e in range(1, 200)]
    scores.append(ScoreInput(DYNAMIC, 1, np.array(pause_scores), names, 520 * MS, 200, False, True, pause=True))
    scores.append(ScoreInput(DYNAMIC, 1, np.array([0.9, 0.1]), names, final_ms * MS, 400, True, True))
    return ScoreRecord(scores, events, np.arange(2500) * MS, phase)


def test_decision_calibration_takes_decisions_at_a_pause_where_they_count_and_tau_pause_above_wrong_ones():
    from gesture_hri.online.decision_calibration import fit_decision_params

    small = {"tau_dynamic": (0.6,), "tau_early": (0.99,), "early_frames": (5,), "min_early_frames": (10,)}
    late = fit_decision_params([_pause_record([0.95, 0.05], final_ms=2000)], dynamic_grid=small)
    assert late.params.pause_commit and late.params.tau_pause == 0.9 and late.f1 == pytest.approx(1.0)
    off = fit_decision_params([_pause_record([0.95, 0.05], final_ms=2000)], dynamic_grid=small,
                              pause_grid=(("pause_commit", (False,)), ("tau_pause", (0.9,))))
    assert off.f1 == 0.0  # without it the block's final comes too late
    # A confidently wrong classification at a pause inside the gesture (0.85) and a right final in time: the
    # fit keeps pause decisions with a tau_pause above the wrong score.
    wrong = fit_decision_params([_pause_record([0.15, 0.85], final_ms=600)], dynamic_grid=small,
                                pause_grid=(("pause_commit", (True, False)), ("tau_pause", (0.8, 0.9))))
    assert wrong.params.pause_commit and wrong.params.tau_pause == 0.9 and wrong.f1 == pytest.approx(1.0)


def test_decision_calibration_weighs_ng_down_only_where_that_gains():
    from gesture_hri.online.decision import ScoreInput
    from gesture_hri.online.decision_calibration import ScoreRecord, fit_decision_params

    events = [GestureEvent(0, "DG1", "dynamic", 300 * MS, 500 * MS, 3, 0, 101)]
    phase = np.full(2500, IDLE)
    phase[300:501] = PH_DYNAMIC
    names = ("DG1", "DG2", "NG")

    def record(final_scores, transition_scores):
        scores = [ScoreInput(DYNAMIC, 1, np.array(final_scores), names, 520 * MS, 200, True, True),
                  # a transition block in the idle after it
                  ScoreInput(DYNAMIC, 2, np.array(transition_scores), names, 1500 * MS, 100, True, True)]
        return ScoreRecord(scores, events, np.arange(2500) * MS, phase)

    small = {"tau_dynamic": (0.5,), "tau_early": (0.99,), "early_frames": (5,), "min_early_frames": (10,)}
    # the gesture's final names NG first (0.6 over DG1 0.35), the transition's NG 0.99: a weight below 1 takes the
    # gesture, and the transition stays out at every weight of the grid
    fit = fit_decision_params([record([0.35, 0.05, 0.6], [0.01, 0.0, 0.99])], dynamic_grid=small)
    assert fit.params.non_gesture_weight < 1.0 and fit.f1 == pytest.approx(1.0)
    # a gesture the model gets right: the model's own scores stay (ties keep weight 1)
    plain = fit_decision_params([record([0.9, 0.05, 0.05], [0.01, 0.0, 0.99])], dynamic_grid=small)
    assert plain.params.non_gesture_weight == 1.0 and plain.f1 == pytest.approx(1.0)
    # a transition whose NG is weak: weighting it down would take it for a gesture, so the fit does not
    keep = fit_decision_params([record([0.9, 0.05, 0.05], [0.45, 0.0, 0.55])], dynamic_grid=small)
    assert keep.params.non_gesture_weight == 1.0 and keep.f1 == pytest.approx(1.0)


def test_motion_gate_follows_segment_events_whatever_order_the_scores_arrive_in():
    gate = MotionGate()
    assert gate.static_ok(0) and gate.dynamic_ok(1)
    assert not gate.event(True, 1)  # block 1 starts
    assert gate.dynamic_ok(1) and gate.static_ok(1)  # a sample of segment 1 only exists once block 1 ended
    gate.event(False, 1)  # block 1 ends
    assert not gate.dynamic_ok(1) and gate.static_ok(1)  # late online scores of block 1 no longer count
    gate.event(True, 2)  # the hand moves again before the sample of segment 1 was judged
    assert not gate.static_ok(1) and gate.static_ok(2) and gate.dynamic_ok(2)


def test_motion_gate_starts_over_when_the_segmentation_restarts():
    gate = MotionGate()
    for k in (1, 2, 3):
        gate.event(True, k)
        gate.event(False, k)
    assert gate.event(True, 1)  # ids restarted
    assert gate.dynamic_ok(1) and gate.static_ok(1)
    rule = DecisionRule(DecisionParams(tau_static=0.5))
    assert rule.static_scores(1, [0.9, 0.1], ["A", "B"], 1, True) is not None
    rule.reset()
    assert rule.static_scores(1, [0.9, 0.1], ["A", "B"], 2, True) is not None


def test_the_pose_a_classified_dynamic_block_ends_in_must_be_held_to_count():
    rule = DecisionRule(DecisionParams(tau_static=0.5, tau_dynamic=0.5, end_pose_dwell_s=0.8))
    assert rule.dynamic_scores(1, [0.9, 0.1], DG, 10, 80, final=True).label == "DG1"
    assert rule.dynamic_settled(1) and rule.needs_dwell(1)
    assert rule.static_scores(1, [0.9, 0.05, 0.05], SG, 11, True, held_s=0.5) is None  # perhaps its end pose
    assert rule.static_scores(1, [0.9, 0.05, 0.05], SG, 12, True, held_s=0.8).label == "SG1"  # held: a gesture
    assert not rule.needs_dwell(2)
    assert rule.static_scores(2, [0.9, 0.05, 0.05], SG, 13, True, held_s=0.0).label == "SG1"
    assert rule.dynamic_scores(3, [0.4, 0.6], ["DG1", "NG"], 13, 80, final=True) is None  # NG: rejected
    assert rule.needs_dwell(3)  # its end pose too must be held to count
    assert rule.dynamic_scores(5, [0.3, 0.7], DG, 13, 80, final=True).label == "DG2"
    assert rule.dynamic_scores(6, [0.45], ["DG1"], 13, 80, final=True) is None and rule.needs_dwell(6)  # < tau
    rule.block_unscored(4)
    assert rule.dynamic_settled(4) and not rule.dynamic_settled(7) and not rule.needs_dwell(4)
    assert rule.static_scores(4, [0.9, 0.05, 0.05], SG, 14, True, held_s=0.0).label == "SG1"
    # the pose an accepted gesture ended in (its pose_change known, below new_pose_change) is never a command
    assert not rule.end_pose_only(5)  # no static sample seen yet
    rule.static_sample(5, 3.0)
    assert rule.end_pose_only(5) and rule.static_scores(5, [0.9, 0.05, 0.05], SG, 15, True, held_s=9.0) is None
    rule.static_sample(6, 3.0)
    assert not rule.end_pose_only(6)  # a rejected block: its end pose counts once held
    at_once = DecisionRule(DecisionParams(tau_static=0.5, tau_dynamic=0.5, end_pose_dwell_s=0.0))
    at_once.dynamic_scores(1, [0.9, 0.1], DG, 10, 80, final=True)
    assert not at_once.needs_dwell(1)
    with pytest.raises(ValueError, match="end_pose_dwell_s"):
        DecisionParams(end_pose_dwell_s=-1.0)


def test_a_block_shorter_than_min_final_frames_is_a_rejected_return():
    rule = DecisionRule(DecisionParams(tau_dynamic=0.5, tau_pause=0.8, min_final_frames=70, end_pose_dwell_s=1.0))
    assert rule.dynamic_scores(1, [0.95, 0.05], DG, 10, 69, final=False, pause=True) is None  # not at the pause
    assert rule.dynamic_scores(1, [0.95, 0.05], DG, 11, 69, final=True) is None  # nor at its end: rejected
    assert rule.dynamic_settled(1) and rule.needs_dwell(1)  # and the pose after it waits out the dwell
    assert rule.static_scores(1, [0.9, 0.1], ["SG1", "SG2"], 12, True, held_s=0.5) is None
    assert rule.static_scores(1, [0.9, 0.1], ["SG1", "SG2"], 13, True, held_s=1.0).label == "SG1"
    assert rule.dynamic_scores(2, [0.95, 0.05], DG, 20, 70, final=False, pause=True).label == "DG1"
    assert rule.dynamic_scores(3, [0.95, 0.05], DG, 30, 70, final=True).label == "DG1"
    early = DecisionRule(DecisionParams(tau_early=0.9, early_frames=2, min_early_frames=1, min_final_frames=70))
    assert [early.dynamic_scores(4, [0.95, 0.05], DG, n, n, False) for n in (1, 2)][-1].early  # early: unchanged
    off = DecisionRule(DecisionParams(tau_dynamic=0.5, min_final_frames=0))
    assert off.dynamic_scores(5, [0.95, 0.05], DG, 40, 5, final=True).label == "DG1"
    assert DecisionParams().min_final_frames == 70
    with pytest.raises(ValueError, match="min_final_frames"):
        DecisionParams(min_final_frames=-1)


def test_non_gesture_class_is_never_accepted_early_or_final():
    names = ["DG1", "DG2", "NG"]
    rule = DecisionRule(DecisionParams(tau_dynamic=0.5, tau_early=0.9, early_frames=2, min_early_frames=1))
    assert all(rule.dynamic_scores(1, [0.0, 0.02, 0.98], names, n, n, False, True) is None for n in range(1, 30))
    assert rule.dynamic_scores(1, [0.0, 0.02, 0.98], names, 30, 90, final=True) is None
    assert rule.dynamic_settled(1) and rule.needs_dwell(1)
    assert rule.dynamic_scores(2, [0.6, 0.0, 0.4], names, 1, 80, final=True).label == "DG1"


def test_non_gesture_weight_weighs_ng_in_full_gesture_scores_only():
    from gesture_hri.online.decision import weigh_non_gesture

    names = ["DG1", "DG2", "NG"]
    np.testing.assert_allclose(weigh_non_gesture([0.2, 0.2, 0.6], names, 0.5), [2 / 7, 2 / 7, 3 / 7])
    same = np.array([0.2, 0.2, 0.6])
    assert weigh_non_gesture(same, names, 1.0) is same and weigh_non_gesture(same, ["DG1", "DG2", "DG3"], 0.5) is same
    # NG 0.6 over DG1 0.35: a rejected block with the model's scores, DG1 with NG weighted 0.3 (0.35 / 0.58)
    scores = [0.35, 0.05, 0.6]
    assert DecisionRule(DecisionParams(tau_dynamic=0.5)).dynamic_scores(1, scores, names, 1, 80, final=True) is None
    weighted = DecisionRule(DecisionParams(tau_dynamic=0.5, non_gesture_weight=0.3))
    decided = weighted.dynamic_scores(1, scores, names, 1, 80, final=True)
    assert decided.label == "DG1" and decided.score == pytest.approx(0.35 / 0.58)
    paused = weighted.dynamic_scores(2, scores, names, 1, 80, final=False, pause=True)  # at a pause: >= tau_pause
    assert paused is None  # 0.60 < tau_pause 0.8
    # 0.75 / 0.825 >= tau_pause 0.8 weighted, 0.75 not
    assert weighted.dynamic_scores(3, [0.75, 0.0, 0.25], names, 1, 80, final=False, pause=True).label == "DG1"
    assert DecisionRule(DecisionParams()).dynamic_scores(3, [0.75, 0.0, 0.25], names, 1, 80, final=False,
                                                         pause=True) is None
    # a merged block's second gesture (its final after a decision at a pause) is weighed too: 0.85 / 0.925 >= 0.9
    for weight, second in ((1.0, None), (0.5, "DG2")):
        rule = DecisionRule(DecisionParams(tau_pause=0.9, non_gesture_weight=weight))
        assert rule.dynamic_scores(5, [0.95, 0.0, 0.05], names, 1, 80, final=False, pause=True).label == "DG1"
        got = rule.dynamic_scores(5, [0.0, 0.85, 0.15], names, 2, 200, final=True)
        assert (got and got.label) == second
    # online (per-frame) scores are the model's: NG 0.6 holds no early commit for DG1, nor makes one
    early = DecisionRule(DecisionParams(tau_early=0.5, early_frames=1, min_early_frames=1, non_gesture_weight=0.3))
    assert early.dynamic_scores(4, scores, names, 1, 1, final=False) is None
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match="non_gesture_weight"):
            DecisionParams(non_gesture_weight=bad)


def test_the_full_gesture_scores_are_the_mean_over_the_lead_crops_that_keep_enough_frames():
    from gesture_hri.online.dynamic_block import DynamicBlockClassifier
    from gesture_hri.recognition.deployed import LEAD_CROP_MIN_FRAMES, DeployedModels

    class Full:
        def __init__(self):
            self.given = []

        def predict_proba(self, samples):
            self.given.append([len(s) for s in samples])
            return np.array([[len(s) / 100.0, 1.0 - len(s) / 100.0] for s in samples])

    full = Full()
    models = DeployedModels(None, None, full, {})
    proba = models.classify_full(np.zeros((80, 28)), (0, 15, 30, 45))
    assert full.given[-1] == [80, 65, 50] and LEAD_CROP_MIN_FRAMES == 40  # 35 frames left after 45: not scored
    assert np.allclose(proba, [(0.80 + 0.65 + 0.50) / 3, 1 - (0.80 + 0.65 + 0.50) / 3])
    models.classify_full(np.zeros((30, 28)), (15, 30))  # no crop keeps enough: the whole block
    assert full.given[-1] == [30]
    models.classify_full(np.zeros((30, 28)))
    assert full.given[-1] == [30]
    for bad in ((), (-1, 0)):
        with pytest.raises(ValueError, match="lead_crops"):
            DynamicBlockClassifier(models, lead_crops=bad)


def _lead_in_then_gesture(lead=60, gesture=100, tail=20, lead_speed_cm=0.15, peak_cm=1.5):
    """Wrist x positions: a slow lead-in, a fast bell-shaped gesture, a slow run-out (cm per frame)."""
    bell = peak_cm * np.sin(np.linspace(0.0, np.pi, gesture)) ** 2
    steps = np.concatenate([np.full(lead, lead_speed_cm), bell, np.full(tail, lead_speed_cm)])
    frames = np.zeros((len(steps), 28))
    frames[:, 0] = np.cumsum(steps)
    return frames


def test_the_motion_span_is_the_fast_movement_without_the_slow_lead_in():
    from gesture_hri.online.motion_span import MARGIN_FRAMES, motion_span

    frames = _lead_in_then_gesture(lead=60, gesture=100, tail=20)
    span = motion_span(frames)
    # the bell's own slow flanks (below the lead-in speed) are left to the lead-in, the margin given back
    assert 60 <= span.start <= 60 + 15 and 160 - 15 <= span.stop <= 160 + MARGIN_FRAMES + 1
    assert motion_span(frames, margin_frames=0).start == span.start + MARGIN_FRAMES
    still = np.zeros((50, 28))
    assert motion_span(still) == slice(0, 50)  # no movement: the whole block
    assert motion_span(frames, min_frames=len(frames)) == slice(0, len(frames))  # too short a span: the whole block
    assert motion_span(frames[:2]) == slice(0, 2)
    with pytest.raises(ValueError, match="floor"):
        motion_span(frames, rise=0.1, floor=0.2)


def test_with_the_motion_crop_the_full_model_is_given_the_block_s_fast_movement():
    frames = _lead_in_then_gesture(lead=60, gesture=100, tail=20)
    for crop in (False, True):
        models = FakeModels()
        dg = DynamicBlockClassifier(models, buffer_frames=256, min_excursion_cm=0.0, online_weight=0.0,
                                    motion_crop=crop)
        dg.start(1, 0)
        for i, f in enumerate(frames):
            dg.add_frame(i * MS, f)
        dg.end(1, len(frames))
        given = models.full[0]
        assert len(models.steps) == len(frames)  # the online model still steps through the whole block
        if crop:
            from gesture_hri.online.motion_span import motion_span

            span = motion_span(frames)
            np.testing.assert_array_equal(given, frames[span])
            assert len(given) < len(frames)
        else:
            np.testing.assert_array_equal(given, frames)


def test_a_block_decided_at_a_pause_that_runs_on_gives_its_second_gesture_at_its_end():
    from gesture_hri.online.decision import MIN_SECOND_GESTURE_FRAMES

    names = ["DG1", "DG2", "NG"]
    n = MIN_SECOND_GESTURE_FRAMES

    def paused(rule, segment):
        return rule.dynamic_scores(segment, [0.95, 0.03, 0.02], names, 10, 100, False, pause=True)

    rule = DecisionRule(DecisionParams(tau_dynamic=0.6, tau_pause=0.9))
    assert paused(rule, 1).label == "DG1"
    second = rule.dynamic_scores(1, [0.05, 0.92, 0.03], names, 20, 100 + n, final=True)
    assert (second.label, second.early, second.elapsed_frames, second.stamp_ns) == ("DG2", False, 100 + n, 20)
    assert rule.dynamic_scores(1, [0.05, 0.92, 0.03], names, 30, 300, final=True) is None  # one final only
    for segment, final, length in ((2, [0.05, 0.92, 0.03], 100 + n - 1),  # the hand did not go on long enough
                                   (3, [0.92, 0.05, 0.03], 300),  # the same class: the first gesture again
                                   (4, [0.1, 0.85, 0.05], 300),  # above tau_dynamic, below tau_pause
                                   (5, [0.03, 0.05, 0.92], 300)):  # a non-gesture after the pause
        assert paused(rule, segment).label == "DG1"
        assert rule.dynamic_scores(segment, final, names, 20, length, final=True) is None, segment
    # without a decision at the pause the final is the block's one decision, as always
    assert rule.dynamic_scores(6, [0.1, 0.85, 0.05], names, 20, 300, final=True).label == "DG2"
    assert rule.dynamic_scores(6, [0.85, 0.1, 0.05], names, 30, 400, final=True) is None
