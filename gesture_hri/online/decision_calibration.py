"""Calibration of the decision thresholds (tau_static, new_pose_change, tau_dynamic, tau_early, early_frames,
min_early_frames, pause_commit, tau_pause, non_gesture_weight).

The decision rule does not feed back into segmentation or classification, so the
inputs of the decision stage on a stream (`PipelineRun.trace`: segment events,
classifier outputs, clock ticks) are recorded once per calibration stream and
replayed through a `DecisionStage` (the node's and the offline scorer's, settle
wait and end-pose dwell included) for every candidate parameter set
(`replay_decisions`). `fit_decision_params` searches a grid and
keeps the set with the best pooled event F1 among those whose early commits are
at least ``min_early_precision`` correct (a set without early commits always
qualifies). Static and dynamic decisions are nearly independent (a block's outcome
changes only the end-pose dwell of the static sample after it), so the two parts of
the grid are searched separately and combined by their pooled F1; the reported score
is the chosen set's, both kinds replayed together.

Calibration streams must come from subjects the scoring models did not see; for
the static model, `cross_fitted_static` refits it without the stream's subjects.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np

from gesture_hri.online.decision import DYNAMIC, STATIC, DecisionParams
from gesture_hri.online.decision_stage import DecisionStage
from gesture_hri.online.pipeline import OnlineRecognizer
from gesture_hri.online.scoring import ScoredDecision, score_stream

STATIC_GRID = {"tau_static": tuple(round(0.2 + 0.05 * i, 2) for i in range(16)),  # 0.2 .. 0.95
               # conservative first (ties keep the first): 256 = always the dwell
               "new_pose_change": (256.0, 60.0, 40.0, 30.0, 25.0, 20.0, 15.0)}
DYNAMIC_GRID = {
    "tau_dynamic": (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9),
    "tau_early": (0.8, 0.9, 0.95, 0.98, 0.99, 0.995),
    "early_frames": (3, 5, 10, 20, 40),
    "min_early_frames": (10, 30, 60),
}
# searched after the grid above, the other thresholds fixed at their best (a full product would take 8 times as
# long); in order of preference, ties keep the first: decisions at a pause decide the same gestures sooner (which
# F1 does not see), the conservative tau_pause first
PAUSE_GRID = (("pause_commit", (True, False)), ("tau_pause", (0.9, 0.8, 0.7, 0.6)))
# searched last, the rest fixed at their best: ties keep the model's own scores (weight 1)
NON_GESTURE_GRID = (("non_gesture_weight", (1.0, 0.5, 0.3, 0.15)),)


@dataclass
class ScoreRecord:
    """The classifier outputs of one calibration stream, with its ground truth."""

    scores: list  # ScoreInput, in processing order
    events: list  # GestureEvent
    truth_stamps_ns: np.ndarray
    phase: np.ndarray
    trace: list | None = None  # the stage's inputs (`PipelineRun.trace`); None: ``scores`` alone, in order


@dataclass(frozen=True)
class DecisionFit:
    """Result of `fit_decision_params`: the parameters and their pooled score on the calibration streams."""

    params: DecisionParams
    f1: float
    precision: float
    recall: float
    early_commits: int
    early_precision: float
    candidates: int

    def as_dict(self) -> dict:
        return {**self.params.as_dict(), "f1": self.f1, "precision": self.precision, "recall": self.recall,
                "early_commits": self.early_commits, "early_precision": self.early_precision}


def record_scores(models, segmentation, stream, fused, **dynamic) -> ScoreRecord:
    """Run the pipeline on a composed ``stream`` (fused frames ``fused``) and keep its classifier outputs.

    ``dynamic``: `OnlineRecognizer`'s dynamic-block settings (buffer_frames, min_excursion_cm, online_weight,
    lead_crops, motion_crop).
    """
    run = OnlineRecognizer(models, segmentation, DecisionParams(), **dynamic).run(
        fused.stamps_ns, fused.frames, record_trace=True)
    return ScoreRecord(run.scores, list(stream.events), np.asarray(stream.glove_stamps), np.asarray(stream.truth.phase),
                       run.trace)


def replay_decisions(record: ScoreRecord, params: DecisionParams, kinds=(STATIC, DYNAMIC)) -> list:
    """The decisions of a `DecisionStage` with ``params`` on a recorded stream (decisions of ``kinds`` only).

    Dynamic decisions depend on nothing but the dynamic scores (their motion check is in
    the record), so a dynamic-only replay skips the rest; static decisions depend on the
    blocks' outcomes and the stream clock (the end-pose dwell): the whole trace is replayed.
    """
    trace = record.trace if record.trace is not None else [("score", s) for s in record.scores]
    if tuple(kinds) == (DYNAMIC,):
        trace = [item for item in trace if item[0] == "score" and item[1].kind == DYNAMIC]
    stage, decisions = DecisionStage(params), []
    for item in trace:
        if item[0] == "score":
            decisions += stage.apply(item[1])
        elif item[0] == "event":
            decisions += stage.segment_event(*item[1:])
        else:
            decisions += stage.tick(item[1])
    return [d for d in decisions if d.kind in kinds]


def _counts(records, params, kinds) -> tuple[int, int, int, int, int]:
    """(true positives, decisions, early commits, correct early commits, gestures held from the start and left
    out of the events) pooled over ``records``."""
    tp = dec = early = early_ok = held = 0
    for r in records:
        decisions = [ScoredDecision(d.stamp_ns, d.label, d.early) for d in replay_decisions(r, params, kinds)]
        s = score_stream(decisions, r.events, r.truth_stamps_ns, r.phase)
        tp, dec, early, early_ok = tp + s.true_positives, dec + s.decisions, early + s.early_commits, \
            early_ok + s.early_correct
        held += s.held_from_start
    return tp, dec, early, early_ok, held


def fit_decision_params(records, base: DecisionParams | None = None, min_early_precision: float = 0.95,
                        static_grid: dict | None = None, dynamic_grid: dict | None = None,
                        pause_grid=PAUSE_GRID, non_gesture_grid=NON_GESTURE_GRID) -> DecisionFit:
    """Grid search of the decision thresholds on recorded calibration streams (see the module docstring)."""
    if not records:
        raise ValueError("no calibration streams to fit the decision thresholds on")
    if not 0.0 <= min_early_precision <= 1.0:
        raise ValueError(f"min_early_precision must be in [0, 1], got {min_early_precision}")
    base = base or DecisionParams()
    static_grid, dynamic_grid = static_grid or STATIC_GRID, dynamic_grid or DYNAMIC_GRID
    n_events = sum(len(r.events) for r in records)

    static = []
    for values in itertools.product(*static_grid.values()):
        p = replace(base, **dict(zip(static_grid, values)))
        static.append((p, _counts(records, p, (STATIC,))))
    dynamic = []
    for values in itertools.product(*dynamic_grid.values()):
        p = replace(base, early_commit=True, **dict(zip(dynamic_grid, values)))
        dynamic.append((p, _counts(records, p, (DYNAMIC,))))
    for tau in dynamic_grid.get("tau_dynamic", (base.tau_dynamic,)):  # early commits off
        p = replace(base, early_commit=False, tau_dynamic=tau)
        dynamic.append((p, _counts(records, p, (DYNAMIC,))))
    dynamic = [(p, c) for p, c in dynamic if c[2] == 0 or c[3] / c[2] >= min_early_precision]

    best = None
    for (ps, (tp_s, dec_s, _, _, held)), (pd, (tp_d, dec_d, early, early_ok, _)) in itertools.product(static,
                                                                                                        dynamic):
        tp, dec = tp_s + tp_d, dec_s + dec_d
        events = n_events - held  # a static gesture held from the start counts only when decided (score_stream)
        f1 = 2 * tp / (events + dec) if events + dec else 0.0
        key = (f1, early_ok, -dec)
        if best is None or key > best[0]:
            params = replace(pd, **{name: getattr(ps, name) for name in static_grid})
            best = (key, params, tp, dec, early, early_ok, events, (tp_s, dec_s))
    (tp_s, dec_s), candidates = best[7], len(static) * len(dynamic)
    events = best[6]
    for grid in (pause_grid, non_gesture_grid):  # dynamic parameters searched in turn, the rest fixed
        stage_best = None
        for values in itertools.product(*(v for _, v in grid)):
            pd = replace(best[1], **dict(zip((n for n, _ in grid), values)))
            tp_d, dec_d, early, early_ok, _ = _counts(records, pd, (DYNAMIC,))
            candidates += 1
            if early and early_ok / early < min_early_precision:
                continue
            tp, dec = tp_s + tp_d, dec_s + dec_d
            f1 = 2 * tp / (events + dec) if events + dec else 0.0
            key = (f1, early_ok, -dec)
            if stage_best is None or key > stage_best[0]:
                stage_best = (key, pd, tp, dec, early, early_ok)
        if stage_best is not None:
            best = stage_best
    params = best[1]
    # the chosen set's own score, both kinds replayed together (the search combined their counts: a dynamic
    # outcome also changes the end-pose dwell of the static sample after it)
    tp, dec, early, early_ok, held = _counts(records, params, (STATIC, DYNAMIC))
    events = n_events - held
    f1 = 2 * tp / (events + dec) if events + dec else 0.0
    return DecisionFit(params, f1, tp / dec if dec else 1.0, tp / events if events else 1.0, early,
                       early_ok / early if early else float("nan"), candidates)


def cross_fitted_static(models, static_set, train_subjects, held_out, make_model):
    """``models`` with the static model refitted on ``train_subjects`` minus ``held_out`` (a `DeployedModels`)."""
    from gesture_hri.recognition.deployed import DeployedModels

    keep = np.isin(static_set.subjects, list(train_subjects)) & ~np.isin(static_set.subjects, list(held_out))
    if not np.any(keep):
        raise ValueError(f"no static training data left for subjects {sorted(train_subjects)} minus {sorted(held_out)}")
    sg = make_model()
    sg.fit(static_set.frames[keep], static_set.labels[keep])
    return DeployedModels(sg, models.dg_online, models.dg_full, models.metadata)
