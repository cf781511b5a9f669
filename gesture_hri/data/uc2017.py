"""Loaders and writer for the UC2017 HDF5 files (static SG24, dynamic DG10).

The files were written by MATLAB, so h5py reads every array transposed (channels
first, samples last). The loaders return samples first, in the 28-channel layout
of :mod:`gesture_hri.channels`. See docs/data.md for the verified channel meanings.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
from scipy.spatial.transform import Rotation

from gesture_hri import channels

SG_CLASS_NAMES = tuple(f"SG{k}" for k in range(1, 25))
DG_CLASS_NAMES = tuple(f"DG{k}" for k in range(1, 11))
# Label of the non-gesture class (transitions, return motions, small adjustments) that the
# DG models learn from segmented streams; not a UC2017 class, never a command.
NON_GESTURE = "NG"

N_QUATERNION_CHANNELS = channels.N_CHANNELS + 1  # 3 position + 4 quaternion + 22 glove
_INT8 = np.iinfo(np.int8)


class UC2017Error(ValueError):
    """A UC2017 file is missing, unreadable or not in the expected layout."""


def _select(array, mask_or_index) -> np.ndarray:
    index = np.asarray(mask_or_index)
    if index.dtype == bool:
        if index.shape != (len(array),):
            raise IndexError(f"boolean mask of shape {index.shape} does not match {len(array)} samples")
        return np.flatnonzero(index)
    return np.atleast_1d(index).astype(np.int64)


@dataclass(frozen=True, eq=False)
class StaticSet:
    """Static gestures: one 28-channel frame per sample."""

    frames: np.ndarray  # (N, 28) float64
    labels: np.ndarray  # (N,) int64, 1..24
    subjects: np.ndarray  # (N,) int64
    source: Path | None
    class_names: tuple[str, ...] = SG_CLASS_NAMES
    synthetic: bool = False  # True for generated stand-in data (gesture_hri.data.synthetic_static)
    description: str = ""

    def __len__(self) -> int:
        return len(self.labels)

    def subset(self, mask_or_index) -> "StaticSet":
        """The samples selected by a boolean mask or an index array."""
        idx = _select(self.labels, mask_or_index)
        return StaticSet(self.frames[idx], self.labels[idx], self.subjects[idx], self.source, self.class_names,
                         self.synthetic, self.description)


@dataclass(frozen=True, eq=False)
class DynamicSet:
    """Dynamic gestures: variable-length sequences of 28-channel frames at 100 Hz."""

    samples: list[np.ndarray] = field(repr=False)  # each (n_i, 28) float64, no padding
    labels: np.ndarray  # (N,) int64, 1..10
    subjects: np.ndarray  # (N,) int64
    source: Path | None
    class_names: tuple[str, ...] = DG_CLASS_NAMES
    synthetic: bool = False
    description: str = ""
    lengths: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "lengths", np.array([len(s) for s in self.samples], dtype=np.int64))

    def __len__(self) -> int:
        return len(self.labels)

    def subset(self, mask_or_index) -> "DynamicSet":
        """The samples selected by a boolean mask or an index array."""
        idx = _select(self.labels, mask_or_index)
        return DynamicSet(
            [self.samples[i] for i in idx], self.labels[idx], self.subjects[idx], self.source,
            self.class_names, self.synthetic, self.description,
        )

    def padded(self, max_length: int | None = None) -> np.ndarray:
        """(N, max_length, 28) array, each sample zero-padded after its last frame."""
        length = int(self.lengths.max(initial=0)) if max_length is None else int(max_length)
        out = np.zeros((len(self.samples), length, channels.N_CHANNELS))
        for i, sample in enumerate(self.samples):
            n = min(len(sample), length)
            out[i, :n] = sample[:n]
        return out


def quaternion_frames_to_euler(frames: np.ndarray) -> np.ndarray:
    """Convert (N, 29) quaternion-file frames to the (N, 28) euler layout.

    Quaternion channels 3-6 are (w, x, y, z); yaw, pitch, roll are the intrinsic
    Z-Y-X angles in degrees. Frames without tracker data (position all zero,
    x = z = 0: subjects 1-2 had pitch only) store (sin(p/2), 0, -cos(p/2), 0) in
    the release; they map to yaw = roll = 0 and pitch p, as in the euler file.
    """
    frames = np.asarray(frames, dtype=np.float64)
    position, quat, glove = frames[:, 0:3], frames[:, 3:7], frames[:, 7:]
    euler = np.zeros((len(frames), 3))
    pitch_only = np.all(position == 0, axis=1) & (quat[:, 1] == 0) & (quat[:, 3] == 0)
    full = ~pitch_only
    if full.any():
        euler[full] = Rotation.from_quat(quat[full], scalar_first=True).as_euler("ZYX", degrees=True)
    pitch = np.degrees(2.0 * np.arctan2(quat[pitch_only, 0], -quat[pitch_only, 2]))
    euler[pitch_only, 1] = (pitch + 180.0) % 360.0 - 180.0  # q and -q are the same rotation
    return np.hstack([position, euler, glove])


def _open(path: Path) -> h5py.File:
    if not path.exists():
        raise UC2017Error(f"{path}: no such file")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise UC2017Error(f"{path}: not a readable HDF5 file ({exc})") from exc


def _read(f: h5py.File, path: Path, name: str) -> np.ndarray:
    if name not in f:
        raise UC2017Error(f"{path}: missing dataset '{name}' (has: {', '.join(sorted(f.keys())) or 'none'})")
    obj = f[name]
    if not isinstance(obj, h5py.Dataset):
        raise UC2017Error(f"{path}: '{name}' is a group, expected a dataset")
    try:
        return obj[()]
    except (OSError, ValueError, TypeError) as exc:
        raise UC2017Error(f"{path}: dataset '{name}' cannot be read ({exc})") from exc


def _row_vector(values: np.ndarray, path: Path, name: str, n: int) -> np.ndarray:
    values = np.asarray(values)
    if values.shape not in ((1, n), (n, 1), (n,)):
        raise UC2017Error(f"{path}: dataset '{name}' has shape {values.shape}, expected (1, {n})")
    if not np.issubdtype(values.dtype, np.number):
        raise UC2017Error(f"{path}: dataset '{name}' has non-numeric dtype {values.dtype}")
    flat = values.reshape(n)
    if not np.all(np.isfinite(flat)) or not np.all(flat == np.round(flat)):
        raise UC2017Error(f"{path}: dataset '{name}' must hold integers")
    return flat.astype(np.int64)


def _check_labels(labels: np.ndarray, path: Path, n_classes: int) -> None:
    bad = (labels < 1) | (labels > n_classes)
    if bad.any():
        raise UC2017Error(
            f"{path}: dataset 'Target' has labels outside 1..{n_classes} "
            f"(e.g. {labels[bad][0]} at sample {np.flatnonzero(bad)[0]})"
        )


def _check_finite(values: np.ndarray, path: Path, what: str) -> None:
    if not np.issubdtype(values.dtype, np.number):
        raise UC2017Error(f"{path}: dataset 'Predictors' has non-numeric dtype {values.dtype}")
    bad = ~np.isfinite(values)
    if bad.any():
        raise UC2017Error(f"{path}: dataset 'Predictors' has {int(bad.sum())} NaN/inf values ({what})")


def load_static(path) -> StaticSet:
    """Load SG24_dataset_euler.h5 (28 channels) or SG24_dataset.h5 (29, quaternion; converted)."""
    path = Path(path)
    with _open(path) as f:
        predictors = _read(f, path, "Predictors")
        target = _read(f, path, "Target")
        user = _read(f, path, "User")
    if predictors.ndim == 3:
        raise UC2017Error(f"{path}: 'Predictors' is 3-D {predictors.shape}: a dynamic-gesture file, use load_dynamic")
    if predictors.ndim != 2 or predictors.shape[0] not in (channels.N_CHANNELS, N_QUATERNION_CHANNELS):
        raise UC2017Error(
            f"{path}: dataset 'Predictors' has shape {predictors.shape}, expected "
            f"({channels.N_CHANNELS}, N) (euler) or ({N_QUATERNION_CHANNELS}, N) (quaternion)"
        )
    n = predictors.shape[1]
    if n == 0:
        raise UC2017Error(f"{path}: dataset 'Predictors' holds no samples")
    _check_finite(predictors, path, "static frames")
    frames = np.ascontiguousarray(predictors.T, dtype=np.float64)
    if frames.shape[1] == N_QUATERNION_CHANNELS:
        frames = quaternion_frames_to_euler(frames)
    labels = _row_vector(target, path, "Target", n)
    subjects = _row_vector(user, path, "User", n)
    _check_labels(labels, path, len(SG_CLASS_NAMES))
    return StaticSet(frames, labels, subjects, path, SG_CLASS_NAMES)


def sample_length(padded: np.ndarray) -> int:
    """True length of one zero-padded sample (max_length, channels): one past its last non-zero frame.

    A frame is padding only if every channel is exactly zero; single zero channels
    (absent position for subjects 1-2, a glove sensor reading 0) are real data.
    """
    nonzero = np.flatnonzero(np.any(padded != 0, axis=1))
    return int(nonzero[-1]) + 1 if nonzero.size else 0


def _attr_text(value) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return str(value)


def load_dynamic(path) -> DynamicSet:
    """Load a DG10_dataset*.h5 file: Predictors (max_length, 28|29, N), Target and User (1, N).

    Each sample's length comes from an optional 'Length' (1, N) dataset if present,
    else from :func:`sample_length` (trailing all-zero frames are padding).
    """
    path = Path(path)
    with _open(path) as f:
        predictors = _read(f, path, "Predictors")
        target = _read(f, path, "Target")
        user = _read(f, path, "User")
        length = _read(f, path, "Length") if "Length" in f else None
        synthetic = bool(int(f.attrs.get("synthetic", 0)))
        description = _attr_text(f.attrs.get("description", ""))
    if predictors.ndim != 3 or predictors.shape[1] not in (channels.N_CHANNELS, N_QUATERNION_CHANNELS):
        raise UC2017Error(
            f"{path}: dataset 'Predictors' has shape {predictors.shape}, expected "
            f"(max_length, {channels.N_CHANNELS}, N) as written by MATLAB"
        )
    max_length, _, n = predictors.shape
    if n == 0 or max_length == 0:
        raise UC2017Error(f"{path}: dataset 'Predictors' holds no samples")
    _check_finite(predictors, path, "dynamic frames")
    labels = _row_vector(target, path, "Target", n)
    subjects = _row_vector(user, path, "User", n)
    _check_labels(labels, path, len(DG_CLASS_NAMES))
    if length is not None:
        lengths = _row_vector(length, path, "Length", n)
        if np.any(lengths < 1) or np.any(lengths > max_length):
            raise UC2017Error(f"{path}: dataset 'Length' has values outside 1..{max_length}")
    else:
        lengths = None
    samples = []
    for i in range(n):
        padded = np.asarray(predictors[:, :, i], dtype=np.float64)
        n_i = int(lengths[i]) if lengths is not None else sample_length(padded)
        if n_i == 0:
            raise UC2017Error(f"{path}: sample {i} is all zeros (no frames)")
        sample = padded[:n_i]
        if sample.shape[1] == N_QUATERNION_CHANNELS:
            sample = quaternion_frames_to_euler(sample)
        samples.append(np.ascontiguousarray(sample))
    return DynamicSet(samples, labels, subjects, path, DG_CLASS_NAMES, synthetic, description)


def save_dynamic(path, ds: DynamicSet) -> None:
    """Write ``ds`` in the DG10 layout (MATLAB-transposed float64 Predictors, int8 Target/User).

    A 'Length' dataset is added only when some sample ends in an all-zero frame,
    which the padding rule could not recover. The file is written atomically.
    """
    path = Path(path)
    if len(ds.samples) == 0:
        raise UC2017Error(f"{path}: refusing to write an empty dynamic set")
    for i, sample in enumerate(ds.samples):
        if sample.ndim != 2 or sample.shape[1] != channels.N_CHANNELS or len(sample) == 0:
            raise UC2017Error(f"{path}: sample {i} has shape {sample.shape}, expected (n>0, {channels.N_CHANNELS})")
        if not np.all(np.isfinite(sample)):
            raise UC2017Error(f"{path}: sample {i} holds NaN/inf values")
    for name, values in (("Target", ds.labels), ("User", ds.subjects)):
        if np.any(values < _INT8.min) or np.any(values > _INT8.max):
            raise UC2017Error(f"{path}: '{name}' values do not fit int8 (the DG10 file type)")
    padded = ds.padded()  # (N, L, 28)
    predictors = np.ascontiguousarray(padded.transpose(1, 2, 0))  # (L, 28, N)
    needs_length = any(sample_length(s) != len(s) for s in ds.samples)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=path.name + ".", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp_name, "w") as f:
            f.create_dataset("Predictors", data=predictors, dtype=np.float64)
            f.create_dataset("Target", data=np.asarray(ds.labels).reshape(1, -1), dtype=np.int8)
            f.create_dataset("User", data=np.asarray(ds.subjects).reshape(1, -1), dtype=np.int8)
            if needs_length:
                f.create_dataset("Length", data=ds.lengths.reshape(1, -1), dtype=np.int16)
            f.attrs["synthetic"] = np.int8(1 if ds.synthetic else 0)
            if ds.description:
                f.attrs["description"] = ds.description
        os.replace(tmp_name, path)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise


def file_kind(path) -> str:
    """'static' or 'dynamic', from the rank of the file's Predictors dataset."""
    path = Path(path)
    with _open(path) as f:
        if "Predictors" not in f or not isinstance(f["Predictors"], h5py.Dataset):
            raise UC2017Error(f"{path}: missing dataset 'Predictors'")
        ndim = f["Predictors"].ndim
    if ndim == 2:
        return "static"
    if ndim == 3:
        return "dynamic"
    raise UC2017Error(f"{path}: dataset 'Predictors' is {ndim}-D, expected 2-D (static) or 3-D (dynamic)")
