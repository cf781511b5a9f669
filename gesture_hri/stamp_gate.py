"""Admission of one stream's message stamps: in order, not far in the future, and never a lockout.

A stamp is rejected when it is not after the last admitted one (``out_of_order``)
or lies beyond the *horizon* (``future``): ``max_future_s`` past the later of the
node's clock and the stream's own progress, ``last admitted stamp + clock time since
it arrived``. The second term keeps replays faster than real time valid: at rate r
the replay drivers stamp frames with the recorded spacing, so stamps run ahead of
the clock by (r - 1) x the time since the replay started (gesture_hri/replay.py),
while consecutive frames stay a frame period apart. A gap in a stream replayed at
rate r > 1 longer than about ``max_future_s`` x r / (r - 1) of recorded time counts
as a jump. After ``resync_frames`` consecutive rejected stamps that follow one another
(each after the previous and within ``max_future_s`` of it) the next such frame is
admitted (``resync``): a stream whose clock jumped (a restarted sensor or replay,
frames lost in a burst of a fast replay, or a bad future stamp that got through)
loses those few frames, not the rest of the session, while isolated bad stamps
(which the next good frame does not follow) never move the stream.

Without a clock (``admit(stamp)``: a sparse stream downstream of fusion, such as the
static samples, whose frames were checked against the clock where they entered the
graph) only the order is checked, and a rejected run resynchronises when each of its
stamps is after the previous one, however far: sparse messages are seconds apart,
and a clock bound on them would reject every sample of a replay faster than real
time (the stream runs ahead of any clock) or never resynchronise after one bad stamp.
"""
from __future__ import annotations

from dataclasses import dataclass

ADMITTED, RESYNC, OUT_OF_ORDER, FUTURE = "admitted", "resync", "out_of_order", "future"
REJECTED = (OUT_OF_ORDER, FUTURE)


@dataclass(frozen=True)
class StampLimits:
    """Parameters of a :class:`StampGate` (the fusion node's max_future and resync_frames)."""

    max_future_s: float = 1.0
    resync_frames: int = 3

    def __post_init__(self):
        if not self.max_future_s > 0:
            raise ValueError(f"max_future_s must be > 0, got {self.max_future_s}")
        if self.resync_frames < 1:
            raise ValueError(f"resync_frames must be >= 1, got {self.resync_frames}")


class StampGate:
    """Judges the stamps of one stream in arrival order; see the module docstring."""

    def __init__(self, limits: StampLimits | None = None):
        self.limits = limits or StampLimits()
        self._max_future_ns = int(self.limits.max_future_s * 1e9)
        self.last_ns: int | None = None
        self._last_arrival_ns = 0
        self.rejected_run = 0  # consecutive rejected stamps that follow one another
        self._run_last: tuple[int, int] | None = None  # (stamp, clock time) of the run's latest frame

    def horizon_ns(self, now_ns: int) -> int:
        """The latest stamp admitted at clock time ``now_ns``."""
        reference = int(now_ns)
        if self.last_ns is not None:
            progress = self.last_ns + max(now_ns - self._last_arrival_ns, 0)
            reference = max(reference, progress)
        return reference + self._max_future_ns

    def admit(self, stamp_ns: int, now_ns: int | None = None) -> str:
        """ADMITTED, RESYNC (admitted after too many rejections), OUT_OF_ORDER or FUTURE (rejected).

        Without a clock time ``now_ns`` only the order is checked (sparse streams downstream of fusion).
        """
        stamp_ns = int(stamp_ns)
        if self.last_ns is not None and stamp_ns <= self.last_ns:
            verdict = OUT_OF_ORDER
        elif now_ns is not None and stamp_ns > self.horizon_ns(int(now_ns)):
            verdict = FUTURE
        else:
            verdict = ADMITTED
        if verdict in REJECTED:
            follows = self._run_last is not None and self._run_last[0] < stamp_ns and (
                now_ns is None
                or stamp_ns <= self._run_last[0] + self._max_future_ns + max(now_ns - self._run_last[1], 0))
            if not follows:
                self.rejected_run = 0
            if self.rejected_run < self.limits.resync_frames:
                self.rejected_run += 1
                self._run_last = (stamp_ns, now_ns or 0)
                return verdict
            verdict = RESYNC
        self.last_ns, self._last_arrival_ns = stamp_ns, now_ns or 0
        self.rejected_run, self._run_last = 0, None
        return verdict
