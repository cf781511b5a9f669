"""The part of a dynamic block where the arm moves as in a gesture, from the hand's speed alone.

A live block starts where the hand leaves the previous pose and ends where it comes to
rest, so besides the gesture it holds the lead-in (moving to the gesture's start and
changing hand shape: slow, 0.4-0.8 s) and sometimes part of what follows. The gesture
itself is the fast part: its span runs from the first frame whose wrist speed exceeds
``rise`` of the block's peak speed, back while the speed keeps falling and stays above
``floor`` of the peak (the speed minimum between the lead-in and the gesture), to the
same point after the last such frame, widened by ``margin_frames`` on each side. numpy
and scipy only; the wrist position is the tracker's (`channels.POSITION`, cm).
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d

from gesture_hri import channels

RISE = 0.3  # a gesture's frames move faster than this fraction of the block's peak wrist speed
FLOOR = 0.15  # the span's ends are no slower than this fraction of the peak (or at a speed minimum)
MARGIN_FRAMES = 5  # frames added on each side of the span
SMOOTH_FRAMES = 9  # moving-average window of the wrist speed (frames)


def wrist_speed(frames, smooth_frames: int = SMOOTH_FRAMES) -> np.ndarray:
    """Smoothed wrist speed per frame (cm per frame; frame 0 takes 0), (n,) for frames (n, 28)."""
    position = np.asarray(frames, dtype=np.float64)[:, channels.POSITION]
    step = np.linalg.norm(np.diff(position, axis=0), axis=1)
    return uniform_filter1d(np.concatenate([[0.0], step]), max(int(smooth_frames), 1), mode="nearest")


def motion_span(frames, rise: float = RISE, floor: float = FLOOR, margin_frames: int = MARGIN_FRAMES,
                min_frames: int = 1) -> slice:
    """The slice of ``frames`` (n, 28) holding the gesture's fast movement; the whole block when the wrist never
    moves, or when the span would keep fewer than ``min_frames`` frames."""
    if not 0.0 < floor <= rise < 1.0:
        raise ValueError(f"need 0 < floor <= rise < 1, got floor {floor}, rise {rise}")
    n = len(frames)
    whole = slice(0, n)
    if n < 3:
        return whole
    speed = wrist_speed(frames)
    peak = float(speed.max())
    if not np.isfinite(peak) or peak <= 0.0:
        return whole
    fast = np.flatnonzero(speed > rise * peak)
    first, last = int(fast[0]), int(fast[-1])
    while first > 0 and speed[first] > floor * peak and speed[first - 1] < speed[first]:
        first -= 1
    while last < n - 1 and speed[last] > floor * peak and speed[last + 1] < speed[last]:
        last += 1
    span = slice(max(first - margin_frames, 0), min(last + margin_frames + 1, n))
    return span if span.stop - span.start >= min_frames else whole
