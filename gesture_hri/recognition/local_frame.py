"""The local-frame transform Psi of a dynamic-gesture sample (paper eq. "def-transform").

Every frame is expressed relative to the gesture's first frame: the position is
translated to the first frame's position and rotated about the vertical axis by
minus the first frame's yaw; the yaw becomes relative to the first yaw; the Euler
angles are unwrapped along time so a +179 -> -179 degree jump stays continuous.
Glove channels pass through unchanged.
"""
import numpy as np

from gesture_hri import channels as ch
from gesture_hri.recognition.stateless import StatelessTransformer


def _check_sample(sample) -> np.ndarray:
    sample = np.asarray(sample, dtype=np.float64)
    if sample.ndim != 2 or sample.shape[1] != ch.N_CHANNELS or len(sample) == 0:
        raise ValueError(f"a gesture sample must have shape (n>=1, {ch.N_CHANNELS}), got {sample.shape}")
    return sample


def _rotation_to_local(yaw0_deg: float) -> np.ndarray:
    """R_z(yaw0)^T: maps world displacements into the local frame."""
    c, s = np.cos(np.radians(yaw0_deg)), np.sin(np.radians(yaw0_deg))
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def to_local_frame(sample) -> np.ndarray:
    """Apply Psi to one sample (n, 28) -> (n, 28)."""
    sample = _check_sample(sample)
    out = sample.copy()
    rot = _rotation_to_local(sample[0, ch.YAW])
    out[:, ch.POSITION] = (sample[:, ch.POSITION] - sample[0, ch.POSITION]) @ rot.T
    angles = np.unwrap(sample[:, ch.ORIENTATION], period=360.0, axis=0)
    angles[:, 0] -= sample[0, ch.YAW]
    out[:, ch.ORIENTATION] = angles
    return out


class LocalFrameTracker:
    """Psi applied frame by frame: same result as `to_local_frame` on every prefix."""

    def __init__(self):
        self._first = None
        self._rot = None
        self._prev_raw = None
        self._prev_unwrapped = None

    def push(self, frame) -> np.ndarray:
        """Transform the next frame (28,) of the current gesture."""
        frame = np.asarray(frame, dtype=np.float64)
        if frame.shape != (ch.N_CHANNELS,):
            raise ValueError(f"a frame must have shape ({ch.N_CHANNELS},), got {frame.shape}")
        angles = frame[ch.ORIENTATION].copy()
        if self._first is None:
            self._first = frame.copy()
            self._rot = _rotation_to_local(frame[ch.YAW])
            unwrapped = angles
        else:
            delta = angles - self._prev_raw
            wrapped = np.mod(delta + 180.0, 360.0) - 180.0
            wrapped[(wrapped == -180.0) & (delta > 0)] = 180.0
            unwrapped = self._prev_unwrapped + np.where(np.abs(delta) < 180.0, delta, wrapped)
        self._prev_raw, self._prev_unwrapped = angles, unwrapped
        out = frame.copy()
        out[ch.POSITION] = self._rot @ (frame[ch.POSITION] - self._first[ch.POSITION])
        out[ch.ORIENTATION] = unwrapped
        out[ch.YAW] -= self._first[ch.YAW]
        return out


class LocalFrame(StatelessTransformer):
    """Transformer applying Psi to a list of samples (stateless)."""

    def transform(self, samples):
        return [to_local_frame(s) for s in samples]
