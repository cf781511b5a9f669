"""CI features: a sample resampled to a fixed number of frames by cubic interpolation."""
import numpy as np
from scipy.interpolate import CubicSpline

from gesture_hri.recognition.stateless import StatelessTransformer


def cubic_resample(sample, n_knots: int = 20) -> np.ndarray:
    """Resample (n, d) to (n_knots, d) with a cubic spline over normalised time [0, 1]."""
    sample = np.asarray(sample, dtype=np.float64)
    if sample.ndim != 2 or len(sample) == 0:
        raise ValueError(f"a sample must have shape (n>=1, d), got {sample.shape}")
    if len(sample) == 1:
        return np.repeat(sample, n_knots, axis=0)
    t = np.linspace(0.0, 1.0, len(sample))
    return CubicSpline(t, sample, axis=0)(np.linspace(0.0, 1.0, n_knots))


class CubicResample(StatelessTransformer):
    """List of (n_i, d) samples -> (N, n_knots * d): resampled frames concatenated in time order."""

    def __init__(self, n_knots: int = 20):
        self.n_knots = n_knots

    def transform(self, samples):
        return np.stack([cubic_resample(s, self.n_knots).ravel() for s in samples])
