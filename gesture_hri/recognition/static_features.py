"""Static-gesture features: the 22 glove values, the pitch and (by default) the hand's up direction, standardised.

Feature sets (``StaticFeatures(features=...)``):

- ``glove22+pitch``: the paper's (its "Feature Extraction": all glove angles and the
  pitch, "to differentiate gestures with similar handshapes and distinct orientation");
- ``glove22+pitch+up`` (default since 2026-12-24): those and the world's vertical in the
  tracker's frame, (-sin p, cos p sin r, cos p cos r) from pitch p and roll r: which way
  the palm faces, without the heading (yaw) and without roll's wrap at +-180 degrees
  (chosen by leave-one-subject-out over subjects 1-6: docs/recognition.md, "SG features").
"""
import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from gesture_hri import channels as ch

PAPER_FEATURES, UP_FEATURES = "glove22+pitch", "glove22+pitch+up"
FEATURE_SETS = (PAPER_FEATURES, UP_FEATURES)
DEFAULT_FEATURES = UP_FEATURES
FEATURE_NAMES = {PAPER_FEATURES: tuple(ch.CHANNEL_NAMES[ch.GLOVE]) + ("pitch",),
                 UP_FEATURES: tuple(ch.CHANNEL_NAMES[ch.GLOVE]) + ("pitch", "up_x", "up_y", "up_z")}


def hand_up(frames) -> np.ndarray:
    """(N, 28) frames -> (N, 3): the world's vertical in the tracker's frame (intrinsic Z-Y-X yaw, pitch, roll).

    The third row of R = Rz(yaw) Ry(pitch) Rx(roll); it does not depend on the yaw.
    """
    pitch, roll = np.radians(frames[:, ch.PITCH]), np.radians(frames[:, ch.ROLL])
    return np.column_stack([-np.sin(pitch), np.cos(pitch) * np.sin(roll), np.cos(pitch) * np.cos(roll)])


def select_static_features(frames, features: str = DEFAULT_FEATURES) -> np.ndarray:
    """(N, 28) frames -> (N, k) raw features of the set ``features``: glove g1..g22, pitch (then the up vector)."""
    frames = np.asarray(frames, dtype=np.float64)
    if frames.ndim == 1:
        frames = frames[None, :]
    if frames.ndim != 2 or frames.shape[1] != ch.N_CHANNELS:
        raise ValueError(f"static frames must have shape (N, {ch.N_CHANNELS}), got {frames.shape}")
    if features not in FEATURE_SETS:
        raise ValueError(f"unknown static feature set '{features}'; choose from {FEATURE_SETS}")
    columns = [frames[:, ch.GLOVE], frames[:, ch.PITCH, None]]
    if features == UP_FEATURES:
        columns.append(hand_up(frames))
    return np.hstack(columns)


class StaticFeatures(TransformerMixin, BaseEstimator):
    """Select a feature set (``features``) and standardise it with the training-set mean and std."""

    def __init__(self, features: str = DEFAULT_FEATURES):
        self.features = features

    def fit(self, frames, y=None):
        feats = select_static_features(frames, self.features)
        self.mean_ = feats.mean(axis=0)
        std = feats.std(axis=0)
        self.scale_ = np.where(std > 1e-9, std, 1.0)
        return self

    def transform(self, frames):
        check_is_fitted(self)
        return (select_static_features(frames, self.features) - self.mean_) / self.scale_

    def __setstate__(self, state):
        super().__setstate__({"features": PAPER_FEATURES, **state})  # fitted before feature sets existed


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
