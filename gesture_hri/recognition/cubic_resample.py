"""CI features: a sample resampled to a fixed number of frames by cubic interpolation."""
import numpy as np
from scipy.interpolate import CubicSpline
from scipy.linalg import solve_banded

from gesture_hri.recognition.stateless import StatelessTransformer


def cubic_resample(sample, n_knots: int = 20) -> np.ndarray:
    """Resample (n, d) to (n_knots, d) with a not-a-knot cubic spline over normalised time [0, 1].

    The values of scipy's ``CubicSpline(linspace(0, 1, n), sample)(linspace(0, 1, n_knots))``
    (``test/test_features.py`` checks them for n = 4 ... 400): for n >= 4 the spline's slopes
    come from one banded solve (scipy's) on the uniform grid and are evaluated in Hermite form,
    without building a spline object, whose set-up costs ten times the arithmetic (a live
    block is resampled once per lead crop when it ends); scipy itself for n < 4.
    """
    sample = np.asarray(sample, dtype=np.float64)
    if sample.ndim != 2 or len(sample) == 0:
        raise ValueError(f"a sample must have shape (n>=1, d), got {sample.shape}")
    n = len(sample)
    if n == 1:
        return np.repeat(sample, n_knots, axis=0)
    if n < 4:
        t = np.linspace(0.0, 1.0, n)
        return CubicSpline(t, sample, axis=0)(np.linspace(0.0, 1.0, n_knots))
    if not np.all(np.isfinite(sample)):
        raise ValueError("`y` must contain only finite values.")
    h = 1.0 / (n - 1)
    slope = np.diff(sample, axis=0) / h
    # scipy's not-a-knot system on a uniform grid (scipy.interpolate.CubicSpline, banded form)
    bands = np.empty((3, n))
    bands[0, 2:], bands[1, 1:-1], bands[2, :-2] = h, 4.0 * h, h
    bands[1, 0], bands[0, 1] = h, 2.0 * h
    bands[1, -1], bands[2, -2] = h, 2.0 * h
    rhs = np.empty_like(sample)
    rhs[1:-1] = 3.0 * h * (slope[:-1] + slope[1:])
    rhs[0] = h * (5.0 * slope[0] + slope[1]) / 2.0
    rhs[-1] = h * (slope[-2] + 5.0 * slope[-1]) / 2.0
    s = solve_banded((1, 1), bands, rhs, overwrite_ab=True, overwrite_b=True, check_finite=False)
    # Hermite form of each interval's cubic, evaluated at the knots
    x = np.linspace(0.0, 1.0, n_knots) * (n - 1)
    k = np.minimum(x.astype(np.intp), n - 2)
    u = (x - k)[:, None]
    y0, y1, s0, s1 = sample[k], sample[k + 1], s[k] * h, s[k + 1] * h
    return (y0 * (1 + 2 * u) * (1 - u) ** 2 + s0 * u * (1 - u) ** 2 + y1 * u ** 2 * (3 - 2 * u)
            - s1 * u ** 2 * (1 - u))


class CubicResample(StatelessTransformer):
    """List of (n_i, d) samples -> (N, n_knots * d): resampled frames concatenated in time order."""

    def __init__(self, n_knots: int = 20):
        self.n_knots = n_knots

    def transform(self, samples):
        return np.stack([cubic_resample(s, self.n_knots).ravel() for s in samples])
