"""Per-channel standardisation of variable-length samples (training-set statistics)."""
import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from gesture_hri.channels import POSITION

MIN_STD = 1e-6


class ChannelScaler(TransformerMixin, BaseEstimator):
    """Standardise every channel of every frame with the mean / std of all training frames.

    Channels that are constant in the training data keep unit scale. ``rotation_`` (None, or a
    3x3 matrix set by enrolment: `motion_frame.set_user_rotation`) rotates the position channels
    of the local-frame frames first: the user's motion frame.
    """

    rotation_ = None  # class default: models saved before the attribute existed have none

    def fit(self, samples, y=None):
        frames = np.concatenate([np.asarray(s, dtype=np.float64) for s in samples])
        self.mean_ = frames.mean(axis=0)
        std = frames.std(axis=0)
        self.scale_ = np.where(std > MIN_STD, std, 1.0)
        return self

    def _rotated(self, frames: np.ndarray) -> np.ndarray:
        if self.rotation_ is None:
            return frames
        frames = frames.copy()
        frames[..., POSITION] = frames[..., POSITION] @ self.rotation_.T
        return frames

    def transform_frame(self, frame) -> np.ndarray:
        """Scale one frame (d,) or the frames (n, d) of a sample, without the fit check."""
        return (self._rotated(np.asarray(frame, dtype=np.float64)) - self.mean_) / self.scale_

    def transform(self, samples):
        check_is_fitted(self)
        return [(self._rotated(np.asarray(s, dtype=np.float64)) - self.mean_) / self.scale_ for s in samples]
