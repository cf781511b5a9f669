"""Segmentation of a fused frame stream into static and dynamic blocks (the paper's Γ).

A frame is *moving* when any normalised motion measure exceeds 1
(:mod:`gesture_hri.online.motion`). Debouncing with hysteresis turns that into
blocks:

- a dynamic block opens after ``min_dynamic_frames`` consecutive moving frames;
  its first frame is the first of that run (so the block starts where the motion
  did, ``min_dynamic_frames - 1`` frames before the DYNAMIC_START event);
- it closes after ``min_static_frames`` consecutive still frames; its last frame
  is the one before that run. Short pauses, such as the reversal of direction in
  the middle of a gesture, therefore do not split a block;
- ``margin_frames`` still frames on either side are added to the block: the
  slow start and end of a movement (minimum-jerk-like) stay below any useful
  threshold, yet belong to it;
- the static sample is the first still frame after a block and its margin (the
  paper's X^S = S_i+k), or the mean of the first ``static_sample_frames`` of them
  (yaw and roll averaged as angles);
  its ``pose_change`` is the largest glove-sensor change (raw units) from the frame
  ``pose_change_frames`` before it: a hand that changed shape as it came to rest
  holds a new pose, not the one its movement was made in (the decision's end-pose
  dwell, `gesture_hri.online.decision`).

A block in which the wrist moved less than ``noise_excursion_cm`` from where the block began
and no glove sensor changed by ``noise_glove_change`` or more is the motion measures' noise (a
still hand's sensor noise and tremor crossing the thresholds for a few frames), not a movement:
it ends in DYNAMIC_NOISE instead of DYNAMIC_END (it must not be classified; what came before it
stands) and gives no static sample, so a held pose is not taken again as a new gesture (a repeated
jog command while the user waits). Measured extents in docs/online.md, "Noise blocks".

A frame without valid motion information (NaN channels: a tracker dropout) is
skipped; more than ``max_invalid_frames`` in a row abort an open block
(DYNAMIC_ABORT: it must not be classified) and restart the window. No static
sample follows an aborted block, and the rest of an interrupted movement opens
no block: after such a dropout a new block can open only once the hand has been
still for ``min_static_frames`` frames; if it moved in between, that rest gives
a static sample (its segment id is the aborted block's, length 0).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from gesture_hri import channels
from gesture_hri.online.motion import MotionDetector, MotionMeasure, MotionThresholds, raw_measures
from gesture_hri.stream.conversions import circular_mean_degrees

_ANGLES = [channels.YAW, channels.ROLL]  # angles a stream may wrap at +-180 degrees: averaged as directions

STATIC, DYNAMIC = 0, 1  # values of MotionState.state
DYNAMIC_START, DYNAMIC_END, STATIC_SAMPLE, DYNAMIC_ABORT = 0, 1, 2, 3  # values of SegmentEvent.event
DYNAMIC_PAUSE = 4  # SegmentEvent.event of FrameResult.pause: a hint, not one of FrameResult.events
DYNAMIC_NOISE = 5  # the open block was the motion measures' noise (see the module docstring)
EVENT_NAMES = ("DYNAMIC_START", "DYNAMIC_END", "STATIC_SAMPLE", "DYNAMIC_ABORT", "DYNAMIC_PAUSE", "DYNAMIC_NOISE")


@dataclass(frozen=True)
class SegmentationParams:
    """Parameters of the segmentation (params/segmentation.yaml)."""

    thresholds: MotionThresholds = field(default_factory=MotionThresholds)
    window: int = 15
    frame_rate_hz: float = channels.GLOVE_RATE_HZ
    min_dynamic_frames: int = 3
    min_static_frames: int = 12
    margin_frames: int = 0
    static_sample_frames: int = 1
    max_invalid_frames: int = 3
    pose_change_frames: int = 30
    # a block is noise when the wrist moved less than this (cm) and no glove sensor changed this much (raw); either
    # 0: off
    noise_excursion_cm: float = 0.6
    noise_glove_change: float = 12.0

    def __post_init__(self):
        if self.min_dynamic_frames < 1 or self.min_static_frames < 1:
            raise ValueError("min_dynamic_frames and min_static_frames must be >= 1")
        if not 1 <= self.pose_change_frames <= 500:
            raise ValueError(f"pose_change_frames must be in 1..500, got {self.pose_change_frames}")
        if self.max_invalid_frames < 0:
            raise ValueError(f"max_invalid_frames must be >= 0, got {self.max_invalid_frames}")
        if not 0 <= 2 * self.margin_frames < self.min_static_frames:
            raise ValueError(f"margin_frames must be >= 0 and below min_static_frames / 2 "
                             f"({self.min_static_frames / 2:g}), got {self.margin_frames}")
        if not (0.0 <= self.noise_excursion_cm < 100.0 and 0.0 <= self.noise_glove_change < 256.0):
            raise ValueError(f"noise_excursion_cm must be in [0, 100) cm and noise_glove_change in [0, 256) raw "
                             f"units, got {self.noise_excursion_cm}, {self.noise_glove_change}")
        if not 1 <= self.static_sample_frames <= self.min_static_frames - self.margin_frames:
            raise ValueError(f"static_sample_frames must be in 1..min_static_frames - margin_frames "
                             f"({self.min_static_frames - self.margin_frames}), got {self.static_sample_frames}")

    @classmethod
    def from_dict(cls, values: dict, source: str = "segmentation parameters") -> "SegmentationParams":
        """Build from a flat dict (threshold names next to the other fields); unknown keys are errors."""
        threshold_names = set(MotionThresholds.__dataclass_fields__)
        other_names = set(cls.__dataclass_fields__) - {"thresholds"}
        unknown = set(values) - threshold_names - other_names
        if unknown:
            raise ValueError(f"{source}: unknown parameter(s) {sorted(unknown)}; "
                             f"expected {sorted(threshold_names | other_names)}")
        try:
            thresholds = MotionThresholds(**{k: float(v) for k, v in values.items() if k in threshold_names})
            kwargs = {k: (float(v) if k in _FLOAT_FIELDS else int(v)) for k, v in values.items() if k in other_names}
            return cls(thresholds=thresholds, **kwargs)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{source}: {exc}") from None

    def as_dict(self) -> dict:
        """Flat dict (the inverse of `from_dict`)."""
        out = self.thresholds.as_dict()
        out.update(window=self.window, frame_rate_hz=self.frame_rate_hz, min_dynamic_frames=self.min_dynamic_frames,
                   min_static_frames=self.min_static_frames, margin_frames=self.margin_frames,
                   static_sample_frames=self.static_sample_frames, max_invalid_frames=self.max_invalid_frames,
                   pose_change_frames=self.pose_change_frames, noise_excursion_cm=self.noise_excursion_cm,
                   noise_glove_change=self.noise_glove_change)
        return out

    def is_noise(self, extent: "BlockExtent") -> bool:
        """Whether a block of this extent is the motion measures' noise, not a movement."""
        return extent.excursion_cm < self.noise_excursion_cm and extent.glove_change < self.noise_glove_change


_FLOAT_FIELDS = ("frame_rate_hz", "noise_excursion_cm", "noise_glove_change")


class BlockExtent:
    """How far a block's frames reach: the wrist's largest distance from its first frame (cm) and the largest
    range of one glove sensor (raw), added to frame by frame."""

    def __init__(self):
        self.excursion_cm, self.glove_change = 0.0, 0.0
        self._origin = self._low = self._high = None

    def add(self, frame) -> None:
        position, glove = frame[channels.POSITION], frame[channels.GLOVE]
        if self._origin is None:
            self._origin, self._low, self._high = position.copy(), glove.copy(), glove.copy()
            return
        self.excursion_cm = max(self.excursion_cm, float(np.linalg.norm(position - self._origin)))
        np.minimum(self._low, glove, out=self._low)
        np.maximum(self._high, glove, out=self._high)
        self.glove_change = float(np.max(self._high - self._low))

    @classmethod
    def of(cls, frames) -> "BlockExtent":
        """The extent of ``frames`` (n, 28) at once (what `add` gives frame by frame)."""
        frames, extent = np.asarray(frames, dtype=np.float64), cls()
        if len(frames):
            position, glove = frames[:, channels.POSITION], frames[:, channels.GLOVE]
            extent._origin, extent._low, extent._high = position[0].copy(), glove.min(axis=0), glove.max(axis=0)
            extent.excursion_cm = float(np.max(np.linalg.norm(position - position[0], axis=1)))
            extent.glove_change = float(np.max(extent._high - extent._low))
        return extent


@dataclass(frozen=True)
class SegmentEventData:
    """One segment event (the fields of gesture_hri_msgs/SegmentEvent)."""

    event: int
    stamp_ns: int  # the frame that produced the event
    segment_id: int
    start_stamp_ns: int  # the block's first frame
    length: int  # frames in the block (so far)
    frame: np.ndarray | None = None  # STATIC_SAMPLE: the static sample (28,)
    pose_change: float = 0.0  # STATIC_SAMPLE: largest glove change from pose_change_frames before the sample


@dataclass(frozen=True)
class FrameResult:
    """Segmentation output after one input frame.

    The motion of a frame is known ``delay`` frames after it (the centred window of
    :class:`MotionDetector`): ``stamp_ns`` is the frame this state belongs to (0
    while the window fills).
    """

    stamp_ns: int
    state: int  # STATIC or DYNAMIC (the debounced state at stamp_ns)
    measure: MotionMeasure | None  # None when no frame could be measured
    events: list
    # DYNAMIC_PAUSE at the first still frame of an open block, its length the block's if it ends in this still
    # run (its DYNAMIC_END comes ``min_static_frames - 1`` frames later unless the hand moves first); else None
    pause: SegmentEventData | None = None


class Segmenter:
    """Online segmentation (see the module docstring): `process` one fused frame at a time."""

    def __init__(self, params: SegmentationParams | None = None):
        self.params = params or SegmentationParams()
        p = self.params
        self.detector = MotionDetector(p.thresholds, p.window, p.frame_rate_hz)
        self.delay = self.detector.delay
        self._incoming: deque[tuple[int, np.ndarray]] = deque(maxlen=self.delay + 1)
        # the measured frames (stamp, frame): a block's opening run, the static sample, and back to
        # pose_change_frames before the sample's first frame
        self._recent: deque[tuple[int, np.ndarray]] = deque(
            maxlen=max(p.min_dynamic_frames + p.margin_frames, p.min_static_frames + p.pose_change_frames))
        self.state = STATIC
        self._moving_run = 0
        self._still_run = 0
        self._block_start_ns = 0
        self._block_length = 0
        self._extent = BlockExtent()  # of the block's frames so far (the still run's wait in _pending)
        self._pending: list[np.ndarray] = []  # the current still run's frames of an open block
        self.segment_id = 0
        self._invalid_run = 0
        self._armed = True  # False after a dropout until the hand has been still
        self._moved_disarmed = False
        self.counters = {"frames": 0, "invalid_frames": 0, "blocks": 0, "aborted_blocks": 0, "noise_blocks": 0,
                         "static_samples": 0}

    def process(self, stamp_ns: int, frame) -> FrameResult:
        """Segment one frame; an invalid frame (wrong size, NaN anywhere) aborts an open block."""
        frame = np.asarray(frame, dtype=np.float64)
        self.counters["frames"] += 1
        if frame.shape != (channels.N_CHANNELS,) or not np.all(np.isfinite(frame)):
            return FrameResult(0, self.state, None, self._invalid(int(stamp_ns)))
        self._invalid_run = 0
        self._incoming.append((int(stamp_ns), frame))
        measure = self.detector.update(frame)
        if measure is None:
            return FrameResult(0, self.state, None, [])
        centre_ns, centre = self._incoming[0]
        self._recent.append((centre_ns, centre))
        moving = measure.moving
        self._moving_run = self._moving_run + 1 if moving else 0
        self._still_run = 0 if moving else self._still_run + 1
        events, pause = [], None
        if self.state == DYNAMIC:
            self._block_length += 1
            self._pending.append(centre)
            if moving:  # the still frames before it belong to the block
                for pending in self._pending:
                    self._extent.add(pending)
                self._pending.clear()
            if self._still_run == 1:
                pause = SegmentEventData(DYNAMIC_PAUSE, int(stamp_ns), self.segment_id, self._block_start_ns,
                                         self._block_length - 1 + self.params.margin_frames)
        elif not self._armed:
            self._moved_disarmed |= moving
            self._armed = self._still_run >= self.params.min_static_frames
            self._moving_run = 0
            if self._armed and self._moved_disarmed:  # the interrupted movement came to rest
                events.append(self._static_sample(stamp_ns, 0))
        if self.state == STATIC and self._moving_run >= self.params.min_dynamic_frames:
            self.state = DYNAMIC
            self.segment_id += 1
            self.counters["blocks"] += 1
            n = min(self.params.min_dynamic_frames + self.params.margin_frames, len(self._recent))
            self._block_start_ns = self._recent[-n][0]
            self._block_length = n
            self._extent, self._pending = BlockExtent.of([f for _, f in list(self._recent)[-n:]]), []
            events.append(SegmentEventData(DYNAMIC_START, int(stamp_ns), self.segment_id, self._block_start_ns, n))
        elif self.state == DYNAMIC and self._still_run >= self.params.min_static_frames:
            self.state = STATIC
            m, margin = self.params.min_static_frames, self.params.margin_frames
            length = self._block_length - m + margin
            for pending in self._pending[:margin]:  # the block's trailing margin
                self._extent.add(pending)
            self._pending.clear()
            if self.params.is_noise(self._extent):
                self.counters["noise_blocks"] += 1
                events.append(SegmentEventData(DYNAMIC_NOISE, int(stamp_ns), self.segment_id, self._block_start_ns,
                                               length))
            else:
                events.append(SegmentEventData(DYNAMIC_END, int(stamp_ns), self.segment_id, self._block_start_ns,
                                               length))
                events.append(self._static_sample(stamp_ns, length))
        return FrameResult(centre_ns, self.state, measure, events, pause if self.state == DYNAMIC else None)

    def _static_sample(self, stamp_ns: int, length: int) -> SegmentEventData:
        """The static sample: the first still frames of the current still run (after the margin)."""
        first = -self.params.min_static_frames + self.params.margin_frames
        still = [f for _, f in list(self._recent)[first:][: self.params.static_sample_frames]]
        sample = np.mean(still, axis=0)
        if len(still) > 1:  # around the first frame's angle: unwrapped (live yaw) or wrapped, as the stream has it
            ref = still[0][_ANGLES]
            sample[_ANGLES] = ref + circular_mean_degrees(np.asarray(still)[:, _ANGLES] - ref)
        # the frame pose_change_frames before the sample's first (the oldest kept, after a reset)
        before = self._recent[max(len(self._recent) + first - self.params.pose_change_frames, 0)][1][channels.GLOVE]
        self.counters["static_samples"] += 1
        return SegmentEventData(STATIC_SAMPLE, int(stamp_ns), self.segment_id, self._block_start_ns, length,
                                sample, float(np.float32(np.max(np.abs(sample[channels.GLOVE] - before)))))  # as sent

    def _invalid(self, stamp_ns: int) -> list:
        self.counters["invalid_frames"] += 1
        self._invalid_run += 1
        if self._invalid_run <= self.params.max_invalid_frames:
            return []  # a short gap: skipped
        if self._invalid_run > self.params.max_invalid_frames + 1:
            return []  # already reset
        self.detector.reset()
        self._incoming.clear()
        self._recent.clear()
        self._moving_run = self._still_run = 0
        self._armed, self._moved_disarmed = False, False
        if self.state != DYNAMIC:
            return []
        self.state = STATIC
        self.counters["aborted_blocks"] += 1
        return [SegmentEventData(DYNAMIC_ABORT, stamp_ns, self.segment_id, self._block_start_ns, self._block_length)]


def debounce(moving: np.ndarray, min_dynamic_frames: int, min_static_frames: int, margin_frames: int = 0) -> np.ndarray:
    """Block membership Γ (n,) bool of a run of valid frames, from per-frame moving flags.

    The batch equivalent of `Segmenter` (same blocks for the same flags on a stream
    without invalid frames); frames whose motion is unknown (the first and last
    ``window // 2``) count as still.
    """
    moving = np.asarray(moving, dtype=bool)
    n = len(moving)
    if n == 0:
        return moving.copy()

    def run_end(flags, k):  # True at i when flags[i-k+1..i] are all True
        c = np.concatenate([[0], np.cumsum(flags)])
        out = np.zeros(n, dtype=bool)
        out[k - 1:] = (c[k:] - c[:-k]) == k
        return out

    opens, closes = run_end(moving, min_dynamic_frames), run_end(~moving, min_static_frames)
    code = np.where(opens, 1, np.where(closes, 0, -1))
    idx = np.where(code >= 0, np.arange(n), -1)
    last = np.maximum.accumulate(idx)
    state = np.where(last >= 0, code[np.maximum(last, 0)], 0).astype(bool)  # the live debounced state
    gamma = state.copy()
    rises = np.flatnonzero(state & ~np.r_[False, state[:-1]])
    falls = np.flatnonzero(~state & np.r_[False, state[:-1]])
    for r in rises:  # the block starts at the first frame of the opening run, less the margin
        gamma[max(r - min_dynamic_frames + 1 - margin_frames, 0):r] = True
    for f in falls:  # ... and ends before the closing run, plus the margin
        gamma[max(f - min_static_frames + 1 + margin_frames, 0):f] = False
    return gamma


def segment_frames(frames: np.ndarray, params: SegmentationParams) -> np.ndarray:
    """Γ of a stream (n, 28) in one batch: True for frames inside a dynamic block.

    Runs of invalid frames split the stream; each valid run is segmented on its own,
    as `Segmenter` does after a dropout.
    """
    frames = np.asarray(frames, dtype=np.float64)
    valid = np.all(np.isfinite(frames), axis=1)
    gamma = np.zeros(len(frames), dtype=bool)
    for start, stop in valid_runs(valid):
        measures = raw_measures(frames[start:stop], params.window, params.frame_rate_hz)
        gamma[start:stop] = without_noise_blocks(moving_flags(measures, params.thresholds.as_array(), params),
                                                 frames[start:stop], params)
    return gamma


def without_noise_blocks(gamma: np.ndarray, frames: np.ndarray, params: SegmentationParams) -> np.ndarray:
    """Γ with the blocks that are noise (`SegmentationParams.is_noise`) cleared, as `Segmenter` aborts them."""
    gamma = np.array(gamma, dtype=bool, copy=True)
    for start, stop in valid_runs(gamma):
        if params.is_noise(BlockExtent.of(frames[start:stop])):
            gamma[start:stop] = False
    return gamma


def moving_flags(measures: np.ndarray, thresholds: np.ndarray, params: SegmentationParams) -> np.ndarray:
    """Γ of one valid run from its raw measures (n, 4) and thresholds (4,)."""
    with np.errstate(invalid="ignore"):
        moving = np.nanmax(np.where(np.isnan(measures), 0.0, measures) / thresholds, axis=1) > 1.0
    return debounce(moving, params.min_dynamic_frames, params.min_static_frames, params.margin_frames)


def valid_runs(valid: np.ndarray):
    """(start, stop) of the runs of True in ``valid``."""
    edges = np.diff(np.r_[0, valid.astype(np.int8), 0])
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))
