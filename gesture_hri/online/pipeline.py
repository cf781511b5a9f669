"""The recognition graph's logic in one process: segmentation -> SG / DG classifiers -> decision.

The nodes run the same pieces (`Segmenter`, `DynamicBlockClassifier`,
`DecisionRule`) connected by topics; this synchronous version runs them on an
offline fused stream, for calibration checks, tests and the offline benchmark.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gesture_hri.online.decision import (DYNAMIC as KIND_DYNAMIC, STATIC as KIND_STATIC, DecisionParams, DecisionRule,
                                         MotionGate, ScoreInput)
from gesture_hri.online.dynamic_block import DynamicBlockClassifier
from gesture_hri.online.segmentation import (DYNAMIC_ABORT, DYNAMIC_END, DYNAMIC_START, STATIC_SAMPLE,
                                             SegmentationParams, Segmenter)


@dataclass
class PipelineRun:
    """What the pipeline produced on a stream."""

    decisions: list = field(default_factory=list)  # Decision
    processing_s: list = field(default_factory=list)  # per decision: compute time from its frame's arrival
    events: list = field(default_factory=list)  # SegmentEventData
    states: list = field(default_factory=list)  # (stamp_ns, state) per measured frame
    scores: list = field(default_factory=list)  # ScoreInput: every classifier output given to the rule


class OnlineRecognizer:
    """Segmenter + classifiers + decision rule over a stream of fused frames."""

    def __init__(self, models, segmentation: SegmentationParams | None = None,
                 decision: DecisionParams | None = None, buffer_frames: int = 64, min_excursion_cm: float = 8.0):
        self.models = models
        self.segmenter = Segmenter(segmentation)
        self.dynamic = DynamicBlockClassifier(models, buffer_frames, min_excursion_cm)
        self.rule = DecisionRule(decision)
        self.gate = MotionGate()
        self._dwelling: list[tuple[ScoreInput, int]] = []  # static samples after a dynamic gesture, waiting
        self._clock_ns = 0  # newest motion-state stamp (as the decision node's clock)

    def run(self, stamps_ns, frames) -> PipelineRun:
        """Process every frame in order; see `PipelineRun`."""
        out = PipelineRun()
        for stamp, frame in zip(np.asarray(stamps_ns, dtype=np.int64), np.asarray(frames, dtype=np.float64)):
            t0 = time.perf_counter()
            decisions = self.step(int(stamp), frame, out)
            if decisions:
                elapsed = time.perf_counter() - t0
                out.decisions.extend(decisions)
                out.processing_s.extend([elapsed] * len(decisions))
        return out

    def step(self, stamp_ns: int, frame, out: PipelineRun) -> list:
        names_s, names_d = self.models.static_class_names, self.models.dynamic_class_names
        result = self.segmenter.process(stamp_ns, frame)
        if result.measure is not None:
            out.states.append((result.stamp_ns, result.state))
            self._clock_ns = max(self._clock_ns, result.stamp_ns)
        inputs = []
        scores = self.dynamic.add_frame(stamp_ns, frame)
        for event in result.events:
            out.events.append(event)
            if event.event in (DYNAMIC_START, DYNAMIC_END, DYNAMIC_ABORT):
                self.gate.event(event.event == DYNAMIC_START, event.segment_id)
            if event.event == DYNAMIC_START:
                scores = self.dynamic.start(event.segment_id, event.start_stamp_ns)
            elif event.event == DYNAMIC_END:
                final = self.dynamic.end(event.segment_id, event.length)
                if final is None:
                    self.rule.block_unscored(event.segment_id)
                else:
                    inputs.append(ScoreInput(KIND_DYNAMIC, final.segment_id, final.proba, names_d, stamp_ns,
                                             final.elapsed_frames, True, True))
                scores = None
            elif event.event == DYNAMIC_ABORT:
                self.dynamic.abort(event.segment_id)
                self.rule.abort(event.segment_id)
                scores = None
            elif event.event == STATIC_SAMPLE:
                proba = self.models.classify_static(event.frame)
                inputs.append(ScoreInput(KIND_STATIC, event.segment_id, proba, names_s, stamp_ns, 1, False,
                                         self.gate.static_ok(event.segment_id)))
        if scores is not None:
            inputs.append(ScoreInput(KIND_DYNAMIC, scores.segment_id, scores.proba, names_d, stamp_ns,
                                     scores.elapsed_frames, False, self.gate.dynamic_ok(scores.segment_id)))
        out.scores.extend(inputs)
        decisions = self._dwelled(self._clock_ns)
        for score in inputs:
            if score.kind == KIND_STATIC and self.rule.needs_dwell(score.segment_id):
                self._dwelling.append((score, stamp_ns))
                continue
            d = self.rule.apply(score)
            if d is not None:
                decisions.append(d)
        return decisions

    def _dwelled(self, stamp_ns: int) -> list:
        """Decide the waiting static samples whose hand stayed still for the dwell; drop those that moved."""
        decisions, waiting = [], []
        for score, since_ns in self._dwelling:
            held_s = (stamp_ns - since_ns) * 1e-9
            if not self.gate.static_ok(score.segment_id):
                continue
            if held_s < self.rule.params.end_pose_dwell_s:
                waiting.append((score, since_ns))
                continue
            d = self.rule.static_scores(score.segment_id, score.proba, score.class_names, stamp_ns, True, held_s)
            if d is not None:
                decisions.append(d)
        self._dwelling = waiting
        return decisions
