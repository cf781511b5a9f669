"""Static-gesture features: the 22 glove values and the pitch, standardised."""
import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from gesture_hri import channels as ch

FEATURE_NAMES = tuple(ch.CHANNEL_NAMES[ch.GLOVE]) + ("pitch",)


def select_static_features(frames) -> np.ndarray:
    """(N, 28) frames -> (N, 23) raw features: glove g1..g22 then pitch."""
    frames = np.asarray(frames, dtype=np.float64)
    if frames.ndim == 1:
        frames = frames[None, :]
    if frames.ndim != 2 or frames.shape[1] != ch.N_CHANNELS:
        raise ValueError(f"static frames must have shape (N, {ch.N_CHANNELS}), got {frames.shape}")
    return np.column_stack([frames[:, ch.GLOVE], frames[:, ch.PITCH]])


class StaticFeatures(TransformerMixin, BaseEstimator):
    """Select glove + pitch and standardise with the training-set mean and std."""

    def fit(self, frames, y=None):
        feats = select_static_features(frames)
        self.mean_ = feats.mean(axis=0)
        std = feats.std(axis=0)
        self.scale_ = np.where(std > 1e-9, std, 1.0)
        return self

    def transform(self, frames):
        check_is_fitted(self)
        return (select_static_features(frames) - self.mean_) / self.scale_


class UserGloveCalibration(TransformerMixin, BaseEstimator):
    """Standardise the glove channels of (N, 28) frames with one user's own per-sensor mean / std.

    Fitted on unlabelled frames of that user (a calibration recording); other channels
    pass through unchanged.
    """

    def fit(self, frames, y=None):
        glove = np.asarray(frames, dtype=np.float64)[:, ch.GLOVE]
        if len(glove) < 2:
            raise ValueError(f"user calibration needs at least 2 frames, got {len(glove)}")
        self.mean_ = glove.mean(axis=0)
        std = glove.std(axis=0)
        self.scale_ = np.where(std > 1e-9, std, 1.0)
        return self

    def transform(self, frames):
        check_is_fitted(self)
        out = np.array(frames, dtype=np.float64, copy=True)
        out[:, ch.GLOVE] = (out[:, ch.GLOVE] - self.mean_) / self.scale_
        return out

    @staticmethod
    def per_subject(frames, subjects) -> np.ndarray:
        """Calibrate every subject's frames with that subject's own statistics."""
        out = np.array(frames, dtype=np.float64, copy=True)
        for s in np.unique(subjects):
            rows = subjects == s
            out[rows] = UserGloveCalibration().fit(frames[rows]).transform(frames[rows])
        return out
