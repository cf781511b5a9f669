"""Thresholded gesture decisions (the paper's output rule), with early commit of dynamic gestures.

    o = SG_t  if p(t | z) >= tau_static  and the motion is static  (m = 0)
        DG_t  if p(t | z) >= tau_dynamic and the motion is dynamic (m = 1)
        nothing otherwise

- Static scores come from a static sample; they are accepted only if the motion
  state at that sample is static.
- Per-frame online scores of an open dynamic block are accepted early when the
  same class keeps a score >= ``tau_early`` for ``early_frames`` consecutive
  frames, at least ``min_early_frames`` frames into the block, while the motion
  is dynamic (the *early commit*).
- When the hand pauses inside an open block, the block's full-gesture scores as it would
  end at the pause (``pause``) decide it there if they reach ``tau_pause`` (and
  ``tau_dynamic``; ``pause_commit``): a block that ends at the pause is decided that much
  sooner, one that runs on into the next movement (too short a rest) when its gesture
  ended. Not an early commit (``early`` false): when the block does end there, its final
  scores are the same numbers. If the hand went on (``MIN_SECOND_GESTURE_FRAMES`` or
  more) and the block's final names another gesture with p >= ``tau_pause`` (two
  gestures merged into one block by too short a rest), that is decided too: the only
  case of two dynamic decisions for one block.
- Otherwise the full-gesture (final) scores at the block's end decide with
  ``tau_dynamic``; a dynamic block is motion m = 1 by construction.
- A block's full-gesture scores (at a pause or at its end) decide only if the block has
  ``min_final_frames`` frames: a shorter one is the hand's return after a gesture, or a
  transition, and counts as rejected (the end-pose dwell applies after it, as after any
  rejected block). Not applied to the second gesture of a block decided at a pause (below:
  ``MIN_SECOND_GESTURE_FRAMES`` after the pause), nor to early commits.
- At most one decision per segment and kind (but the second gesture above); an aborted
  block gives none.
- The non-gesture class (`NON_GESTURE`, "NG": transitions, return motions, small
  adjustments) is never accepted, early or final: such a block counts as rejected.
  In a block's full-gesture scores (at a pause or its end) its score is weighted by
  ``non_gesture_weight`` and the scores renormalised before the rule takes the top class
  (`weigh_non_gesture`): a prior that trades transitions taken for gestures against
  gestures taken for transitions (1: the model's scores).
- The static sample right after a block that the dynamic classifier classified
  (accepted or rejected) may be no more than the pose that movement ended in (an
  open hand after a rejected DG is no command): it is decided only once the hand
  has stayed still for ``end_pose_dwell_s`` (`needs_dwell`; the caller waits and
  passes ``held_s``). A user who pauses briefly after a dynamic gesture and moves
  on gets no spurious static gesture; one who goes straight to a static gesture
  and holds it gets it, ``end_pose_dwell_s`` later. A block too small to be
  scored (`block_unscored`: a slight adjustment) is no gesture and costs no dwell,
  nor does, after a *rejected* block, a sample whose hand changed shape as it came
  to rest (its ``pose_change`` from the segmentation >= ``new_pose_change``,
  `static_sample`): that is a new pose, not the one the movement was made in (a
  transition into a static gesture, which the classifier took for a non-gesture
  or a weak dynamic one). After an accepted dynamic gesture the dwell always
  applies, and the sample is taken only if it is a new pose: the pose the
  accepted gesture ended in is never a command, however long it is held
  (`end_pose_only`: a resting hand after a gesture is no second command; a
  static gesture of the same hand shape needs a movement first).

The waiting itself (the settle wait for a block's outcome, the dwell on the
stream's clock) is `gesture_hri.online.decision_stage.DecisionStage`.

The motion check comes from the segmentation's events (`MotionGate`): they are
reliable and ordered, so a classifier output cannot be judged against a motion
state from another moment when the machine is loaded and topics queue up.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from gesture_hri.data.uc2017 import NON_GESTURE
from gesture_hri.field_types import check_field_types

STATIC, DYNAMIC = 0, 1  # values of GestureScores.kind / GestureDecision.kind
MIN_SECOND_GESTURE_FRAMES = 40  # frames (0.4 s at 100 Hz) a block decided at a pause must go on for before its final
#                                 may name a second gesture: a shorter movement after the pause is no gesture
# (low, high, unit) of the float parameters of `DecisionParams`, inclusive: its check and the node's descriptors
RANGES = {"tau_static": (0.0, 1.0, ""), "tau_dynamic": (0.0, 1.0, ""), "tau_early": (0.0, 1.0, ""),
          "tau_pause": (0.0, 1.0, ""),
          "end_pose_dwell_s": (0.0, 10.0, " s"), "new_pose_change": (0.0, 256.0, " raw glove units (256: never)"),
          "non_gesture_weight": (0.01, 1.0, "")}


@dataclass(frozen=True)
class DecisionParams:
    """Thresholds of the decision rule (params/decision.yaml); changeable at run time."""

    tau_static: float = 0.8
    tau_dynamic: float = 0.8
    tau_early: float = 0.9
    early_frames: int = 5
    min_early_frames: int = 10
    early_commit: bool = True
    pause_commit: bool = True  # a block classified at a pause of its motion is decided there if p >= tau_pause
    tau_pause: float = 0.8
    end_pose_dwell_s: float = 1.5
    new_pose_change: float = 40.0
    min_final_frames: int = 70  # a block's full-gesture scores decide only with this many frames (shorter: a return)
    non_gesture_weight: float = 1.0  # NG's weight in a block's full-gesture scores before the top class is taken

    def __post_init__(self):
        check_field_types(self)  # as the node's typed parameters
        for name, (low, high, unit) in RANGES.items():
            value = getattr(self, name)
            if not low <= value <= high:
                raise ValueError(f"{name} must be in [{low:g}, {high:g}]{unit}, got {value!r}")
        if self.early_frames < 1 or self.min_early_frames < 1:
            raise ValueError("early_frames and min_early_frames must be >= 1")
        if self.min_final_frames < 0:
            raise ValueError(f"min_final_frames must be >= 0, got {self.min_final_frames!r}")

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class ScoreInput:
    """One classifier output given to the rule (the fields of GestureScores, plus the motion check)."""

    kind: int  # STATIC or DYNAMIC
    segment_id: int
    proba: np.ndarray
    class_names: tuple
    stamp_ns: int
    elapsed_frames: int
    final: bool
    motion_ok: bool  # the latest motion state agrees with the kind (static / dynamic)
    pause: bool = False  # the block's full classification as it would end at a pause of its motion (dynamic only)


@dataclass(frozen=True)
class Decision:
    """An accepted gesture (the fields of gesture_hri_msgs/GestureDecision)."""

    kind: int
    label: str
    score: float
    segment_id: int
    stamp_ns: int  # the frame that triggered the decision
    early: bool = False
    elapsed_frames: int = 1


class MotionGate:
    """The rule's motion check, kept from the segmentation's segment events.

    A static sample of segment k agrees with the motion while no block after k
    has started; online scores of block k agree while block k has not ended.
    Segment ids only grow; a start with an id not above the last one means the
    segmentation restarted (`event` then returns True and the gate starts over).
    """

    def __init__(self):
        self.last_started = 0
        self.last_closed = 0
        self._highest = 0  # the highest id started: a start at or below it is a restart (`forget` keeps it)
        self._before_last = 0  # last_started before the last start (`forget`)

    def event(self, started: bool, segment_id: int) -> bool:
        """A block start (``started``) or end / abort of ``segment_id``; True if the ids restarted."""
        segment_id = int(segment_id)
        if started:
            restarted = segment_id <= self._highest
            if restarted:
                self.last_closed = 0
            self._before_last = 0 if restarted else self.last_started
            self.last_started = self._highest = segment_id
            return restarted
        self.last_closed = max(self.last_closed, segment_id)
        return False

    def forget(self, segment_id: int) -> None:
        """Block ``segment_id`` (the last started) was noise: the static samples before it agree with the motion
        again."""
        if self.last_started == int(segment_id):
            self.last_started = self._before_last
        self.last_closed = max(self.last_closed, int(segment_id))

    def static_ok(self, segment_id: int) -> bool:
        return self.last_started <= int(segment_id)

    def dynamic_ok(self, segment_id: int) -> bool:
        return self.last_closed < int(segment_id)


class DecisionRule:
    """Applies the rule of the module docstring to a stream of classifier scores."""

    def __init__(self, params: DecisionParams | None = None):
        self.params = params or DecisionParams()
        self._decided: set[tuple[int, int]] = set()
        self._classified: set[int] = set()  # blocks the dynamic classifier classified (accepted or rejected)
        self._accepted: set[int] = set()  # blocks with an accepted dynamic gesture (early or final)
        self._pose_change: dict[int, float] = {}  # segment -> pose_change of its static sample (`static_sample`)
        self._streak: dict[int, tuple[int, int]] = {}  # segment -> (class index, consecutive frames)
        self._paused: dict[int, tuple[str, int]] = {}  # segment decided at a pause -> (label, elapsed frames)

    def needs_dwell(self, segment_id: int) -> bool:
        """Whether the static sample of ``segment_id`` must wait out the dwell before it is decided: it follows a
        classified block, and that block's gesture was accepted or the sample is no new pose."""
        segment_id = int(segment_id)
        if segment_id not in self._classified or self.params.end_pose_dwell_s <= 0:
            return False
        return segment_id in self._accepted or not self.new_pose(segment_id)

    def static_sample(self, segment_id: int, pose_change: float) -> None:
        """The segmentation's static sample of ``segment_id`` came with ``pose_change`` (see the module docstring)."""
        self._pose_change[int(segment_id)] = float(pose_change)

    def end_pose_only(self, segment_id: int) -> bool:
        """Whether the static sample of ``segment_id`` is the pose an accepted dynamic gesture ended in: its block
        was accepted and the segmentation's pose_change of the sample is known and below new_pose_change."""
        segment_id = int(segment_id)
        return (segment_id in self._accepted and segment_id in self._pose_change
                and not self.new_pose(segment_id))

    def new_pose(self, segment_id: int) -> bool:
        """Whether the static sample of ``segment_id`` is a new hand shape: its pose_change >= new_pose_change now
        (a run-time change of the threshold applies to samples still waiting; unknown or NaN: no)."""
        return self._pose_change.get(int(segment_id), math.nan) >= self.params.new_pose_change

    def static_scores(self, segment_id: int, proba, class_names, stamp_ns: int, motion_static: bool,
                      held_s: float = float("inf")) -> Decision | None:
        """Scores of a static sample, the hand still for ``held_s`` since; a decision or None."""
        key = (STATIC, int(segment_id))
        if key in self._decided or not motion_static:
            return None
        if self.end_pose_only(segment_id):
            return None  # the pose an accepted dynamic gesture ended in
        if self.needs_dwell(segment_id) and held_s < self.params.end_pose_dwell_s:
            return None  # perhaps only the pose the dynamic gesture ended in
        best, score = _top(proba)
        if score < self.params.tau_static:
            return None
        self._decided.add(key)
        return Decision(STATIC, class_names[best], score, int(segment_id), int(stamp_ns))

    def dynamic_scores(self, segment_id: int, proba, class_names, stamp_ns: int, elapsed_frames: int,
                       final: bool, motion_dynamic: bool = True, pause: bool = False) -> Decision | None:
        """Per-frame online scores (final=False), the block's full-gesture scores (final=True), or those of the
        block as it would end at a pause of its motion (pause=True: decided there if confident, else the block
        goes on to its final)."""
        key = (DYNAMIC, int(segment_id))
        if final or pause:
            proba = weigh_non_gesture(proba, class_names, self.params.non_gesture_weight)
        if key in self._decided:
            if final and int(segment_id) in self._paused:
                return self._second_gesture(int(segment_id), proba, class_names, stamp_ns, elapsed_frames)
            return None
        best, score = _top(proba)
        p = self.params
        gesture = class_names[best] != NON_GESTURE  # a non-gesture is never accepted (a rejected block)
        long_enough = elapsed_frames >= p.min_final_frames  # full-gesture scores of a shorter block: a return
        if pause and not final:
            if not (p.pause_commit and motion_dynamic and gesture and long_enough
                    and score >= max(p.tau_pause, p.tau_dynamic)):
                return None
            self._streak.pop(int(segment_id), None)
            self._decided.add(key)
            self._classified.add(int(segment_id))
            self._accepted.add(int(segment_id))
            self._paused[int(segment_id)] = (class_names[best], int(elapsed_frames))
            return Decision(DYNAMIC, class_names[best], score, int(segment_id), int(stamp_ns), False,
                            int(elapsed_frames))
        if final:
            self._streak.pop(int(segment_id), None)
            self._decided.add(key)
            self._classified.add(int(segment_id))
            if score < p.tau_dynamic or not gesture or not long_enough:
                return None
            self._accepted.add(int(segment_id))
            return Decision(DYNAMIC, class_names[best], score, int(segment_id), int(stamp_ns), False,
                            int(elapsed_frames))
        if not (p.early_commit and motion_dynamic):
            self._streak.pop(int(segment_id), None)
            return None
        last, count = self._streak.get(int(segment_id), (-1, 0))
        confident = score >= p.tau_early and gesture
        count = count + 1 if (confident and best == last) else int(confident)
        self._streak[int(segment_id)] = (best, count)
        if count >= p.early_frames and elapsed_frames >= p.min_early_frames:
            self._decided.add(key)
            self._classified.add(int(segment_id))
            self._accepted.add(int(segment_id))
            self._streak.pop(int(segment_id), None)
            return Decision(DYNAMIC, class_names[best], score, int(segment_id), int(stamp_ns), True,
                            int(elapsed_frames))
        return None

    def apply(self, score: ScoreInput) -> Decision | None:
        """Dispatch one `ScoreInput` to `static_scores` or `dynamic_scores`."""
        if score.kind == STATIC:
            return self.static_scores(score.segment_id, score.proba, score.class_names, score.stamp_ns,
                                      score.motion_ok)
        return self.dynamic_scores(score.segment_id, score.proba, score.class_names, score.stamp_ns,
                                   score.elapsed_frames, score.final, score.motion_ok, score.pause)

    def _second_gesture(self, segment_id: int, proba, class_names, stamp_ns: int, elapsed_frames: int):
        """The final of a block decided at a pause: a second gesture if the hand went on for at least
        ``MIN_SECOND_GESTURE_FRAMES`` and the final names another class (not NG) with p >= tau_pause (and
        tau_dynamic): the confidence a decision on a block that the segmentation did not end there needs."""
        label, paused_at = self._paused.pop(segment_id)
        best, score = _top(proba)
        name = class_names[best]
        if name in (label, NON_GESTURE) or score < max(self.params.tau_pause, self.params.tau_dynamic) \
                or elapsed_frames - paused_at < MIN_SECOND_GESTURE_FRAMES:
            return None
        return Decision(DYNAMIC, name, score, segment_id, int(stamp_ns), False, int(elapsed_frames))

    def block_unscored(self, segment_id: int) -> None:
        """Block ``segment_id`` ended without a full-gesture classification (too small a motion)."""
        self._decided.add((DYNAMIC, int(segment_id)))
        self._streak.pop(int(segment_id), None)
        self._paused.pop(int(segment_id), None)

    def dynamic_settled(self, segment_id: int) -> bool:
        """Whether the dynamic outcome of block ``segment_id`` is known (decided, rejected or aborted)."""
        return (DYNAMIC, int(segment_id)) in self._decided

    def reset(self) -> None:
        """Forget every segment (the segmentation restarted and reuses ids)."""
        self._decided.clear()
        self._classified.clear()
        self._accepted.clear()
        self._pose_change.clear()
        self._streak.clear()
        self._paused.clear()

    def abort(self, segment_id: int) -> None:
        """An aborted block (invalid data): nothing (more) will be decided for it."""
        self._decided.add((DYNAMIC, int(segment_id)))
        self._streak.pop(int(segment_id), None)
        self._paused.pop(int(segment_id), None)


def weigh_non_gesture(proba, class_names, weight: float) -> np.ndarray:
    """``proba`` with the non-gesture class's score times ``weight``, rescaled to its total before (as given:
    weight 1, no NG)."""
    if weight == 1.0 or NON_GESTURE not in class_names:
        return proba
    proba = np.array(proba, dtype=np.float64)
    total = proba.sum()
    proba[list(class_names).index(NON_GESTURE)] *= weight
    after = proba.sum()
    return proba * (total / after) if after > 0 else proba


def _top(proba) -> tuple[int, float]:
    proba = np.asarray(proba, dtype=np.float64)
    if proba.ndim != 1 or proba.size == 0 or not np.all(np.isfinite(proba)):
        raise ValueError(f"scores must be a non-empty finite vector, got {proba!r}")
    best = int(np.argmax(proba))
    return best, float(proba[best])
