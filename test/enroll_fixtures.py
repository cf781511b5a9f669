"""Shared helpers of the enrolment tests: a small data directory, small base models, user files."""
import h5py
import numpy as np
from threadpoolctl import threadpool_limits

from gesture_hri.data.locate import DYNAMIC_FILES, STATIC_EULER_FILE
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.data.synthetic_static import generate_static
from gesture_hri.data.uc2017 import DynamicSet, StaticSet, save_dynamic
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.online_sequence import SequenceNetClassifier
from gesture_hri.recognition.static_models import StaticGestureClassifier
from gesture_hri.recognition.training import train_deployable

TRAIN_STATIC, EXCLUDED_STATIC, USER_STATIC = [201, 202], 203, 204  # synthetic static subjects (203 left out)
TRAIN_DYNAMIC, USER_DYNAMIC = [101, 102], 103  # synthetic dynamic subjects


def save_static(path, data: StaticSet) -> None:
    """An SG24 file in the UC2017 layout (MATLAB-transposed Predictors, Target and User rows)."""
    with h5py.File(path, "w") as f:
        f.create_dataset("Predictors", data=np.ascontiguousarray(data.frames.T))
        f.create_dataset("Target", data=data.labels.reshape(1, -1).astype(np.int8))
        f.create_dataset("User", data=data.subjects.reshape(1, -1).astype(np.int16))  # synthetic ids 201..: no int8


def small_models(role, seed, online):
    """Small, fast models of the deployed kinds (the enrolment keeps each base model's class and parameters)."""
    if role == "sg":
        return StaticGestureClassifier("knn", seed=seed)
    if role == "dg_online":
        return SequenceNetClassifier("lstm", dense=16, hidden=16, epochs=2, lr=3e-3, seed=seed)
    return FullGestureClassifier("ci", "lr", seed=seed)


def user_sets(per_class: int = 2):
    """The user's samples: ``per_class`` static frames and dynamic gestures of each class, of unseen subjects."""
    static = generate_static(n_subjects=4, reps_per_class=6, seed=0)
    static = static.subset(static.subjects == USER_STATIC)
    keep = np.concatenate([np.flatnonzero(static.labels == c)[:per_class] for c in range(1, 25)])
    dynamic = generate_dynamic(n_subjects=3, reps_per_class=per_class, seed=0, static_set=static)
    dynamic = dynamic.subset(dynamic.subjects == USER_DYNAMIC)
    return static.subset(keep), dynamic


def make_data_dir(directory):
    """A small UC2017-layout data directory: synthetic static subjects 201-203, dynamic 101-102 (6 per class)."""
    directory.mkdir(parents=True, exist_ok=True)
    static = generate_static(n_subjects=3, reps_per_class=6, seed=0)
    save_static(directory / STATIC_EULER_FILE, static)
    dynamic = generate_dynamic(n_subjects=2, reps_per_class=6, seed=0, static_set=static)
    save_dynamic(directory / DYNAMIC_FILES[0], dynamic)
    return directory


def make_base(directory, data_dir):
    """Small base models trained by `train_deployable` on ``data_dir`` without subject EXCLUDED_STATIC."""
    with threadpool_limits(1, user_api="blas"):
        # 4 segmented streams (fewer than the default): enough blocks and non-gesture samples for these small data,
        # and each enrolment re-derives them
        train_deployable(data_dir, directory, seed=0, progress=False, log=lambda *_: None, make_model=small_models,
                         exclude_subjects=[EXCLUDED_STATIC], segmented_streams=4)
    return directory


def write_user_files(directory, static: StaticSet | None, dynamic: DynamicSet | None):
    directory.mkdir(parents=True, exist_ok=True)
    if static is not None:
        save_static(directory / STATIC_EULER_FILE, static)
    if dynamic is not None:
        save_dynamic(directory / DYNAMIC_FILES[0], dynamic)
    return directory
