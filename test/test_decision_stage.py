"""The decision stage without ROS: settle wait, end-pose dwell after any classified block, NG, input checks."""
import numpy as np
import pytest

from gesture_hri.data.uc2017 import NON_GESTURE
from gesture_hri.online.decision import DYNAMIC, STATIC, DecisionParams
from gesture_hri.online.decision_stage import DecisionStage
from gesture_hri.online.segmentation import (DYNAMIC_ABORT, DYNAMIC_END, DYNAMIC_NOISE, DYNAMIC_PAUSE, DYNAMIC_START,
                                             STATIC_SAMPLE)

SG = ("SG1", "SG2", "SG3")
DG = ("DG1", "DG2", NON_GESTURE)
MS = 1_000_000
SG1 = [0.9, 0.05, 0.05]


NG_SCORES = [0.01, 0.01, 0.98]


class FixedModels:
    """Stand-in `DeployedModels`: fixed scores; records the length of each block given to the full model."""

    static_class_names, dynamic_class_names = SG, DG

    def __init__(self, full_scores):
        self.full_scores, self.full_lengths = np.array(full_scores), []

    def dynamic_start(self):
        return None

    def dynamic_step(self, state, frame):
        return np.array([0.3, 0.3, 0.4])

    def classify_full(self, sample, lead_crops=(0,)):
        self.full_lengths.append(len(sample))
        return self.full_scores

    def classify_static(self, frame):
        return np.array(SG1)


def stage(**params):
    notices = []
    values = dict(tau_static=0.5, tau_dynamic=0.6, tau_early=0.9, early_frames=3, min_early_frames=3,
                  end_pose_dwell_s=1.0)
    values.update(params)
    s = DecisionStage(DecisionParams(**values), settle_timeout_s=0.3,
                      report=lambda cause, message: notices.append((cause, message)))
    return s, notices


def block(s, k, t_ms, final=None, length_ms=800):
    """Block k from t_ms to t_ms + length_ms; its final scores (None: unscored); the decisions."""
    out = s.segment_event(DYNAMIC_START, k)
    out += s.segment_event(DYNAMIC_END, k)
    out += s.scores(DYNAMIC, k, [] if final is None else final, DG, (t_ms + length_ms) * MS, 80, True)
    return out


def hold(s, from_ms, to_ms):
    """Clock ticks every 10 ms of stream time; the decisions they give."""
    return [d for t in range(from_ms, to_ms + 1, 10) for d in s.tick(t * MS)]


def labels(decisions):
    return [d.label for d in decisions]


def test_end_pose_of_a_rejected_dynamic_gesture_is_no_command_but_a_held_static_gesture_is():
    s, _ = stage()
    assert block(s, 1, 0, final=[0.5, 0.3, 0.2]) == []  # below tau_dynamic: rejected
    assert s.scores(STATIC, 1, [0.1, 0.1, 0.8], SG, 800 * MS) == []  # the open hand it ended in: waits
    assert hold(s, 800, 1500) == []
    assert block(s, 2, 1600, final=[0.55, 0.4, 0.05]) == []  # the hand moved on: that was only the end pose
    assert hold(s, 1600, 2300) == [] and s.pending == 0
    # A static gesture that follows a rejected block and is held is taken, end_pose_dwell_s later.
    assert s.scores(STATIC, 2, SG1, SG, 2400 * MS) == []
    d = hold(s, 2400, 3600)
    assert labels(d) == ["SG1"] and d[0].stamp_ns == 3400 * MS


def test_non_gesture_class_is_never_accepted_and_counts_as_a_rejected_block():
    s, _ = stage()
    ng = [0.02, 0.03, 0.95]
    for n in range(1, 30):  # a confident NG streak never commits early
        assert s.scores(DYNAMIC, 1, ng, DG, n * 10 * MS, n) == [] if n > 1 else True
        if n == 1:
            s.segment_event(DYNAMIC_START, 1)
    s.segment_event(DYNAMIC_END, 1)
    assert s.scores(DYNAMIC, 1, ng, DG, 300 * MS, 30, True) == []  # nor at the block's end
    assert s.scores(STATIC, 1, SG1, SG, 300 * MS) == [] and s.pending == 1  # its end pose waits out the dwell
    assert labels(hold(s, 300, 1300)) == ["SG1"]
    # A dynamic gesture whose class is not NG is still accepted early; NG in the streak breaks it.
    s.segment_event(DYNAMIC_START, 2)
    seq = [[0.95, 0.0, 0.05]] * 2 + [ng] + [[0.95, 0.0, 0.05]] * 3
    out = [d for n, p in enumerate(seq, 1) for d in s.scores(DYNAMIC, 2, p, DG, (2000 + n) * MS, n)]
    assert [(d.label, d.early, d.elapsed_frames) for d in out] == [("DG1", True, 6)]


def test_static_sample_waits_for_the_outcome_of_the_block_it_ends():
    s, _ = stage()
    s.segment_event(DYNAMIC_START, 1)
    s.segment_event(DYNAMIC_END, 1)
    assert s.scores(STATIC, 1, SG1, SG, 800 * MS, now=10.0) == [] and s.pending == 1  # the final is not in yet
    assert labels(s.scores(DYNAMIC, 1, [0.8, 0.1, 0.1], DG, 800 * MS, 80, True)) == ["DG1"]
    assert hold(s, 800, 1700) == []
    assert labels(hold(s, 1800, 1800)) == ["SG1"]
    # An unscored block (too small a motion) is no gesture: the sample that ends it is decided at once.
    s.segment_event(DYNAMIC_START, 2)
    s.segment_event(DYNAMIC_END, 2)
    assert s.scores(STATIC, 2, SG1, SG, 2500 * MS, now=11.0) == []
    d = s.scores(DYNAMIC, 2, [], DG, 2500 * MS, 20, True)
    assert labels(d) == ["SG1"] and d[0].stamp_ns == 2500 * MS
    # An aborted block: nothing to wait for either.
    s.segment_event(DYNAMIC_START, 3)
    assert s.scores(STATIC, 3, SG1, SG, 3000 * MS, now=12.0) == []
    assert labels(s.segment_event(DYNAMIC_ABORT, 3)) == ["SG1"]


def test_settle_timeout_is_wall_clock_and_the_sample_then_waits_out_the_dwell():
    s, notices = stage()
    s.segment_event(DYNAMIC_START, 1)
    s.segment_event(DYNAMIC_END, 1)
    assert s.scores(STATIC, 1, SG1, SG, 800 * MS, now=100.0) == []
    assert s.expire(100.29) == [] and s.settle_timeouts == 0
    assert hold(s, 800, 2000) == []  # stream time alone does not end the wait
    d = s.expire(100.3)  # the wait ends; the sample, held 1.2 s already, has waited out the dwell
    assert labels(d) == ["SG1"] and d[0].stamp_ns == 2000 * MS
    assert s.settle_timeouts == 1 and notices[-1][0] == "settle_timeout"
    s.segment_event(DYNAMIC_START, 2)
    s.segment_event(DYNAMIC_END, 2)
    s.scores(STATIC, 2, SG1, SG, 2500 * MS, now=101.0)
    assert s.expire(101.3) == [] and s.pending == 1  # timed out at once: the dwell is still to wait
    assert labels(hold(s, 2500, 3500)) == ["SG1"]
    # Offline (no wall clock given) a wait never times out.
    s.segment_event(DYNAMIC_START, 3)
    s.segment_event(DYNAMIC_END, 3)
    s.scores(STATIC, 3, SG1, SG, 4000 * MS)
    assert s.expire(1e12) == [] and s.pending == 1


def test_a_block_too_small_to_score_costs_no_dwell():
    s, _ = stage()
    assert block(s, 1, 0, final=None) == []
    assert labels(s.scores(STATIC, 1, SG1, SG, 800 * MS)) == ["SG1"]
    off, _ = stage(end_pose_dwell_s=0.0)  # dwell off: decided at once after any block
    assert block(off, 1, 0, final=[0.5, 0.3, 0.2]) == []
    assert labels(off.scores(STATIC, 1, SG1, SG, 800 * MS)) == ["SG1"]


def test_a_new_hand_shape_needs_no_dwell_after_a_rejected_block_and_an_accepted_gestures_end_pose_is_no_command():
    s, _ = stage(new_pose_change=20.0)
    assert block(s, 1, 0, final=[0.5, 0.3, 0.2]) == []  # rejected
    s.segment_event(STATIC_SAMPLE, 1, pose_change=25.0)  # the hand changed shape as it came to rest
    d = s.scores(STATIC, 1, SG1, SG, 800 * MS)
    assert labels(d) == ["SG1"] and d[0].stamp_ns == 800 * MS
    # The dwell stays: the shape the movement was made in (or unknown) after a rejected block; any end pose
    # of an accepted dynamic gesture (it must not become a second command).
    rejected, accepted = [0.5, 0.3, 0.2], [0.7, 0.2, 0.1]
    for k, final, change in ((2, rejected, 19.9), (4, rejected, float("nan")), (6, accepted, 90.0)):
        block(s, k, 1000 * k, final=final)
        s.segment_event(STATIC_SAMPLE, k, pose_change=change)
        assert s.scores(STATIC, k, SG1, SG, (1000 * k + 800) * MS) == [] and s.pending == 1, k
        s.segment_event(DYNAMIC_START, k + 1)  # the hand moved on: dropped
        assert s.pending == 0
    # After an accepted dynamic gesture: the pose it ended in is never a command, however long held; a new
    # hand shape is taken after the dwell.
    acc, _ = stage()
    assert labels(block(acc, 1, 0, final=accepted)) == ["DG1"]
    acc.segment_event(STATIC_SAMPLE, 1, pose_change=5.0)
    assert acc.scores(STATIC, 1, SG1, SG, 800 * MS) == [] and acc.pending == 0
    assert hold(acc, 800, 5000) == []
    assert labels(block(acc, 2, 5000, final=accepted)) == ["DG1"]
    acc.segment_event(STATIC_SAMPLE, 2, pose_change=60.0)
    assert acc.scores(STATIC, 2, SG1, SG, 5800 * MS) == [] and acc.pending == 1
    d = hold(acc, 5800, 7000)
    assert labels(d) == ["SG1"] and d[0].stamp_ns == 6800 * MS
    # Scores that come before their event wait out the dwell until the event says it is a new pose.
    s2, _ = stage()
    block(s2, 1, 0, final=[0.5, 0.3, 0.2])
    assert s2.scores(STATIC, 1, SG1, SG, 800 * MS) == [] and s2.pending == 1
    assert labels(s2.segment_event(STATIC_SAMPLE, 1, pose_change=60.0, stamp_ns=800 * MS)) == ["SG1"]
    assert s2.pending == 0
    # A later rest with the same segment id (after a dropout): the earlier sample still dwelling is dropped,
    # not decided, and the new one is decided on its own.
    s4, _ = stage()
    block(s4, 1, 0, final=[0.5, 0.3, 0.2])
    assert s4.scores(STATIC, 1, SG1, SG, 800 * MS) == [] and s4.pending == 1
    assert s4.segment_event(STATIC_SAMPLE, 1, pose_change=60.0, stamp_ns=1500 * MS) == [] and s4.pending == 0
    assert labels(s4.scores(STATIC, 1, [0.1, 0.8, 0.1], SG, 1500 * MS)) == ["SG2"]
    # A settle wait that times out: the block may have been an accepted gesture, so the dwell applies.
    s3, _ = stage()
    s3.segment_event(DYNAMIC_START, 1)
    s3.segment_event(DYNAMIC_END, 1)
    s3.segment_event(STATIC_SAMPLE, 1, pose_change=60.0)
    assert s3.scores(STATIC, 1, SG1, SG, 800 * MS, now=5.0) == []
    assert s3.expire(5.3) == [] and s3.pending == 1
    # 256 (above any glove change): always the dwell; a run-time change applies to a sample not yet decided.
    never, _ = stage(new_pose_change=256.0)
    never.segment_event(DYNAMIC_START, 1)
    never.segment_event(DYNAMIC_END, 1)
    never.segment_event(STATIC_SAMPLE, 1, pose_change=255.0)
    assert never.scores(STATIC, 1, SG1, SG, 800 * MS, now=1.0) == [] and never.pending == 1  # settle wait
    never.params = DecisionParams(**{**never.params.as_dict(), "new_pose_change": 30.0})
    assert labels(never.scores(DYNAMIC, 1, [0.5, 0.3, 0.2], DG, 800 * MS, 80, True)) == ["SG1"]
    for bad in (-1.0, 300.0, float("nan")):
        with pytest.raises(ValueError, match="new_pose_change"):
            DecisionParams(new_pose_change=bad)


BAD = [
    ("length_mismatch", dict(kind=STATIC, proba=[0.9, 0.1], names=SG)),
    ("empty", dict(kind=STATIC, proba=[], names=SG)),
    ("empty", dict(kind=DYNAMIC, proba=[], names=DG, final=False)),
    ("empty", dict(kind=STATIC, proba=[], names=())),
    ("not_finite", dict(kind=STATIC, proba=[np.nan, 0.5, 0.5], names=SG)),
    ("not_finite", dict(kind=DYNAMIC, proba=[np.inf, 0.0, 0.0], names=DG, final=True)),
    ("out_of_range", dict(kind=STATIC, proba=[1.5, -0.5, 0.0], names=SG)),
    ("unknown_label", dict(kind=STATIC, proba=[0.9, 0.1], names=("SG1", "thumbs_up"))),
    ("unknown_label", dict(kind=DYNAMIC, proba=[0.9, 0.1], names=("SG1", "SG2"))),  # static names, dynamic scores
    ("duplicate_label", dict(kind=STATIC, proba=[0.5, 0.5], names=("SG1", "SG1"))),
    ("bad_kind", dict(kind=7, proba=[0.9, 0.1], names=("SG1", "SG2"))),
]


@pytest.mark.parametrize("cause,bad", BAD)
def test_invalid_scores_are_dropped_counted_by_cause_and_reported(cause, bad):
    s, notices = stage()
    s.segment_event(DYNAMIC_START, 1)
    s.segment_event(DYNAMIC_END, 1)
    final = bad.get("final", False)
    for _ in range(3):
        assert s.scores(bad["kind"], 1, bad["proba"], bad["names"], 800 * MS, 80, final) == []
    assert dict(s.dropped) == {cause: 3}
    assert [c for c, _ in notices] == [cause] * 3 and "dropped" in notices[0][1]
    # The stage carries on: the good sequence after it is decided.
    assert labels(s.scores(DYNAMIC, 1, [0.9, 0.05, 0.05], DG, 800 * MS, 80, True)) == ["DG1"]
    s.scores(STATIC, 1, SG1, SG, 800 * MS)
    assert labels(hold(s, 800, 1800)) == ["SG1"]


def test_unknown_segment_event_is_dropped_and_restarted_ids_start_over():
    s, notices = stage()
    s.segment_event(9, 1)
    s.segment_event(DYNAMIC_PAUSE, 1)  # the DG classifier's hint: no decision input, not an error
    assert dict(s.dropped) == {"bad_event": 1}
    for k in (1, 2, 3):
        block(s, k, 1000 * k, final=None)
    s.segment_event(DYNAMIC_START, 1)  # ids restarted: the segmentation restarted
    assert notices[-1][0] == "restart"
    s.segment_event(DYNAMIC_END, 1)
    assert labels(s.scores(DYNAMIC, 1, [0.9, 0.05, 0.05], DG, 5000 * MS, 80, True)) == ["DG1"]


def test_offline_pipeline_decides_through_the_stage():
    """OnlineRecognizer's decisions are the stage's: a rejected NG block's end pose is no command offline either."""
    from gesture_hri.online.pipeline import OnlineRecognizer
    from gesture_hri.online.segmentation import SegmentationParams

    rate = 100
    x = np.concatenate([np.zeros(rate), np.linspace(0, 40, rate), np.full(int(0.5 * rate), 40.0),  # DG, 0.5 s still
                        np.linspace(40, 10, rate // 2), np.full(3 * rate, 10.0)])  # a transition, then SG1 held 3 s
    frames = np.zeros((len(x), 28))
    frames[:, 0] = x
    stamps = np.arange(len(x)) * 10 * MS
    params = dict(tau_static=0.5, tau_dynamic=0.5, early_commit=False, end_pose_dwell_s=1.5)
    rec = OnlineRecognizer(FixedModels(NG_SCORES), SegmentationParams(), DecisionParams(**params),
                           min_excursion_cm=8.0)
    run = rec.run(stamps, frames, record_trace=True)
    ends = [e for e in run.events if e.event == DYNAMIC_END]
    assert len(ends) == 2, run.events
    # Block 1 (NG) and block 2 (the transition back, 30 cm: classified, NG too) give no decision; the first
    # end pose (0.5 s) is dropped; the SG held 3 s after block 2 is taken end_pose_dwell_s after its sample.
    assert labels(run.decisions) == ["SG1"], run.decisions
    assert run.decisions[0].segment_id == 2 and run.dropped == {}
    sample = next(e for e in run.events if e.event == 2 and e.segment_id == 2)
    assert run.decisions[0].stamp_ns - sample.stamp_ns == pytest.approx(1.5e9, abs=0.1e9)
    # Decision calibration replays the recorded stage inputs: the same decisions, the dwell included.
    from gesture_hri.online.decision_calibration import ScoreRecord, replay_decisions

    record = ScoreRecord(run.scores, [], stamps, np.zeros(len(x)), run.trace)
    assert replay_decisions(record, DecisionParams(**params)) == run.decisions
    no_dwell = replay_decisions(record, DecisionParams(**{**params, "end_pose_dwell_s": 0.0}))
    assert [d.segment_id for d in no_dwell] == [1, 2]  # without it the first end pose would be a command
    # The hand closes (one glove sensor +60) during the transition back: a new pose, decided at its sample.
    closing = len(x) - 3 * rate - rate // 4  # over the transition's last 0.25 s
    frames[closing:, 10] += 60.0 * np.clip(np.arange(len(x) - closing) / (rate // 4), 0, 1)
    run = OnlineRecognizer(FixedModels(NG_SCORES), SegmentationParams(), DecisionParams(**params),
                           min_excursion_cm=8.0).run(stamps, frames, record_trace=True)
    sample = next(e for e in run.events if e.event == 2 and e.segment_id == 2)
    assert sample.pose_change > 40.0 and labels(run.decisions) == ["SG1"]
    assert run.decisions[0].stamp_ns == sample.stamp_ns  # no dwell
    record = ScoreRecord(run.scores, [], stamps, np.zeros(len(x)), run.trace)
    assert replay_decisions(record, DecisionParams(**params)) == run.decisions
    always = replay_decisions(record, DecisionParams(**{**params, "new_pose_change": 256.0}))
    assert always[0].stamp_ns - sample.stamp_ns == pytest.approx(1.5e9, abs=0.1e9)


def test_a_clock_tick_from_the_future_neither_completes_a_dwell_nor_stops_the_clock():
    s, notices = stage()
    block(s, 1, 0, final=[0.9, 0.05, 0.05])
    s.scores(STATIC, 1, SG1, SG, 800 * MS)
    hold(s, 800, 1000)
    year = 365 * 24 * 3600 * 1000
    assert s.tick((1000 + year) * MS) == [] and s.tick((1000 - year) * MS) == []  # one bad stamp each way
    assert dict(s.dropped) == {"clock_jump": 2} and notices[-1][0] == "clock_jump"
    assert hold(s, 1010, 1790) == []
    assert labels(hold(s, 1800, 1800)) == ["SG1"]  # the dwell on the stream's true clock
    # The stream really jumped (a long gap): ticks that go on from the jump reset the clock.
    far = 100_000
    assert [s.tick((far + 10 * i) * MS) for i in range(5)] == [[]] * 5
    assert s.clock_ns == (far + 40) * MS and s.dropped["clock_jump"] == 6


def test_a_block_confident_at_a_pause_is_decided_there_and_its_later_final_adds_nothing():
    s, _ = stage(tau_pause=0.8)
    s.segment_event(DYNAMIC_START, 1)
    # a pause the block moves on from, classified below tau_pause: nothing; then one at 0.85: decided there
    assert s.scores(DYNAMIC, 1, [0.7, 0.2, 0.1], DG, 400 * MS, 75, pause=True) == []
    d = s.scores(DYNAMIC, 1, [0.85, 0.1, 0.05], DG, 700 * MS, 70, pause=True)
    assert [(x.label, x.early, x.stamp_ns, x.elapsed_frames) for x in d] == [("DG1", False, 700 * MS, 70)]
    s.segment_event(DYNAMIC_END, 1)
    assert s.scores(DYNAMIC, 1, [0.05, 0.9, 0.05], DG, 900 * MS, 90, True) == []  # one decision per block
    # the block was accepted: the pose it ended in is no command, however long it is held
    assert s.segment_event(STATIC_SAMPLE, 1, pose_change=3.0, stamp_ns=900 * MS) == []
    assert s.scores(STATIC, 1, SG1, SG, 900 * MS) == [] and hold(s, 900, 4000) == []


@pytest.mark.parametrize("scores, params, started", [
    ([0.75, 0.2, 0.05], {"tau_pause": 0.8}, 1),  # below tau_pause
    ([0.85, 0.1, 0.05], {"tau_pause": 0.8, "tau_dynamic": 0.9}, 1),  # below tau_dynamic: the higher one counts
    ([0.85, 0.1, 0.05], {"tau_pause": 0.8, "pause_commit": False}, 1),  # pause commits off
    ([0.02, 0.03, 0.95], {"tau_pause": 0.8}, 1),  # NG: never accepted
    ([0.95, 0.03, 0.02], {"tau_pause": 0.8}, 0),  # a pause of a block that never started
    ([0.95, 0.03, 0.02], {"tau_pause": 0.8}, 2),  # a late pause of block 1 once block 2 started
])
def test_a_pause_classification_below_its_thresholds_leaves_the_block_to_its_final(scores, params, started):
    s, _ = stage(**params)
    for k in range(1, started + 1):
        s.segment_event(DYNAMIC_START, k)
        if k < started:
            s.segment_event(DYNAMIC_END, k)
    assert s.scores(DYNAMIC, 1, scores, DG, 700 * MS, 70, pause=True) == []
    assert not s.rule.dynamic_settled(1)  # a static sample of this block still waits for the outcome
    if started == 1:
        s.segment_event(DYNAMIC_END, 1)
        assert labels(s.scores(DYNAMIC, 1, [0.05, 0.93, 0.02], DG, 900 * MS, 90, True)) == ["DG2"]


def test_the_offline_pipeline_decides_a_dg_at_its_pause_and_a_replay_gives_the_same():
    """A gesture, a short rest (a pause, not long enough to end the block), the hand moves on in the same block:
    decided at the pause, with the block's frames up to it; without pause commits only at the block's end."""
    from gesture_hri.online.decision_calibration import ScoreRecord, replay_decisions
    from gesture_hri.online.pipeline import OnlineRecognizer
    from gesture_hri.online.segmentation import SegmentationParams

    models = FixedModels([0.96, 0.02, 0.02])
    rate, seg = 100, SegmentationParams()
    rest = seg.min_static_frames + 4  # still frames: a pause (the motion window smooths a shorter rest away), no end
    x = np.concatenate([np.zeros(rate), np.linspace(0, 40, rate), np.full(rest, 40.0), np.linspace(40, 0, rate),
                        np.zeros(2 * rate)])
    frames = np.zeros((len(x), 28))
    frames[:, 0] = x
    stamps = np.arange(len(x)) * 10 * MS
    params = dict(tau_static=0.5, tau_dynamic=0.5, tau_pause=0.9, early_commit=False)
    run = OnlineRecognizer(models, seg, DecisionParams(**params), online_weight=0.0).run(stamps, frames,
                                                                                         record_trace=True)
    ends = [e for e in run.events if e.event == DYNAMIC_END]
    assert len(ends) == 1, run.events  # one block: the rest was too short to end it
    dg = [d for d in run.decisions if d.kind == DYNAMIC]
    assert [(d.label, d.segment_id) for d in dg] == [("DG1", ends[0].segment_id)]
    assert dg[0].elapsed_frames < ends[0].length and dg[0].stamp_ns < ends[0].stamp_ns - 0.5e9  # at the pause
    assert dg[0].elapsed_frames in models.full_lengths
    record = ScoreRecord(run.scores, [], stamps, np.zeros(len(x)), run.trace)
    assert replay_decisions(record, DecisionParams(**params)) == run.decisions
    at_end = [d for d in replay_decisions(record, DecisionParams(**{**params, "pause_commit": False}))
              if d.kind == DYNAMIC]
    assert [d.stamp_ns for d in at_end] == [ends[0].stamp_ns]


def test_a_noise_block_takes_nothing_away_from_the_sample_that_waits_out_its_dwell():
    """After a rejected block the held pose waits out the dwell; a block that opens and turns out to be the motion
    measures' noise (DYNAMIC_NOISE) leaves it waiting and it is taken; a real block (DYNAMIC_END) does not."""
    s, _ = stage()
    assert block(s, 1, 0, final=[0.5, 0.3, 0.2]) == []  # rejected
    assert s.scores(STATIC, 1, SG1, SG, 800 * MS) == [] and s.pending == 1  # waits out the dwell
    assert hold(s, 800, 1200) == []
    assert s.segment_event(DYNAMIC_START, 2) == [] and s.pending == 0  # set aside while block 2 is open
    assert s.segment_event(DYNAMIC_NOISE, 2) == [] and s.pending == 1  # noise: it stands again
    d = hold(s, 1200, 2000)
    assert labels(d) == ["SG1"] and d[0].stamp_ns == 1800 * MS  # the dwell from its own stamp
    s2, _ = stage()
    block(s2, 1, 0, final=[0.5, 0.3, 0.2])
    s2.scores(STATIC, 1, SG1, SG, 800 * MS)
    hold(s2, 800, 1200)
    s2.segment_event(DYNAMIC_START, 2)
    s2.segment_event(DYNAMIC_END, 2)  # a real movement: the pose before it is gone
    assert hold(s2, 1200, 2500) == [] and s2.pending == 0


def test_after_a_noise_block_waiting_and_late_samples_are_taken_and_a_restart_is_still_seen():
    s, notices = stage()
    assert block(s, 1, 0, final=None) == []  # unscored: its sample needs no dwell
    s.segment_event(DYNAMIC_START, 2)  # a noise block opens before sample 1's scores come
    assert s.scores(STATIC, 1, SG1, SG, 800 * MS) == []  # set aside with it
    assert labels(s.segment_event(DYNAMIC_NOISE, 2)) == ["SG1"]  # put back: decided
    # a noise block as the first block after a start, then the segmentation restarts: seen as a restart
    s2, notices2 = stage()
    s2.segment_event(DYNAMIC_START, 1)
    s2.segment_event(DYNAMIC_NOISE, 1)
    s2.segment_event(DYNAMIC_START, 1)
    assert notices2 and notices2[-1][0] == "restart"
    s2.segment_event(DYNAMIC_END, 1)
    assert labels(s2.scores(DYNAMIC, 1, [0.9, 0.05, 0.05], DG, 1000 * MS, 80, True)) == ["DG1"]
    # a rest after a dropout (a static sample with the noise block's id) ends the sample the noise block left
    s3, _ = stage()
    block(s3, 1, 0, final=[0.5, 0.3, 0.2])  # rejected: its sample dwells
    s3.scores(STATIC, 1, SG1, SG, 800 * MS)
    s3.segment_event(DYNAMIC_START, 2)
    s3.segment_event(DYNAMIC_NOISE, 2)
    assert s3.pending == 1
    s3.segment_event(STATIC_SAMPLE, 2, 0.0, 1500 * MS)  # the hand moved during a dropout and came to rest
    assert s3.pending == 0 and hold(s3, 800, 2000) == []
