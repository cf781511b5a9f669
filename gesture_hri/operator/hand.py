"""The operator's hand as a live signal: gestures appended on demand, sampled by the sensor clocks.

The stream composer's own generators (gesture_hri.stream.compose) make every piece - recorded
SG frames held with tremor, DG samples placed at the hand's pose, minimum-jerk transitions,
rests - on a 100 Hz hand timeline; this module only appends them when the operator decides,
and samples the glove (100 Hz) and tracker (120 Hz) clocks, with the composer's jitter and
noise, up to a given time. Times are seconds since the hand's start; seeded by the scenario.
"""
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from gesture_hri import channels
from gesture_hri.stream.compose import (DYNAMIC, HAND_RATE_HZ, IDLE, STATIC, TRANSITION, segment_composer,
                                        transition_frames)
from gesture_hri.stream.conversions import unwrap_degrees
from gesture_hri.stream.scenario import Item

_WRAPPED = [channels.YAW, channels.ROLL]
_IDLE_CHUNK_S = (0.5, 0.5)


@dataclass(frozen=True)
class Performed:
    """One gesture the hand performs: its label, kind and the times (s) its own frames start and end."""

    index: int
    label: str
    kind: str  # "static" or "dynamic"
    start_s: float
    end_s: float
    free_s: float  # when the hand is free again (after the rest that follows a dynamic gesture)


@dataclass
class SensorBatch:
    """Sensor frames due up to a time: relative times (s) and values, and the glove frames' truth."""

    glove_t: np.ndarray
    glove: np.ndarray  # (n, 22)
    tracker_t: np.ndarray
    tracker: np.ndarray  # (m, 6) cm, deg
    phase: np.ndarray  # (n,) per glove frame
    label: list
    gesture_index: np.ndarray
    completion: np.ndarray


class LiveHand:
    """A hand signal that grows as gestures are asked for; idle (tremor) in between."""

    def __init__(self, scenario, static_set, dynamic_set, hold_s=(1.2, 1.4), rest_shape: str = "SG24"):
        self.composer = segment_composer(scenario, static_set, dynamic_set)
        self.subject = int(self.composer.sc.subjects[0])
        self.hold_s = tuple(hold_s)
        rest = Item("static", rest_shape, (0.01, 0.01), self.subject, "operator.rest_shape")
        self._start = self.composer._gesture_frames(rest, self.subject, None).frames[0]
        self.frames = np.zeros((0, channels.N_CHANNELS))
        self.phase = np.zeros(0, np.uint8)
        self.label = np.zeros(0, object)
        self.index = np.zeros(0, np.int32)
        self.completion = np.zeros(0, np.float32)
        self.performed: list[Performed] = []
        self._glove_k = self._tracker_k = 0
        self._glove_pending = np.zeros(0)
        self._tracker_pending = np.zeros(0)

    @property
    def end_s(self) -> float:
        """Time of the last hand frame built so far."""
        return (len(self.frames) - 1) / HAND_RATE_HZ if len(self.frames) else -1.0 / HAND_RATE_HZ

    def _append(self, frames, phase, label="", index=-1, dynamic=False):
        frames = np.asarray(frames, float)
        if not len(frames):
            return
        if len(self.frames):  # keep yaw and roll continuous with what came before
            joined = np.concatenate([self.frames[-1:, _WRAPPED], frames[:, _WRAPPED]])
            frames[:, _WRAPPED] = unwrap_degrees(joined)[1:]
        n = len(frames)
        self.frames = np.concatenate([self.frames, frames])
        self.phase = np.concatenate([self.phase, np.full(n, phase, np.uint8)])
        self.label = np.concatenate([self.label, np.full(n, label, object)])
        self.index = np.concatenate([self.index, np.full(n, index, np.int32)])
        done = np.linspace(0.0, 1.0, n) if dynamic else np.zeros(n)
        self.completion = np.concatenate([self.completion, done.astype(np.float32)])

    def _current(self) -> np.ndarray | None:
        return self.frames[-1] if len(self.frames) else None

    def idle_until(self, t_s: float) -> None:
        """Hold the hand still (tremor) at least up to ``t_s``."""
        while self.end_s < t_s:
            current = self._current()
            frame = self._start if current is None else current
            seg = self.composer._hold(_IDLE_CHUNK_S, frame, self.subject)
            self._append(seg.frames, IDLE)

    def cut(self, t_s: float) -> None:
        """Drop what the hand was going to do after ``t_s`` (the operator changes its mind)."""
        keep = max(int(np.floor(t_s * HAND_RATE_HZ)) + 1, 1)
        for name in ("frames", "phase", "label", "index", "completion"):
            setattr(self, name, getattr(self, name)[:keep])
        if self.performed and self.performed[-1].end_s > self.end_s:
            last = self.performed[-1]
            self.performed[-1] = Performed(last.index, last.label, last.kind, last.start_s,
                                           max(self.end_s, last.start_s), self.end_s)

    def perform(self, label: str, kind: str, now_s: float) -> Performed:
        """Start gesture ``label`` ("static" or "dynamic") at ``now_s`` (or when the hand is free):
        a transition from the current pose, the gesture, and a rest after a dynamic one."""
        if self.end_s > now_s:
            self.cut(now_s)
        self.idle_until(now_s)
        c = self.composer
        item = Item(kind, label, self.hold_s if kind == "static" else (0.0, 0.0), self.subject, "operator")
        current = self._current()
        gesture = c._gesture_frames(item, self.subject, current)
        n = max(1, c._duration_frames(c.sc.transition.duration_s))
        self._append(transition_frames(current, gesture.frames[0], n), TRANSITION)
        index = len(self.performed)
        start = self.end_s + 1.0 / HAND_RATE_HZ
        self._append(gesture.frames, STATIC if kind == "static" else DYNAMIC, label, index, kind == "dynamic")
        end = self.end_s
        if kind == "dynamic" and c.sc.transition.rest_after_dynamic_s[1] > 0:
            rest = c._hold(c.sc.transition.rest_after_dynamic_s, self.frames[-1], self.subject)
            self._append(rest.frames, IDLE)
        performed = Performed(index, label, kind, start, end, self.end_s)
        self.performed.append(performed)
        return performed

    def sensors_until(self, t_s: float) -> SensorBatch:
        """The glove and tracker frames due up to ``t_s`` (the hand is extended with idle if needed)."""
        c = self.composer
        self.idle_until(t_s + 0.05)
        self._glove_pending, glove_t, self._glove_k = self._due(c.sc.glove, self._glove_pending, self._glove_k, t_s)
        self._tracker_pending, tracker_t, self._tracker_k = self._due(c.sc.tracker, self._tracker_pending,
                                                                      self._tracker_k, t_s)
        glove = c.glove_readings(self._signal(glove_t)[:, channels.GLOVE])
        tracker = c.tracker_readings(self._signal(tracker_t)[:, channels.TRACKER])
        nearest = np.clip(np.round(glove_t * HAND_RATE_HZ).astype(int), 0, len(self.frames) - 1)
        return SensorBatch(glove_t, glove, tracker_t, tracker, self.phase[nearest], list(self.label[nearest]),
                           self.index[nearest], self.completion[nearest])

    def _due(self, spec, pending, k, t_s):
        """Ticks of one clock due by ``t_s``: (still pending, due, next tick number). Jitter is drawn in blocks."""
        while not len(pending) or pending[-1] <= t_s:
            block = self.composer.clock_ticks(spec, k, 64)
            pending, k = np.concatenate([pending, block]), k + 64
        n = int(np.searchsorted(pending, t_s, side="right"))
        return pending[n:], np.clip(pending[:n], 0.0, None), k

    def _signal(self, t: np.ndarray) -> np.ndarray:
        if not len(t):
            return np.zeros((0, channels.N_CHANNELS))
        lo = max(int(np.floor(t.min() * HAND_RATE_HZ)) - 3, 0)
        hi = min(int(np.ceil(t.max() * HAND_RATE_HZ)) + 4, len(self.frames))
        if hi - lo < 2:
            return np.repeat(self.frames[lo:lo + 1], len(t), axis=0)
        times = np.arange(lo, hi) / HAND_RATE_HZ
        return PchipInterpolator(times, self.frames[lo:hi], axis=0)(np.clip(t, times[0], times[-1]))
