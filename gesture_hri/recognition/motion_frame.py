"""A user's motion frame: the rotation that takes their dynamic gestures into the training population's frame.

People perform "move right" or "push forward" along their own axes: tilted, and turned against the
hand's yaw, from which the local frame (Psi) takes its heading. Enrolment measures that per user:
each enrolment sample's local-frame path, resampled to ``N_POINTS`` points in normalised time, is
matched with the mean path of its class over the training samples (its template), and the one
rotation that best takes all the user's points onto their templates (least squares, Kabsch:
`scipy.spatial.transform.Rotation.align_vectors`) is the user's motion frame, where it takes more than
the fit's noise off their distance (`is_significant`). The DG models then
rotate the user's local-frame positions by it before scaling (`ChannelScaler.rotation_`), live and
offline alike; the training subjects' data are not rotated.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from gesture_hri import channels as ch
from gesture_hri.recognition.local_frame import to_local_frame

N_POINTS = 16  # points per path (normalised time)
# A fitted rotation is used only when it takes at least this fraction off the paths' rms distance from their
# templates (the default of `EnrollmentParams.dg_motion_frame_min_gain`): three free angles take 0.1-7.1 % (median
# 0.8 %, 32 of 36 draws under 3 %) off a training performer's 2 samples per class against its own templates, where
# there is no rotation to find (docs/recognition.md, "The noise gate").
MIN_GAIN = 0.03


def path_points(sample, n_points: int = N_POINTS) -> np.ndarray:
    """(n_points, 3) local-frame positions of a sample (n, 28), linearly resampled over normalised time."""
    positions = to_local_frame(sample)[:, ch.POSITION]
    if len(positions) < 2:
        return np.repeat(positions[:1], n_points, axis=0)
    u, grid = np.linspace(0.0, 1.0, len(positions)), np.linspace(0.0, 1.0, n_points)
    return np.stack([np.interp(grid, u, positions[:, j]) for j in range(3)], axis=1)


def class_templates(samples, labels, n_points: int = N_POINTS) -> dict:
    """{label: (n_points, 3) mean path} of every label."""
    labels = np.asarray(labels)
    paths = np.stack([path_points(s, n_points) for s in samples])
    return {label: paths[labels == label].mean(axis=0) for label in np.unique(labels)}


def fit_user_rotation(samples, labels, templates: dict, n_points: int = N_POINTS) -> tuple[np.ndarray, float, float]:
    """(3x3 rotation taking the user's paths onto their classes' templates, rms distance in cm without it,
    rms with it).

    Labels without a template (e.g. a non-gesture class) are ignored; fewer than two usable samples give
    the identity. The fit is least squares: with it the paths are never farther from their templates.
    """
    pairs = [(s, label) for s, label in zip(samples, labels) if label in templates]
    if len(pairs) < 2:
        return np.eye(3), float("nan"), float("nan")
    user = np.concatenate([path_points(s, n_points) for s, _ in pairs])
    target = np.concatenate([templates[label] for _, label in pairs])
    rotation, _ = Rotation.align_vectors(target, user)
    matrix = rotation.as_matrix()

    def rms(m):
        return float(np.sqrt(np.mean(np.sum((user @ m.T - target) ** 2, axis=1))))

    return matrix, rms(np.eye(3)), rms(matrix)


def is_significant(rms_without: float, rms_with: float, min_gain: float = MIN_GAIN) -> bool:
    """Whether a fit that took the paths from ``rms_without`` to ``rms_with`` (cm) found more than noise (False
    without a fit: NaN distances)."""
    return bool(np.isfinite(rms_without) and np.isfinite(rms_with) and rms_with <= (1.0 - min_gain) * rms_without)


def rotation_deg(matrix) -> float:
    """Angle of a rotation matrix in degrees."""
    return float(np.degrees(Rotation.from_matrix(np.asarray(matrix)).magnitude()))


def in_user_frame(sample, matrix) -> np.ndarray:
    """The local-frame sample (Psi) with its positions rotated by ``matrix``; Psi leaves it as it is."""
    local = to_local_frame(sample)
    local[:, ch.POSITION] = local[:, ch.POSITION] @ np.asarray(matrix).T
    return local


def scaler_of(model):
    """The `ChannelScaler` that a DG model applies to local-frame frames (full-gesture pipeline or online model)."""
    pipeline = getattr(model, "pipeline_", None)
    if pipeline is not None and "channelscaler" in pipeline.named_steps:
        return pipeline.named_steps["channelscaler"]
    scaler = getattr(model, "channels_", None)
    if scaler is None:
        raise TypeError(f"{type(model).__name__} has no channel scaler to carry a user's motion frame")
    return scaler


def set_user_rotation(model, matrix) -> None:
    """Make ``model`` rotate the local-frame positions it is given by ``matrix`` (None: no rotation); a
    full-gesture model's prior (`FullGestureClassifier.prior_`) too."""
    rotation = None if matrix is None else np.asarray(matrix, dtype=np.float64)
    scaler_of(model).rotation_ = rotation
    prior = getattr(model, "prior_", None)
    if prior is not None:
        prior.named_steps["channelscaler"].rotation_ = rotation

