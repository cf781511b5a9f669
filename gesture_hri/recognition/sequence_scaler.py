"""Per-channel standardisation of variable-length samples (training-set statistics)."""
import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

MIN_STD = 1e-6


class ChannelScaler(TransformerMixin, BaseEstimator):
    """Standardise every channel of every frame with the mean / std of all training frames.

    Channels that are constant in the training data keep unit scale.
    """

    def fit(self, samples, y=None):
        frames = np.concatenate([np.asarray(s, dtype=np.float64) for s in samples])
        self.mean_ = frames.mean(axis=0)
        std = frames.std(axis=0)
        self.scale_ = np.where(std > MIN_STD, std, 1.0)
        return self

    def transform_frame(self, frame) -> np.ndarray:
        """Scale one frame (d,)."""
        return (np.asarray(frame, dtype=np.float64) - self.mean_) / self.scale_

    def transform(self, samples):
        check_is_fitted(self)
        return [(np.asarray(s, dtype=np.float64) - self.mean_) / self.scale_ for s in samples]
