"""Motion measures of fused hand frames over a sliding window (velocities and accelerations).

For each frame, the velocity and acceleration of the tracker position (cm) and of
the 22 glove sensors are estimated by a Savitzky-Golay fit (quadratic,
``scipy.signal.savgol_coeffs``) over a window of ``window`` frames centred on the
frame, as Euclidean norms over the channels: the measure of a frame is known
``delay = window // 2`` frames later (the detection lag), and it is unbiased and
far less noisy than a one-sided estimate. Time is counted in frames at the nominal glove
rate ``frame_rate_hz`` (stamps are not used), so a replay at another speed gives
the same measures. Each measure is divided by its threshold: a frame moves when
any normalised measure exceeds 1. The acceleration terms catch the sudden
reversals of direction inside a gesture, where the velocity passes through zero.
"""
from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass, fields

import numpy as np

from gesture_hri import channels

MEASURES = ("position_velocity", "position_acceleration", "glove_velocity", "glove_acceleration")
UNITS = {"position_velocity": "cm/s", "position_acceleration": "cm/s^2",
         "glove_velocity": "raw/s", "glove_acceleration": "raw/s^2"}


@dataclass(frozen=True)
class MotionThresholds:
    """Thresholds of the four motion measures (units in ``UNITS``); all must be > 0."""

    position_velocity: float = 4.0
    position_acceleration: float = 150.0
    glove_velocity: float = 60.0
    glove_acceleration: float = 3000.0

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"motion threshold {f.name} must be a finite number > 0, got {value!r}")

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in MEASURES], dtype=np.float64)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class MotionMeasure:
    """Normalised measures of one frame (``ratios`` in ``MEASURES`` order)."""

    ratios: np.ndarray  # (4,)

    @property
    def moving(self) -> bool:
        return bool(np.max(self.ratios) > 1.0)

    @property
    def velocity_ratio(self) -> float:
        return float(max(self.ratios[0], self.ratios[2]))

    @property
    def acceleration_ratio(self) -> float:
        return float(max(self.ratios[1], self.ratios[3]))


def derivative_filters(window: int, frame_rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Savitzky-Golay weights (oldest frame first) of the 1st and 2nd derivative at the window's centre."""
    if window < 5 or window % 2 == 0:
        raise ValueError(f"window must be an odd number of frames >= 5, got {window}")
    if not frame_rate_hz > 0:
        raise ValueError(f"frame_rate_hz must be > 0, got {frame_rate_hz}")
    # imported here: scipy.signal takes ~1 s to import, and the modules that only need this
    # module's constants and event codes (the decision node, the scorers) never build a filter
    from scipy.signal import savgol_coeffs

    dt = 1.0 / frame_rate_hz
    # use="dot": weights to take a dot product with the window, oldest sample first.
    velocity = savgol_coeffs(window, 2, deriv=1, delta=dt, pos=window // 2, use="dot")
    acceleration = savgol_coeffs(window, 2, deriv=2, delta=dt, pos=window // 2, use="dot")
    return velocity, acceleration


def raw_measures(frames: np.ndarray, window: int = 15, frame_rate_hz: float = channels.GLOVE_RATE_HZ) -> np.ndarray:
    """Unnormalised measures (n, 4) of a run of valid frames (n, 28); the first and last window//2 rows are NaN."""
    frames = np.asarray(frames, dtype=np.float64)
    if frames.ndim != 2 or frames.shape[1] != channels.N_CHANNELS:
        raise ValueError(f"frames must be (n, {channels.N_CHANNELS}), got {frames.shape}")
    wv, wa = derivative_filters(window, frame_rate_hz)
    n = len(frames)
    out = np.full((n, len(MEASURES)), np.nan)
    if n < window:
        return out
    windows = np.lib.stride_tricks.sliding_window_view(frames, window, axis=0)  # (n-w+1, 28, w)
    vel = windows @ wv
    acc = windows @ wa
    rows = slice(window // 2, n - window // 2)
    out[rows, 0] = np.linalg.norm(vel[:, channels.POSITION], axis=1)
    out[rows, 1] = np.linalg.norm(acc[:, channels.POSITION], axis=1)
    out[rows, 2] = np.linalg.norm(vel[:, channels.GLOVE], axis=1)
    out[rows, 3] = np.linalg.norm(acc[:, channels.GLOVE], axis=1)
    return out


class MotionDetector:
    """Online motion measures: push one fused frame at a time (see the module docstring).

    ``update`` returns the measures of the frame ``delay`` frames back (the window's
    centre). An invalid frame (any NaN, e.g. channels 0-5 of a stale-tracker frame)
    carries no motion information: it empties the window, and the next
    ``window - 1`` frames give no measure either (``update`` returns None until the
    window is full again).
    """

    def __init__(self, thresholds: MotionThresholds | None = None, window: int = 15,
                 frame_rate_hz: float = channels.GLOVE_RATE_HZ):
        self.thresholds = thresholds or MotionThresholds()
        self.window = int(window)
        self.frame_rate_hz = float(frame_rate_hz)
        self._wv, self._wa = derivative_filters(self.window, self.frame_rate_hz)
        self.delay = self.window // 2
        self._frames: deque[np.ndarray] = deque(maxlen=self.window)

    def reset(self) -> None:
        self._frames.clear()

    def update(self, frame) -> MotionMeasure | None:
        """Add one frame (28,); the normalised measures of the frame ``delay`` back, or None without a full window."""
        frame = np.asarray(frame, dtype=np.float64)
        if frame.shape != (channels.N_CHANNELS,) or not np.all(np.isfinite(frame)):
            self.reset()
            return None
        self._frames.append(frame)
        if len(self._frames) < self.window:
            return None
        block = np.stack(self._frames, axis=1)  # (28, w), oldest first
        vel, acc = block @ self._wv, block @ self._wa
        raw = np.array([np.linalg.norm(vel[channels.POSITION]), np.linalg.norm(acc[channels.POSITION]),
                        np.linalg.norm(vel[channels.GLOVE]), np.linalg.norm(acc[channels.GLOVE])])
        return MotionMeasure(raw / self.thresholds.as_array())
