"""PV features: the first principal vector of a sample prefix, batch and incremental.

The principal vector of frames x_1..x_j (j >= 2) is the eigenvector of their
covariance matrix with the largest eigenvalue (= the first right singular vector
of the centred frames). Its sign is fixed so that the component of largest
magnitude is positive, identically in the batch and the incremental paths.
A prefix of one frame has no direction: its PV is the zero vector.
"""
import numpy as np

from gesture_hri.recognition.stateless import StatelessTransformer


def _fix_sign(vectors: np.ndarray) -> np.ndarray:
    idx = np.argmax(np.abs(vectors), axis=-1)
    signs = np.sign(np.take_along_axis(vectors, idx[..., None], axis=-1))
    signs[signs == 0] = 1.0
    return vectors * signs


def principal_vector(frames) -> np.ndarray:
    """First principal vector of (n, d) frames by SVD of the centred data."""
    frames = np.asarray(frames, dtype=np.float64)
    if len(frames) < 2:
        return np.zeros(frames.shape[1])
    _, _, vt = np.linalg.svd(frames - frames.mean(axis=0), full_matrices=False)
    return _fix_sign(vt[0])


def prefix_principal_vectors(frames) -> np.ndarray:
    """PV of every prefix frames[:j], j = 1..n, in one vectorised pass -> (n, d)."""
    frames = np.asarray(frames, dtype=np.float64)
    n, d = frames.shape
    counts = np.arange(1, n + 1)[:, None]
    means = np.cumsum(frames, axis=0) / counts
    second = np.cumsum(frames[:, :, None] * frames[:, None, :], axis=0) / counts[:, :, None]
    cov = second - means[:, :, None] * means[:, None, :]
    _, vecs = np.linalg.eigh(cov)
    out = _fix_sign(vecs[:, :, -1])
    out[0] = 0.0
    return out


class IncrementalPrincipalVector:
    """Running PV of a growing sample: O(d^2) update + one d x d eigh per frame.

    Keeps the running mean and scatter matrix (Welford update), so the cost per
    frame does not depend on how many frames the gesture already has.
    """

    def __init__(self, n_channels: int):
        self.n = 0
        self.mean = np.zeros(n_channels)
        self.scatter = np.zeros((n_channels, n_channels))

    def push(self, frame) -> np.ndarray:
        """Add one frame and return the PV of all frames so far."""
        frame = np.asarray(frame, dtype=np.float64)
        self.n += 1
        delta = frame - self.mean
        self.mean = self.mean + delta / self.n
        self.scatter += np.outer(delta, frame - self.mean)
        if self.n < 2:
            return np.zeros_like(self.mean)
        _, vecs = np.linalg.eigh(self.scatter)
        return _fix_sign(vecs[:, -1])


class PrincipalVectorFeatures(StatelessTransformer):
    """List of samples -> (N, d): the PV of each whole sample (PV-FULL)."""

    def transform(self, samples):
        return np.stack([principal_vector(s) for s in samples])
