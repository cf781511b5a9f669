"""Fusion of the glove (100 Hz) and tracker (120 Hz) streams: nearest in time, preceding, or latest.

Pure Python: the fusion node is a thin adapter around :class:`FrameFusion`.

Three policies (``policy``). ``nearest`` (the paper's): each glove frame is paired
with the tracker frame nearest to it in sensor time.
Because the nearer tracker frame may arrive *after* the glove frame, a glove frame
waits until its nearest tracker frame is known — a tracker frame stamped at or after
it has arrived, or the newest one is so close before it that the next cannot be
nearer (the next comes at least the stream's shortest spacing so far after it, and
at most ``MIN_SPACING_FRACTION`` of a nominal period is assumed: about 4 glove frames
in 10 are fused at once) — or until ``max_wait_s`` of wall time has passed (then
the nearest seen so far is used). Normally the wait ends with the next tracker frame (a few ms);
the timeout only matters in a tracker dropout, and is long enough (0.1 s) that a
tracker stream lagging behind the glove stream — as when replaying many times
faster than real time on a loaded machine — is still paired correctly. If no
tracker frame lies within ``stale_timeout_s`` of the glove frame, the fused frame
is marked stale and its tracker channels are NaN: fusion never invents tracker
data. ``preceding``: each glove frame is paired with the newest tracker frame stamped
at or before it (the sample a sample-and-hold gives), with the same waiting rule:
a glove frame waits only while a tracker frame stamped at or before it may still
arrive, i.e. when the newest one is at least the shortest spacing older (bench/fusion.py
prints how often and how long: about 1 glove frame in 4, where ``nearest`` waits for 6 in
10); the pairing depends on the stamps only, like ``nearest``'s, and
the tracker sample is up to one tracker period (8.3 ms) old instead of half one away; a
glove frame stamped before the first tracker frame (or the first after a resync) is stale.
``latest``: each glove frame is fused at once with the newest tracker frame
received, if it lies within ``stale_timeout_s`` (else stale): no wait, but the pairing
depends on the arrival order (a replay need not fuse the same frames at every rate).

Bad frames are dropped and counted by cause: wrong size, NaN, glove readings
outside 0..255, and stamps out of order or too far in the future. Frames that never
arrived (lost in transit on the best-effort sensor topics, or a sensor that paused)
are counted from the stamp gaps of each stream: ``glove_missing`` / ``tracker_missing``,
the frames a gap of more than 1.5 nominal periods leaves out. Each stream's
stamps pass a :class:`~gesture_hri.stamp_gate.StampGate`, which resynchronises
the stream after a run of rejected stamps: one bad stamp never locks it out.
"""
from __future__ import annotations

import bisect
from collections import Counter, deque
from dataclasses import dataclass

import numpy as np

from gesture_hri import channels
from gesture_hri.stamp_gate import ADMITTED, RESYNC, StampGate, StampLimits


@dataclass(frozen=True)
class FusedFrame:
    """A 28-channel hand frame at a glove stamp."""

    stamp_ns: int
    channels: np.ndarray  # (28,) float64; tracker channels NaN when stale
    tracker_stamp_ns: int  # 0 when no tracker frame was used
    tracker_offset_s: float  # |glove - tracker| in seconds, NaN when none
    tracker_stale: bool
    seq: int


def fused_frame_problem(frame) -> str | None:
    """Why ``frame`` is not a fused frame as fusion makes them ('wrong_size', 'glove_nan',
    'glove_out_of_range'), or None; NaN tracker channels are valid (a stale tracker)."""
    frame = np.asarray(frame, dtype=np.float64)
    if frame.shape != (channels.N_CHANNELS,):
        return "wrong_size"
    glove = frame[channels.GLOVE]
    if not np.all(np.isfinite(glove)):
        return "glove_nan"
    if not np.all((glove >= channels.GLOVE_RANGE[0]) & (glove <= channels.GLOVE_RANGE[1])):
        return "glove_out_of_range"
    return None


POLICIES = ("nearest", "preceding", "latest")
DEFAULT_POLICY = "preceding"


class FrameFusion:
    """Pairs glove frames with a tracker frame by ``policy`` (preceding by default); see the module docstring."""

    GAP_PERIODS = 1.5  # a stamp gap of more than this many nominal periods has frames missing
    MIN_SPACING_FRACTION = 0.75  # tracker frames are taken to come at least this many nominal periods apart

    def __init__(self, stale_timeout_s: float = 0.05, max_wait_s: float = 0.1, buffer_s: float = 2.0,
                 stamps: StampLimits | None = None, policy: str = DEFAULT_POLICY,
                 glove_rate_hz: float = channels.GLOVE_RATE_HZ, tracker_rate_hz: float = channels.TRACKER_RATE_HZ):
        if stale_timeout_s <= 0 or max_wait_s < 0 or buffer_s <= 0:
            raise ValueError("stale_timeout_s and buffer_s must be > 0, max_wait_s >= 0")
        if not (glove_rate_hz > 0 and tracker_rate_hz > 0):
            raise ValueError("glove_rate_hz and tracker_rate_hz must be > 0")
        if policy not in POLICIES:
            raise ValueError(f"fusion policy {policy!r}: expected one of {', '.join(POLICIES)}")
        self.policy = policy
        self.stamps = stamps or StampLimits()
        self._glove_gate, self._tracker_gate = StampGate(self.stamps), StampGate(self.stamps)
        self.stale_timeout_ns = int(stale_timeout_s * 1e9)
        self.max_wait_ns = int(max_wait_s * 1e9)
        self.buffer_ns = int(buffer_s * 1e9)
        self._tracker_stamps: deque[int] = deque()
        self._tracker_values: deque[np.ndarray] = deque()
        self._pending: deque[tuple[int, np.ndarray, int]] = deque()
        self._seq = 0
        self._period_ns = {"glove": 1e9 / glove_rate_hz, "tracker": 1e9 / tracker_rate_hz}
        self._last_stamp: dict[str, int] = {}  # newest admitted stamp per stream
        # the tracker's spacing a next frame is taken to keep at least: the assumed bound, or less if seen less
        self._assumed_spacing_ns = self.MIN_SPACING_FRACTION * self._period_ns["tracker"]
        self._tracker_spacing_ns = self._assumed_spacing_ns
        self._rejected_since: Counter[str] = Counter()  # per stream: frames dropped since its last admitted one
        self.missing: Counter[str] = Counter()  # frames missing by stamp gaps, per stream
        self.last_gap: tuple[str, int, int] | None = None  # (stream, frames missing, gap ns) of the latest gap
        self.dropped: Counter[str] = Counter()
        self.resyncs: Counter[str] = Counter()
        self.last_drop: str | None = None  # cause of the latest drop
        self.fused = 0
        self.stale = 0

    # -- input -----------------------------------------------------------------
    def add_tracker(self, stamp_ns: int, values, arrival_ns: int | None = None) -> bool:
        """Buffer one tracker frame (x, y, z, yaw, pitch, roll) received at ``arrival_ns``
        (default: its stamp); False if dropped."""
        values = np.asarray(values, dtype=np.float64).ravel()
        if not self._valid("tracker", values, channels.N_TRACKER):
            return False
        if not self._admit("tracker", self._tracker_gate, stamp_ns, arrival_ns):
            return False
        self._tracker_stamps.append(int(stamp_ns))
        self._tracker_values.append(values)
        horizon = stamp_ns - self.buffer_ns
        while len(self._tracker_stamps) > 2 and self._tracker_stamps[0] < horizon:
            self._tracker_stamps.popleft()
            self._tracker_values.popleft()
        return True

    def add_glove(self, stamp_ns: int, values, arrival_ns: int) -> bool:
        """Queue one glove frame (22 values in 0..255) received at wall time ``arrival_ns``; False if dropped."""
        values = np.asarray(values, dtype=np.float64).ravel()
        if not self._valid("glove", values, channels.N_GLOVE, channels.GLOVE_RANGE):
            return False
        if not self._admit("glove", self._glove_gate, stamp_ns, arrival_ns):
            return False
        self._pending.append((int(stamp_ns), values, int(arrival_ns)))
        return True

    def _valid(self, stream: str, values: np.ndarray, size: int, value_range=None) -> bool:
        if values.size != size:
            self.reject(f"{stream}_wrong_size")
            return False
        if not np.all(np.isfinite(values)):
            self.reject(f"{stream}_nan")
            return False
        if value_range is not None and not np.all((values >= value_range[0]) & (values <= value_range[1])):
            self.reject(f"{stream}_out_of_range")
            return False
        return True

    def _admit(self, stream: str, gate: StampGate, stamp_ns: int, arrival_ns: int | None) -> bool:
        verdict = gate.admit(stamp_ns, stamp_ns if arrival_ns is None else arrival_ns)
        if verdict == RESYNC:
            self.resyncs[f"{stream}_resync"] += 1
            self._last_stamp.pop(stream, None)  # a new time line: no gap to the old one
            if stream == "tracker":  # the buffered frames (and their spacing) belong to the old time line
                self._tracker_stamps.clear()
                self._tracker_values.clear()
                self._tracker_spacing_ns = self._assumed_spacing_ns
        elif verdict != ADMITTED:
            self.reject(f"{stream}_{verdict}")
            return False
        self._count_gap(stream, int(stamp_ns))
        return True

    def _count_gap(self, stream: str, stamp_ns: int) -> None:
        """Count the frames a stamp gap leaves out, less those that arrived and were dropped (counted by cause)."""
        last = self._last_stamp.get(stream)
        self._last_stamp[stream] = stamp_ns
        rejected, self._rejected_since[stream] = self._rejected_since[stream], 0
        if last is None:
            return
        gap_ns, period = stamp_ns - last, self._period_ns[stream]
        if stream == "tracker":
            self._tracker_spacing_ns = min(self._tracker_spacing_ns, max(gap_ns, 0))
        if gap_ns > self.GAP_PERIODS * period:
            lost = int(round(gap_ns / period)) - 1 - rejected
            if lost > 0:
                self.missing[f"{stream}_missing"] += lost
                self.last_gap = (stream, lost, gap_ns)

    def reject(self, reason: str) -> None:
        """Count a dropped frame; also for frames dropped before they reached the core (an invalid quaternion)."""
        self.dropped[reason] += 1
        self.last_drop = reason
        stream = reason.split("_", 1)[0]
        if stream in self._period_ns:
            self._rejected_since[stream] += 1

    # -- output ----------------------------------------------------------------
    def release(self, now_ns: int) -> list[FusedFrame]:
        """Fuse every queued glove frame whose tracker frame (nearest or preceding) is now known or that waited long
        enough (policy ``latest``: every queued glove frame)."""
        out = []
        newest = self._tracker_stamps[-1] if self._tracker_stamps else None
        # a glove frame stamped up to `known` has its tracker frame: the next one (at least the spacing after the
        # newest) cannot be nearer (`nearest`) or stamped at or before it (`preceding`)
        spacing = int(self._tracker_spacing_ns)
        reach = spacing // 2 if self.policy == "nearest" else spacing - 1
        known = -1 if newest is None else newest + reach
        wait = self.policy != "latest"
        while self._pending:
            stamp, values, arrival = self._pending[0]
            if wait and not (stamp <= known or now_ns - arrival >= self.max_wait_ns):
                break
            self._pending.popleft()
            out.append(self._fuse(stamp, values))
        return out

    def flush(self) -> list[FusedFrame]:
        """Fuse everything still queued (end of stream)."""
        out = [self._fuse(stamp, values) for stamp, values, _ in self._pending]
        self._pending.clear()
        return out

    @property
    def pending(self) -> int:
        return len(self._pending)

    def _tracker_for(self, stamp_ns: int):
        stamps = self._tracker_stamps
        if not stamps:
            return None
        if self.policy == "latest":
            return stamps[-1], self._tracker_values[-1]
        if self.policy == "preceding":  # the newest at or before it; none (stale) before the first one
            j = bisect.bisect_right(stamps, stamp_ns) - 1
            return (stamps[j], self._tracker_values[j]) if j >= 0 else None
        i = bisect.bisect_left(stamps, stamp_ns)
        candidates = [j for j in (i - 1, i) if 0 <= j < len(stamps)]
        j = min(candidates, key=lambda k: abs(stamps[k] - stamp_ns))
        return stamps[j], self._tracker_values[j]

    def _fuse(self, stamp_ns: int, glove: np.ndarray) -> FusedFrame:
        frame = np.full(channels.N_CHANNELS, np.nan)
        frame[channels.GLOVE] = glove
        nearest = self._tracker_for(stamp_ns)
        tracker_stamp, offset, stale = 0, float("nan"), True
        if nearest is not None:
            tracker_stamp, values = nearest
            offset_ns = abs(tracker_stamp - stamp_ns)
            offset = offset_ns * 1e-9
            if offset_ns <= self.stale_timeout_ns:
                frame[channels.TRACKER] = values
                stale = False
        self.fused += 1
        self.stale += int(stale)
        fused = FusedFrame(stamp_ns, frame, tracker_stamp, offset, stale, self._seq)
        self._seq += 1
        return fused

    def counters(self) -> dict[str, int]:
        """Counts of fused, stale and dropped frames (by reason), of frames missing by stamp gaps, of resyncs."""
        return {"fused": self.fused, "stale": self.stale, **dict(self.dropped), **dict(self.missing),
                **dict(self.resyncs)}
