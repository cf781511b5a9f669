"""Gesture-by-gesture scoring of decisions on a stream with ground truth.

A decision belongs to the gesture whose span ``[start, end + tolerance]`` holds
the stamp of the frame that triggered it, preferring gestures of the decision's
kind (an SG label to static gestures, a DG label to dynamic ones) and, among
those, the latest started: the tolerance covers the segmentation's detection lag
at a gesture's end (for a dynamic gesture followed directly by a transition, the
block ends only with the transition). For each gesture, the first decision with the
right label is a true positive; any other decision is a false positive — inside a
gesture's span it is a confusion, outside every span (idle, transitions) a
*false activation*. In the confusion counts a gesture with no decision in its span
is (label, "none"); one decided wrong is (label, that decision) only. Earliness of a
dynamic decision is the fraction of the gesture elapsed at its triggering frame.

A static gesture *held from the stream's start* (nothing but idle frames before it:
a composed stream that opens in the first gesture's pose) has no movement into it,
so the segmentation never takes a static sample of it: by design no pose held when
the system starts becomes a command. Such a gesture counts when a decision falls in
its span (right or wrong) and is left out of the events (recall's denominator) when
none does (``held_from_start``).

Dynamic blocks of the segmentation can be scored too (`block_truth`): a block that
covers at least ``DG_COVERAGE`` of a dynamic gesture's frames is that gesture; one
that covers less than ``NG_COVERAGE`` of every dynamic gesture is a non-gesture
(a transition, the return after a dynamic gesture, an adjustment); others (a
gesture split in two, two merged) are ambiguous. A non-gesture block with a dynamic
decision is a *transition accepted as a gesture*.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from gesture_hri.data.uc2017 import NON_GESTURE
from gesture_hri.stream.compose import DYNAMIC, IDLE, TRANSITION

NONE = "none"  # confusion label: no gesture (a false activation's true label) or no decision (a missed gesture's)
DG_COVERAGE = 0.5  # a block covering at least this fraction of a dynamic gesture's frames is that gesture
NG_COVERAGE = 0.2  # a block covering less than this of every dynamic gesture is a non-gesture
_JITTER_SLACK_NS = 5_000_000  # half a glove period: a jittered sensor frame of a gesture may precede its start


@dataclass(frozen=True)
class ScoredDecision:
    """A decision as the scorer needs it; ``latency_s`` is optional (live runs)."""

    stamp_ns: int
    label: str
    early: bool = False
    latency_s: float = float("nan")
    segment_id: int = -1  # the segment it was decided for (-1: unknown)


@dataclass
class StreamScore:
    """Event-level results of one stream (see the module docstring)."""

    events: int = 0
    decisions: int = 0
    true_positives: int = 0
    false_activations: int = 0
    idle_transition_s: float = 0.0
    confusion: Counter = field(default_factory=Counter)  # (true label, decided label or "none") -> count
    earliness: list = field(default_factory=list)  # completion fraction of correct dynamic decisions
    early_commits: int = 0
    early_correct: int = 0
    after_end_s: list = field(default_factory=list)  # decision stamp - gesture end, correct decisions (s)
    latency_s: list = field(default_factory=list)
    dynamic_events: int = 0
    dynamic_correct: int = 0  # dynamic gestures with a correct decision
    non_gesture_blocks: int = 0  # dynamic blocks that are no gesture (only when blocks were given)
    non_gesture_accepted: int = 0  # ... of them with a dynamic decision
    held_from_start: int = 0  # static gestures held from the start, no decision in their span: not in ``events``

    @property
    def precision(self) -> float:
        return self.true_positives / self.decisions if self.decisions else 1.0

    @property
    def recall(self) -> float:
        return self.true_positives / self.events if self.events else 1.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0

    @property
    def false_activations_per_min(self) -> float:
        return self.false_activations / (self.idle_transition_s / 60.0) if self.idle_transition_s else 0.0

    def summary(self) -> dict:
        """Plain numbers (for printing or JSON)."""
        def pct(values, q):
            return float(np.percentile(values, q)) if len(values) else float("nan")

        return {
            "events": self.events, "decisions": self.decisions, "true_positives": self.true_positives,
            "precision": self.precision, "recall": self.recall, "f1": self.f1,
            "false_activations": self.false_activations, "idle_transition_min": self.idle_transition_s / 60.0,
            "false_activations_per_10min": 10 * self.false_activations_per_min,
            "early_commits": self.early_commits,
            "dynamic_events": self.dynamic_events, "dynamic_correct": self.dynamic_correct,
            "dynamic_correct_fraction": self.dynamic_correct / self.dynamic_events if self.dynamic_events
            else float("nan"),
            "non_gesture_blocks": self.non_gesture_blocks, "non_gesture_accepted": self.non_gesture_accepted,
            "held_from_start": self.held_from_start,
            "non_gesture_accepted_fraction": self.non_gesture_accepted / self.non_gesture_blocks
            if self.non_gesture_blocks else float("nan"),
            "early_correct_fraction": self.early_correct / self.early_commits if self.early_commits else float("nan"),
            "earliness_median": pct(self.earliness, 50),
            "after_end_s_median": pct(self.after_end_s, 50),
            "latency_ms_p50": 1e3 * pct(self.latency_s, 50), "latency_ms_p99": 1e3 * pct(self.latency_s, 99),
            "confusion": {f"{t}->{p}": n for (t, p), n in sorted(self.confusion.items())},
        }

    def merge(self, other: "StreamScore") -> "StreamScore":
        """Pool two streams' results."""
        out = StreamScore()
        for name in ("events", "decisions", "true_positives", "false_activations", "idle_transition_s",
                     "early_commits", "early_correct", "dynamic_events", "dynamic_correct", "non_gesture_blocks",
                     "non_gesture_accepted", "held_from_start"):
            setattr(out, name, getattr(self, name) + getattr(other, name))
        out.confusion = self.confusion + other.confusion
        for name in ("earliness", "after_end_s", "latency_s"):
            setattr(out, name, getattr(self, name) + getattr(other, name))
        return out


def idle_transition_seconds(truth_stamps_ns, phase) -> float:
    """Time spent in IDLE or TRANSITION frames (each frame counts its spacing to the next)."""
    stamps = np.asarray(truth_stamps_ns, dtype=np.int64)
    phase = np.asarray(phase)
    if len(stamps) < 2:
        return 0.0
    dt = np.diff(stamps) * 1e-9
    dt = np.r_[dt, np.median(dt)]
    return float(np.sum(dt[(phase == IDLE) | (phase == TRANSITION)]))


def block_truth(gesture_index, phase, label, block: slice) -> str | None:
    """Ground truth of the frames ``block`` of a stream: a DG label, `NON_GESTURE`, or None if ambiguous.

    ``gesture_index``, ``phase``, ``label``: the per-frame truth (`FrameTruth` fields) of the stream's frames.
    """
    gesture_index, phase = np.asarray(gesture_index), np.asarray(phase)
    dynamic = phase == DYNAMIC
    coverage = sorted(((np.sum(dynamic[block] & (gesture_index[block] == g)) / np.sum(dynamic & (gesture_index == g)),
                        int(g)) for g in np.unique(gesture_index[dynamic])), reverse=True)
    if not coverage or coverage[0][0] < NG_COVERAGE:
        return NON_GESTURE
    if coverage[0][0] < DG_COVERAGE or (len(coverage) > 1 and coverage[1][0] >= NG_COVERAGE):
        return None
    return str(label[np.flatnonzero(dynamic & (gesture_index == coverage[0][1]))[0]])


def stream_blocks(segment_events, frame_stamps_ns, truth_stamps_ns, truth) -> list[tuple[int, str | None]]:
    """(segment id, `block_truth`) of every ended dynamic block among ``segment_events`` (SegmentEventData).

    ``frame_stamps_ns``: the stamps of the frames the segmentation was given (fused frames);
    ``truth``: the stream's `FrameTruth`, one entry per ``truth_stamps_ns``.
    """
    from gesture_hri.online.segmentation import DYNAMIC_END

    frames = np.asarray(frame_stamps_ns, dtype=np.int64)
    truth_of = np.clip(np.searchsorted(np.asarray(truth_stamps_ns, dtype=np.int64), frames), 0,
                       len(truth_stamps_ns) - 1)
    gi, ph, lab = truth.gesture_index[truth_of], truth.phase[truth_of], truth.label[truth_of]
    out = []
    for e in segment_events:
        if e.event == DYNAMIC_END:
            first = int(np.searchsorted(frames, e.start_stamp_ns))
            out.append((e.segment_id, block_truth(gi, ph, lab, slice(first, first + e.length))))
    return out


def held_from_start(events, truth_stamps_ns, phase) -> set[int]:
    """Indices of the static ``events`` (sorted by start) before which the stream has only idle frames."""
    stamps, phase = np.asarray(truth_stamps_ns, dtype=np.int64), np.asarray(phase)
    moved = stamps[phase != IDLE]
    held = set()
    for i, e in enumerate(events):
        if e.kind == "static" and not np.any(moved < e.start_stamp - _JITTER_SLACK_NS):
            held.add(i)
    return held


def score_stream(decisions, events, truth_stamps_ns, phase, tolerance_s: float = 1.0, blocks=None) -> StreamScore:
    """Match ``decisions`` (ScoredDecision) with ``events`` (GestureEvent) and score them.

    With ``blocks`` (`stream_blocks`) and the decisions' segment ids, the non-gesture
    blocks and those accepted as a dynamic gesture are counted too.
    """
    events = sorted(events, key=lambda e: e.start_stamp)
    tol = int(tolerance_s * 1e9)
    starts = np.array([e.start_stamp for e in events], dtype=np.int64)
    ends = np.array([e.end_stamp for e in events], dtype=np.int64)
    score = StreamScore(events=len(events), decisions=len(decisions),
                        idle_transition_s=idle_transition_seconds(truth_stamps_ns, phase))
    matched = [False] * len(events)
    touched = [False] * len(events)  # a decision fell in the gesture's span (right or wrong)
    for d in sorted(decisions, key=lambda d: d.stamp_ns):
        if d.early:
            score.early_commits += 1
        near = np.flatnonzero((starts <= d.stamp_ns) & (d.stamp_ns <= ends + tol))
        same = [i for i in near if events[i].label[:2] == d.label[:2]]
        hit = same[-1] if same else (near[-1] if len(near) else None)
        if hit is None:
            score.false_activations += 1
            score.confusion[(NONE, d.label)] += 1
            continue
        event = events[hit]
        touched[hit] = True
        if d.label == event.label and not matched[hit]:
            matched[hit] = True
            score.true_positives += 1
            score.confusion[(event.label, d.label)] += 1
            if not np.isnan(d.latency_s):
                score.latency_s.append(d.latency_s)
            if event.kind == "dynamic":
                span = max(event.end_stamp - event.start_stamp, 1)
                score.earliness.append(min((d.stamp_ns - event.start_stamp) / span, 1.0) if d.early else 1.0)
                score.after_end_s.append((d.stamp_ns - event.end_stamp) * 1e-9)
                score.early_correct += int(d.early)
        else:
            score.confusion[(event.label, d.label)] += 1
    held = held_from_start(events, truth_stamps_ns, phase)
    for i, (event, ok) in enumerate(zip(events, matched)):
        if not touched[i] and i in held:
            score.events -= 1
            score.held_from_start += 1
            continue
        if not touched[i]:  # no decision in its span (one decided wrong is in the confusion already)
            score.confusion[(event.label, NONE)] += 1
        if event.kind == "dynamic":
            score.dynamic_events += 1
            score.dynamic_correct += int(ok)
    if blocks is not None:
        decided = {d.segment_id for d in decisions if not d.label.startswith("SG")}  # dynamic decisions
        non_gesture = [sid for sid, truth in blocks if truth == NON_GESTURE]
        score.non_gesture_blocks = len(non_gesture)
        score.non_gesture_accepted = sum(sid in decided for sid in non_gesture)
    return score


def stratified_interval(groups, statistic, confidence: float = 0.95, n_resamples: int = 2000,
                        seed: int = 0) -> tuple[float, float]:
    """(low, high) percentile-bootstrap interval of ``statistic(items)`` over the items of ``groups``.

    Each group (e.g. one user's streams) is resampled with replacement on its own, so every
    resample keeps the groups' sizes; ``statistic`` gets the resampled items as one list (e.g.
    pooled counts over streams). What varies is which streams were drawn: the users and models
    are held fixed, so the interval is the spread of the streams' gestures, not of new users
    (and with a few items per group a percentile interval is somewhat too narrow). Seeded: the
    same groups give the same interval. (nan, nan) when no group has two items to resample.
    """
    groups = [list(g) for g in groups]
    if not groups or any(len(g) == 0 for g in groups):
        raise ValueError("stratified_interval: every group needs at least one item")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"stratified_interval: confidence {confidence} is not in (0, 1)")
    varied = [g for g in groups if len(g) > 1]  # a group of one item is the same in every resample
    fixed = [item for g in groups if len(g) == 1 for item in g]
    if not varied:
        return float("nan"), float("nan")

    def pooled_statistic(*drawn):
        return statistic(fixed + [g[int(i)] for g, ix in zip(varied, drawn) for i in ix])

    result = stats.bootstrap([np.arange(len(g)) for g in varied], pooled_statistic, vectorized=False,
                             n_resamples=n_resamples, confidence_level=confidence, method="percentile",
                             random_state=seed)
    return float(result.confidence_interval.low), float(result.confidence_interval.high)
