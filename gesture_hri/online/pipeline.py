"""The recognition graph's logic in one process: segmentation -> SG / DG classifiers -> decision.

The nodes run the same pieces (`Segmenter`, `DynamicBlockClassifier`,
`DecisionStage`) connected by topics; this synchronous version runs them on an
offline fused stream, for calibration checks, tests and the offline benchmark.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gesture_hri.online.decision import DYNAMIC as KIND_DYNAMIC, STATIC as KIND_STATIC, DecisionParams
from gesture_hri.online.decision_stage import DecisionStage
from gesture_hri.online.dynamic_block import (BUFFER_FRAMES, LEAD_CROPS, MIN_EXCURSION_CM, MOTION_CROP, ONLINE_WEIGHT,
                                            DynamicBlockClassifier)
from gesture_hri.online.segmentation import (DYNAMIC_ABORT, DYNAMIC_END, DYNAMIC_NOISE, DYNAMIC_START, STATIC_SAMPLE,
                                             SegmentationParams, Segmenter)


@dataclass
class PipelineRun:
    """What the pipeline produced on a stream."""

    decisions: list = field(default_factory=list)  # Decision
    processing_s: list = field(default_factory=list)  # per decision: compute time from its frame's arrival
    events: list = field(default_factory=list)  # SegmentEventData
    states: list = field(default_factory=list)  # (stamp_ns, state) per measured frame
    scores: list = field(default_factory=list)  # ScoreInput: every valid classifier output given to the stage
    dropped: dict = field(default_factory=dict)  # invalid classifier outputs by cause (DecisionStage.dropped)
    trace: list = field(default_factory=list)  # with run(record_trace=True): the stage's inputs in order,
    #       ("event", kind, segment, pose_change, stamp_ns), ("score", ScoreInput), ("tick", stamp_ns): replayed
    #       by decision calibration


class OnlineRecognizer:
    """Segmenter + classifiers + decision stage over a stream of fused frames."""

    def __init__(self, models, segmentation: SegmentationParams | None = None,
                 decision: DecisionParams | None = None, buffer_frames: int = BUFFER_FRAMES,
                 min_excursion_cm: float = MIN_EXCURSION_CM, online_weight: float = ONLINE_WEIGHT,
                 lead_crops=LEAD_CROPS, motion_crop: bool = MOTION_CROP):
        self.models = models
        self.segmenter = Segmenter(segmentation)
        self.dynamic = DynamicBlockClassifier(models, buffer_frames, min_excursion_cm, online_weight, lead_crops,
                                              motion_crop)
        self.stage = DecisionStage(decision)
        self._trace = _ignore  # where `step` puts the stage's inputs (`run(record_trace=True)`: PipelineRun.trace)

    def run(self, stamps_ns, frames, record_trace: bool = False) -> PipelineRun:
        """Process every frame in order; see `PipelineRun`."""
        out = PipelineRun()
        self._trace = out.trace.append if record_trace else _ignore
        for stamp, frame in zip(np.asarray(stamps_ns, dtype=np.int64), np.asarray(frames, dtype=np.float64)):
            t0 = time.perf_counter()
            decisions = self.step(int(stamp), frame, out)
            if decisions:
                elapsed = time.perf_counter() - t0
                out.decisions.extend(decisions)
                out.processing_s.extend([elapsed] * len(decisions))
        out.dropped = dict(self.stage.dropped)
        return out

    def step(self, stamp_ns: int, frame, out: PipelineRun) -> list:
        """One fused frame through segmentation, classifiers and the stage, in the order the nodes' topics give."""
        names_s, names_d = self.models.static_class_names, self.models.dynamic_class_names
        stage, decisions = self.stage, []

        def give(kind, segment_id, proba, names, elapsed_frames, final, pause=False):
            score = stage.check(kind, segment_id, proba, names, stamp_ns, elapsed_frames, final, pause)
            if score is not None:
                self._trace(("score", score))
                if score.proba.size:  # the record of classifier outputs (decision calibration)
                    out.scores.append(score)
                decisions.extend(stage.apply(score))

        result = self.segmenter.process(stamp_ns, frame)
        if result.measure is not None:
            out.states.append((result.stamp_ns, result.state))
        scores = self.dynamic.add_frame(stamp_ns, frame)
        for event in result.events:
            out.events.append(event)
            self._trace(("event", event.event, event.segment_id, event.pose_change, event.stamp_ns))
            decisions.extend(stage.segment_event(event.event, event.segment_id, event.pose_change, event.stamp_ns))
            if event.event == DYNAMIC_START:
                scores = self.dynamic.start(event.segment_id, event.start_stamp_ns)
            elif event.event == DYNAMIC_END:
                final = self.dynamic.end(event.segment_id, event.length)
                proba = np.zeros(0) if final is None else final.proba  # as dg_classifier announces it unscored
                give(KIND_DYNAMIC, event.segment_id, proba, names_d, event.length if final is None
                     else final.elapsed_frames, True)
                scores = None
            elif event.event in (DYNAMIC_ABORT, DYNAMIC_NOISE):
                self.dynamic.abort(event.segment_id)
                scores = None
            elif event.event == STATIC_SAMPLE:
                give(KIND_STATIC, event.segment_id, self.models.classify_static(event.frame), names_s, 1, False)
        if scores is not None:
            give(KIND_DYNAMIC, scores.segment_id, scores.proba, names_d, scores.elapsed_frames, False)
        if result.pause is not None:  # after the frame's events and online scores (live the topics' order may vary)
            ahead = self.dynamic.pause(result.pause.segment_id, result.pause.length)
            if ahead is not None:
                give(KIND_DYNAMIC, ahead.segment_id, ahead.proba, names_d, ahead.elapsed_frames, False, pause=True)
        if result.measure is not None:  # the motion state: the stream's clock, as the decision node's
            self._trace(("tick", result.stamp_ns))
            decisions.extend(stage.tick(result.stamp_ns))
        return decisions


def _ignore(item) -> None:
    """What `OnlineRecognizer.run` does with the stage's inputs when no trace is recorded."""
