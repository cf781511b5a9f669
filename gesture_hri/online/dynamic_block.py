"""Online classification of a dynamic block from its first frame, although its start is detected late.

The segmentation reports DYNAMIC_START some frames after the block's first frame
(the motion window's delay plus the debounce). A ring buffer of recent frames
lets the classifier step through the block from its first frame (``start_stamp``)
at the start event, then one incremental step per new frame (cost independent of
the gesture length) until DYNAMIC_END, where the complete block is also
classified by the full-gesture model. The block's final scores are the weighted
geometric mean of the full-gesture model's and the online model's scores after the
block's last frame (``online_weight``; 0: the full-gesture model alone): the two
models err on different blocks of unseen performers, and together they decide more
of them correctly than either (docs/online.md, "Final scores"). The full-gesture
scores are the mean over crops of the block that leave out its first ``lead_crops``
frames (0, 15, 30, 45): a block starts where the hand leaves the previous pose, and
how long that lead-in lasts varies (docs/online.md, "Lead crops").

Movement epenthesis (the hand moving from one gesture to the next) also forms
dynamic blocks. It is short-range: scores are given only once the hand has moved
``min_excursion_cm`` away from the block's first position, so a block that never
does (a transition) is never classified, online or at its end. Frames without
tracker data (NaN) are never given to a model; malformed frames (see
:func:`gesture_hri.fusion.fused_frame_problem`) and frames stamped out of order are
dropped and counted by cause, and so are frames stamped beyond ``max_future`` of the
clock (a run of rejected stamps resynchronises the stream:
:class:`gesture_hri.stamp_gate.StampGate`).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from gesture_hri import channels
from gesture_hri.fusion import fused_frame_problem
from gesture_hri.online.motion_span import motion_span
from gesture_hri.recognition.deployed import LEAD_CROP_MIN_FRAMES
from gesture_hri.recognition.score_blend import geometric_blend
from gesture_hri.stamp_gate import REJECTED, RESYNC, StampGate


@dataclass(frozen=True)
class BlockScores:
    """Scores of an open or finished block (the fields of GestureScores, kind DYNAMIC)."""

    segment_id: int
    stamp_ns: int  # newest frame used
    proba: np.ndarray
    elapsed_frames: int
    final: bool
    pause: bool = False  # the block's final scores as it would end at a pause of its motion


BUFFER_FRAMES = 64  # recent frames kept to step a block from its first frame (> the start event's lag)
MIN_EXCURSION_CM = 6.5  # cm the hand must move from a block's start before it is scored
# A block becomes a training sample (a segmented training block, an enrolment session's non-gesture sample) only
# once it moved this far (or min_excursion_cm, where that is larger): models trained on the smaller blocks too took
# more of the users' gestures for non-gestures (docs/online.md, "Transition rejection").
TRAINING_MIN_EXCURSION_CM = 8.0
ONLINE_WEIGHT = 0.25  # weight of the online model in a block's final scores (docs/recognition.md, "Extra trees for dg_full")
LEAD_CROPS = (0, 15, 30, 45)  # frames left out of a block's start, per crop the full-gesture model scores
MOTION_CROP = False  # the full-gesture model scores the block's motion span (`motion_span`) instead of the block


def excursion_cm(frames) -> float:
    """How far (cm) the wrist got from a block's first position (the ``min_excursion_cm`` test)."""
    position = np.asarray(frames)[:, channels.POSITION]
    return float(np.max(np.linalg.norm(position - position[0], axis=1))) if len(position) else 0.0


def training_excursion_cm(min_excursion_cm: float) -> float:
    """How far a block must move to be a training sample, ``min_excursion_cm`` being the live classifier's."""
    return max(float(min_excursion_cm), TRAINING_MIN_EXCURSION_CM)


def lead_crops_of(value) -> tuple[int, ...]:
    """``value`` (a frame count or a list of them) as lead crops; ValueError unless one or more counts >= 0."""
    crops = tuple(int(k) for k in np.atleast_1d(value))
    if not crops or min(crops) < 0:
        raise ValueError(f"lead_crops must be one or more frame counts >= 0, got {list(crops)}")
    return crops


def shipped_block_settings() -> dict:
    """The dg_classifier's block settings (buffer_frames, min_excursion_cm, online_weight, lead_crops, motion_crop) of
    the shipped params/dg_classifier.yaml, the node's defaults where the file sets none: what the offline tools run
    with."""
    from gesture_hri.online.params_file import read_node_parameters, shipped_params_file

    values = read_node_parameters(shipped_params_file("dg_classifier.yaml"), "dg_classifier")
    return {"buffer_frames": int(values.get("buffer_frames", BUFFER_FRAMES)),
            "min_excursion_cm": float(values.get("min_excursion_cm", MIN_EXCURSION_CM)),
            "online_weight": float(values.get("final_online_weight", ONLINE_WEIGHT)),
            "lead_crops": lead_crops_of(values.get("full_lead_crops", LEAD_CROPS)),
            "motion_crop": bool(values.get("full_motion_crop", MOTION_CROP))}


class DynamicBlockClassifier:
    """Drives ``models`` (a `DeployedModels`) over the frames of dynamic blocks.

    Frames arrive with `add_frame` (any order relative to the events, by stamp);
    `start`, `end` and `abort` follow the segment events.
    """

    def __init__(self, models, buffer_frames: int = BUFFER_FRAMES, min_excursion_cm: float = MIN_EXCURSION_CM,
                 online_weight: float = ONLINE_WEIGHT, lead_crops=LEAD_CROPS, motion_crop: bool = MOTION_CROP):
        if buffer_frames < 1:
            raise ValueError(f"buffer_frames must be >= 1, got {buffer_frames}")
        if not min_excursion_cm >= 0:
            raise ValueError(f"min_excursion_cm must be >= 0, got {min_excursion_cm}")
        if not 0.0 <= online_weight <= 1.0:
            raise ValueError(f"online_weight must be in [0, 1], got {online_weight}")
        self.lead_crops = lead_crops_of(lead_crops)
        self.motion_crop = bool(motion_crop)
        self.min_excursion_cm = float(min_excursion_cm)
        self.online_weight = float(online_weight)
        self.excursion_cm = 0.0
        self.models = models
        self._ring: deque[tuple[int, np.ndarray]] = deque(maxlen=int(buffer_frames))
        self.segment_id: int | None = None
        self._state = None
        self._frames: list[tuple[int, np.ndarray]] = []
        self._online: list[np.ndarray] = []  # the online model's scores after each of the block's frames
        self._ahead: tuple[int, np.ndarray] | None = None  # (length, final scores) classified at a pause
        self._start_ns = 0
        self._stamps = StampGate()
        self.last_drop: str | None = None  # why the latest frame was dropped (None: it was not)
        self.counters = {"blocks": 0, "steps": 0, "invalid_frames": 0, "start_not_buffered": 0, "aborted": 0,
                         "below_excursion": 0, "classified_ahead": 0, "ahead_used": 0}

    @property
    def open(self) -> bool:
        return self.segment_id is not None

    def add_frame(self, stamp_ns: int, frame, now_ns: int | None = None) -> BlockScores | None:
        """Buffer a frame received at clock time ``now_ns`` (None: stamps are not checked against a clock);
        while a block is open, step it and return the block's scores so far."""
        frame = np.asarray(frame, dtype=np.float64)
        self.last_drop = None
        problem = fused_frame_problem(frame)
        if problem is not None:
            return self._drop(problem)
        if not np.all(np.isfinite(frame)):
            self.counters["invalid_frames"] += 1
            return None
        stamp_ns = int(stamp_ns)
        verdict = self._stamps.admit(stamp_ns, now_ns)
        if verdict in REJECTED:
            return self._drop(verdict)
        if verdict == RESYNC:  # the buffered frames belong to the old time line
            self.counters[RESYNC] = self.counters.get(RESYNC, 0) + 1
            self._ring.clear()
        self._ring.append((stamp_ns, frame))
        if self.open and stamp_ns >= self._start_ns:
            return self._step(stamp_ns, frame)
        return None

    def _drop(self, cause: str) -> None:
        self.counters[cause] = self.counters.get(cause, 0) + 1
        self.last_drop = cause
        return None

    def start(self, segment_id: int, start_stamp_ns: int) -> BlockScores | None:
        """Open block ``segment_id`` at its first frame; step the buffered frames from there."""
        self._close()  # a block still open (its end was missed) is dropped
        self.segment_id, self._start_ns = int(segment_id), int(start_stamp_ns)
        self._state = self.models.dynamic_start()
        self.counters["blocks"] += 1
        if self._ring and self._ring[0][0] > self._start_ns:
            self.counters["start_not_buffered"] += 1
        scores = None
        for stamp, frame in list(self._ring):
            if stamp >= self._start_ns:
                scores = self._step(stamp, frame)
        return scores

    def pause(self, segment_id: int, length: int) -> BlockScores | None:
        """The open block's motion stopped: classify its first ``length`` frames now and return those scores (a
        decision may take them at once); `end` with the same length (the hand stayed still) gives the same
        numbers without computing them again. None: not this block, frames missing, or too small so far."""
        length = max(int(length), 1)
        if self.segment_id != int(segment_id) or len(self._frames) < length \
                or self.excursion_cm < self.min_excursion_cm:
            return None  # `end` decides
        self._ahead = (length, self._final_scores(length))
        self.counters["classified_ahead"] += 1
        return BlockScores(int(segment_id), self._frames[length - 1][0], self._ahead[1], length, False, pause=True)

    def end(self, segment_id: int, length: int) -> BlockScores | None:
        """Close the block: full-gesture scores of its first ``length`` frames (None if not open)."""
        if self.segment_id != int(segment_id) or not self._frames:
            self._close()
            return None
        if self.excursion_cm < self.min_excursion_cm:
            self.counters["below_excursion"] += 1
            self._close()
            return None
        n = min(max(int(length), 1), len(self._frames))
        if self._ahead is not None and self._ahead[0] == n:
            proba = self._ahead[1]
            self.counters["ahead_used"] += 1
        else:
            proba = self._final_scores(n)
        # elapsed: the segmentation's length (the decision's min_final_frames), also where frames were missed here
        scores = BlockScores(int(segment_id), self._frames[n - 1][0], proba, max(int(length), 1), True)
        self._close()
        return scores

    def _final_scores(self, n: int) -> np.ndarray:
        """The final scores of the block's first ``n`` frames: the full-gesture model's, fused with the online's."""
        block = np.stack([f for _, f in self._frames[:n]])
        if self.motion_crop:  # the gesture's fast movement, without the slow lead-in or what follows its end
            block = block[motion_span(block, min_frames=LEAD_CROP_MIN_FRAMES)]
        proba = self.models.classify_full(block, self.lead_crops)
        if self.online_weight > 0.0:
            proba = geometric_blend(proba, self._online[n - 1], self.online_weight)
        return proba

    def abort(self, segment_id: int) -> None:
        """Drop the open block without classifying it."""
        if self.segment_id == int(segment_id):
            self.counters["aborted"] += 1
            self._close()

    def _step(self, stamp_ns: int, frame) -> BlockScores | None:
        proba = self.models.dynamic_step(self._state, frame)
        self._frames.append((stamp_ns, frame))
        self._online.append(proba)
        self.counters["steps"] += 1
        moved = float(np.linalg.norm(frame[channels.POSITION] - self._frames[0][1][channels.POSITION]))
        self.excursion_cm = max(self.excursion_cm, moved)
        if self.excursion_cm < self.min_excursion_cm:
            return None
        return BlockScores(self.segment_id, stamp_ns, proba, len(self._frames), False)

    def _close(self):
        self.segment_id, self._state, self._frames, self._online = None, None, [], []
        self._ahead = None
        self.excursion_cm = 0.0
