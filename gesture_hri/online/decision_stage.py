"""The decision stage: the rule of `decision.py` fed with segment events, classifier scores and the stream's clock.

One implementation for the decision node and the offline pipeline (`OnlineRecognizer`),
so offline scores are the live behaviour. Inputs, in any order the topics deliver them:

- `segment_event`: block starts, ends, aborts and noise blocks (the motion check, `MotionGate`);
- `scores`: one classifier output (static sample or dynamic block), checked first:
  an invalid one (names and scores of different lengths, empty, NaN or out of
  [0, 1], duplicate or unknown class names, unknown kind) is dropped and counted
  by cause, and `report(cause, message)` is called;
- `tick`: the stream's clock (newest motion-state stamp), which times the end-pose dwell
  (a tick that jumps more than ``MAX_CLOCK_STEP_S`` is dropped until the stream confirms it);
- `expire`: wall-clock time, driven by the node's timer; ends the settle wait below.

The settle wait: a static sample that ends block k waits for block k's outcome
(its final scores, accepted, rejected or unscored, or its abort), since that
outcome says whether the sample needs the end-pose dwell. Offline the outcome of
a block always comes before its sample, so nothing waits; live it is the
full-gesture classification's few ms, or ``settle_timeout_s`` if dg_classifier
is down (the sample then gets the dwell: the block may have been a gesture).

The dwell: a sample that needs it (`DecisionRule.needs_dwell`) is decided once the
stream clock is ``end_pose_dwell_s`` past its stamp, and dropped if a new block
starts first (the hand moved on; put back, with the scores that came while it was
open, if that block ends as the motion measures' noise: DYNAMIC_NOISE). Its
STATIC_SAMPLE event's ``pose_change`` says whether it is a new hand shape (no dwell
after a rejected block); live the event comes before the sample's scores, and a
sample whose scores came first is decided when it does.
"""
from __future__ import annotations

import math
from collections import Counter

import numpy as np

from gesture_hri.data.uc2017 import DG_CLASS_NAMES, NON_GESTURE, SG_CLASS_NAMES
from gesture_hri.online.decision import DYNAMIC, STATIC, DecisionParams, DecisionRule, MotionGate, ScoreInput
from gesture_hri.online.segmentation import (DYNAMIC_ABORT, DYNAMIC_END, DYNAMIC_NOISE, DYNAMIC_PAUSE, DYNAMIC_START,
                                             STATIC_SAMPLE)

STATIC_LABELS = SG_CLASS_NAMES
DYNAMIC_LABELS = DG_CLASS_NAMES + (NON_GESTURE,)
PROBA_TOLERANCE = 1e-3  # float32 scores may stray this far outside [0, 1]
MAX_CLOCK_STEP_S = 1.0  # a clock tick further than this from the clock is suspect (motion states come every 10 ms)
RESYNC_TICKS = 5  # consecutive suspect ticks that agree with each other reset the clock


class DecisionStage:
    """Decides gestures from segment events, scores and clock ticks (see the module docstring)."""

    def __init__(self, params: DecisionParams | None = None, settle_timeout_s: float = 0.3,
                 static_labels=STATIC_LABELS, dynamic_labels=DYNAMIC_LABELS, report=None):
        if not 0.0 <= settle_timeout_s < math.inf:
            raise ValueError(f"settle_timeout_s must be >= 0, got {settle_timeout_s!r}")
        self.rule = DecisionRule(params)
        self.gate = MotionGate()
        self.settle_timeout_s = float(settle_timeout_s)
        self.labels = {STATIC: frozenset(static_labels), DYNAMIC: frozenset(dynamic_labels)}
        self.report = report or (lambda cause, message: None)
        self.dropped: Counter = Counter()  # invalid inputs by cause
        self.settle_timeouts = 0
        self.clock_ns = 0  # the stream's clock: newest tick
        self._jump: list[int] = []  # consecutive ticks far from the clock
        self._waiting: dict[int, tuple[ScoreInput, float]] = {}  # segment -> (static sample, wall-clock deadline)
        self._dwelling: dict[int, ScoreInput] = {}  # segment -> static sample waiting out the dwell
        # (block, waiting, dwelling, static scores) that the open block's start set aside, or that came while it
        # was open: put back if it ends as noise (DYNAMIC_NOISE)
        self._set_aside: tuple[int, dict, dict, list] | None = None

    @property
    def params(self) -> DecisionParams:
        return self.rule.params

    @params.setter
    def params(self, value: DecisionParams) -> None:
        self.rule.params = value

    def segment_event(self, event: int, segment_id: int, pose_change: float = 0.0, stamp_ns: int | None = None
                      ) -> list:
        """A segment event stamped ``stamp_ns``. A STATIC_SAMPLE's scores come by `scores` (with its stamp); its
        ``pose_change`` says whether it needs the end-pose dwell (`DecisionRule.static_sample`): its scores, if
        they came first and wait out the dwell, are decided at once when it needs none. A sample of the same
        segment still dwelling from an earlier stamp is dropped (the hand moved and came to rest again: after a
        dropout the segmentation takes such a rest with the last block's id). ``stamp_ns`` None: the event
        is taken as the dwelling sample's own."""
        segment_id = int(segment_id)
        if event == DYNAMIC_START:
            if self.gate.event(True, segment_id):
                self.report("restart", f"segment ids restarted at {segment_id} (segmentation restarted?)")
                self.reset()
                self.gate.event(True, segment_id)
            # the hand moved on: samples before this block can no longer be decided (set aside until the block
            # turns out to be more than noise)
            self._set_aside = (segment_id, {k: w for k, w in self._waiting.items() if not self.gate.static_ok(k)},
                               {k: s for k, s in self._dwelling.items() if not self.gate.static_ok(k)}, [])
            self._waiting = {k: w for k, w in self._waiting.items() if self.gate.static_ok(k)}
            self._dwelling = {k: s for k, s in self._dwelling.items() if self.gate.static_ok(k)}
        elif event in (DYNAMIC_END, DYNAMIC_ABORT):
            self.gate.event(False, segment_id)
            self._set_aside = None
            if event == DYNAMIC_ABORT:
                self.rule.abort(segment_id)
                return self._settle(segment_id)
        elif event == DYNAMIC_NOISE:  # the block never was: what its start set aside stands again
            self.gate.forget(segment_id)
            self.rule.abort(segment_id)
            decisions, set_aside, self._set_aside = [], self._set_aside, None
            if set_aside is not None and set_aside[0] == segment_id:
                self._waiting.update(set_aside[1])
                self._dwelling.update(set_aside[2])
                for k in set_aside[1]:  # their blocks' outcomes may have come meanwhile
                    if self.rule.dynamic_settled(k):
                        decisions += self._settle(k)
                for score in set_aside[3]:
                    decisions += self.apply(score)
            return decisions + (self.tick(self.clock_ns) if self._dwelling else [])
        elif event == STATIC_SAMPLE:
            self.rule.static_sample(segment_id, pose_change)
            # samples before it that a noise block left waiting: the hand moved since (a rest after a dropout)
            self._waiting = {k: w for k, w in self._waiting.items() if k >= segment_id}
            self._dwelling = {k: s for k, s in self._dwelling.items() if k >= segment_id}
            dwelling = self._dwelling.get(segment_id)
            if dwelling is not None and stamp_ns is not None and dwelling.stamp_ns != int(stamp_ns):
                del self._dwelling[segment_id]  # an earlier rest of this segment: the hand moved on from it
            elif (dwelling is not None and self.rule.dynamic_settled(segment_id)
                  and not self.rule.needs_dwell(segment_id)):  # its scores came first
                del self._dwelling[segment_id]
                return self._decide_static(dwelling)
        elif event != DYNAMIC_PAUSE:  # (a pause is the DG classifier's hint)
            self.drop("bad_event", f"segment event {event!r} unknown")
        return []

    def scores(self, kind: int, segment_id: int, proba, class_names, stamp_ns: int, elapsed_frames: int = 1,
               final: bool = False, now: float | None = None, pause: bool = False) -> list:
        """One classifier output; ``now`` (wall-clock s) starts a settle wait's timeout (None: no timeout)."""
        score = self.check(kind, segment_id, proba, class_names, stamp_ns, elapsed_frames, final, pause)
        return [] if score is None else self.apply(score, now)

    def apply(self, score: ScoreInput, now: float | None = None) -> list:
        """A classifier output that passed `check`."""
        k = score.segment_id
        if score.kind == DYNAMIC:
            if score.final and score.proba.size == 0:
                self.rule.block_unscored(k)
                decisions = []
            else:
                d = self.rule.apply(score)
                decisions = [d] if d is not None else []
            if self.rule.dynamic_settled(k):
                decisions += self._settle(k)
            return decisions
        if self._set_aside is not None and k < self._set_aside[0]:  # came while a later block is open
            self._set_aside[3].append(score)
            return []
        if k >= 1 and self.gate.last_started == k and not self.rule.dynamic_settled(k):
            deadline = math.inf if now is None else now + self.settle_timeout_s
            self._waiting[k] = (score, deadline)  # it ends block k: wait for that block's outcome
            return []
        return self._decide_static(score)

    def check(self, kind, segment_id, proba, class_names, stamp_ns, elapsed_frames, final,
              pause: bool = False) -> ScoreInput | None:
        """The input as a `ScoreInput` (motion check from the gate), or None if it is invalid (dropped, counted)."""
        names = tuple(str(n) for n in class_names)
        proba = np.asarray(proba, dtype=np.float64).reshape(-1)
        if kind not in (STATIC, DYNAMIC):
            return self.drop("bad_kind", f"scores of kind {kind!r} (expected {STATIC} static or {DYNAMIC} dynamic)")
        what = f"{'static' if kind == STATIC else 'dynamic'} scores of segment {int(segment_id)}"
        unscored = kind == DYNAMIC and final and proba.size == 0  # a block too small to classify
        if not unscored:
            if proba.size == 0:
                return self.drop("empty", f"{what}: no scores")
            if proba.size != len(names):
                return self.drop("length_mismatch", f"{what}: {proba.size} scores for {len(names)} class names")
            if not np.all(np.isfinite(proba)):
                return self.drop("not_finite", f"{what}: non-finite scores")
            if np.any(proba < -PROBA_TOLERANCE) or np.any(proba > 1 + PROBA_TOLERANCE):
                return self.drop("out_of_range", f"{what}: scores outside [0, 1]")
            if len(set(names)) != len(names):
                return self.drop("duplicate_label", f"{what}: duplicate class names")
            unknown = sorted(set(names) - self.labels[kind])
            if unknown:
                return self.drop("unknown_label", f"{what}: unknown class names {unknown[:3]}")
        pause = bool(pause) and kind == DYNAMIC and not final
        if kind == STATIC:
            motion_ok = self.gate.static_ok(segment_id)
        elif pause:  # a pause of the latest block started (its END may have come first), not of an unknown one
            motion_ok = self.gate.last_started == int(segment_id)
        else:
            motion_ok = final or self.gate.dynamic_ok(segment_id)
        return ScoreInput(kind, int(segment_id), proba, names, int(stamp_ns), int(elapsed_frames), bool(final),
                          motion_ok, pause)

    def drop(self, cause: str, message: str) -> None:
        """Count an invalid input by ``cause`` and report it; returns None."""
        self.dropped[cause] += 1
        self.report(cause, f"dropped {message} ({self.dropped[cause]} {cause} so far)")
        return None

    def tick(self, stream_ns: int) -> list:
        """The stream's clock advanced to ``stream_ns``: decide the samples that have been held for the dwell.

        A tick more than ``MAX_CLOCK_STEP_S`` away from the clock (a stamp from the future or the past) is dropped
        (cause ``clock_jump``): it must not complete a dwell at once, nor hold every later one. ``RESYNC_TICKS``
        consecutive ticks that go on from it (the stream really jumped: a restart, a long gap) reset the clock.
        """
        stream_ns = int(stream_ns)
        if self.clock_ns and abs(stream_ns - self.clock_ns) > MAX_CLOCK_STEP_S * 1e9:
            step = stream_ns - self._jump[-1] if self._jump else -1
            self._jump = self._jump + [stream_ns] if 0 <= step <= MAX_CLOCK_STEP_S * 1e9 else [stream_ns]
            if len(self._jump) < RESYNC_TICKS:
                self.drop("clock_jump", f"clock tick {(stream_ns - self.clock_ns) * 1e-9:+.3f} s from the stream's "
                                        f"clock (a gap in the stream, or a bad stamp) until {RESYNC_TICKS} in a row "
                                        f"confirm it")
                return []
            self.clock_ns = stream_ns  # resynchronised
        self._jump = []
        self.clock_ns = max(self.clock_ns, stream_ns)
        decisions = []
        for k, score in list(self._dwelling.items()):
            held_s = (self.clock_ns - score.stamp_ns) * 1e-9
            if not self.gate.static_ok(k):
                del self._dwelling[k]  # the hand moved on: it was only the end pose
            elif held_s >= self.rule.params.end_pose_dwell_s:
                del self._dwelling[k]
                d = self.rule.static_scores(k, score.proba, score.class_names, self.clock_ns, True, held_s)
                decisions += [d] if d is not None else []
        return decisions

    def expire(self, now: float) -> list:
        """Wall-clock time ``now`` (the clock of ``scores(now=...)``): end the settle waits that timed out."""
        decisions = []
        for k in [k for k, (_, deadline) in self._waiting.items() if deadline <= now]:
            self.settle_timeouts += 1
            self.report("settle_timeout", f"no outcome of block {k} within {self.settle_timeout_s:g} s "
                                          f"(dg_classifier down?): its static sample waits out the dwell")
            score, _ = self._waiting.pop(k)
            decisions += self._dwell_or_decide(score, needs_dwell=True)
        return decisions

    def reset(self) -> None:
        """Forget every segment (the segmentation restarted and reuses ids)."""
        self.rule.reset()
        self.gate = MotionGate()
        self.clock_ns, self._jump = 0, []
        self._waiting.clear()
        self._dwelling.clear()
        self._set_aside = None

    @property
    def pending(self) -> int:
        """Static samples waiting (for a block's outcome or out the dwell)."""
        return len(self._waiting) + len(self._dwelling)

    def _settle(self, segment_id: int) -> list:
        """The outcome of block ``segment_id`` is known: go on with the static sample waiting on it."""
        waiting = self._waiting.pop(int(segment_id), None)
        return self._decide_static(waiting[0]) if waiting is not None else []

    def _decide_static(self, score: ScoreInput) -> list:
        if self.rule.end_pose_only(score.segment_id):
            return []  # the pose an accepted dynamic gesture ended in: never a command
        return self._dwell_or_decide(score, self.rule.needs_dwell(score.segment_id))

    def _dwell_or_decide(self, score: ScoreInput, needs_dwell: bool) -> list:
        if needs_dwell and self.rule.params.end_pose_dwell_s > 0:
            self._dwelling[score.segment_id] = score
            return self.tick(self.clock_ns)
        d = self.rule.static_scores(score.segment_id, score.proba, score.class_names, score.stamp_ns,
                                    self.gate.static_ok(score.segment_id))
        return [d] if d is not None else []
