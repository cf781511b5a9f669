"""Enrolment: adapt the deployable models to one user from a few labelled samples of theirs.

The training data of the base models are re-derived from their metadata
(``training_data``, checked against ``data_hash``), the user's samples are added
with extra weight (``EnrollmentParams``), and:

- ``sg``: every subject's glove channels are standardised with that subject's own
  statistics (the user's from their enrolment frames: `UserGloveCalibration`), and the
  extra trees are refitted on training frames + the user's frames;
- ``dg_full``: the CI full-gesture model (extra trees) is refitted on training samples + the user's samples, and its scores
  blended with the base model's (``dg_full_prior_weight``: the base keeps what the refit's own
  variance would cost the training subjects);
- ``dg_online``: the LSTM is fine-tuned a few epochs on training + the user's samples
  (other online models are refitted);
- both DG models first take the user's motion frame: the rotation of their gestures'
  paths onto the training population's (`motion_frame`), applied to the user's samples
  here and to everything the enrolled models are given.

A role without user samples is copied unchanged. Every class of a given kind needs
at least ``min_per_class`` user samples, otherwise the enrolment is refused (a model
adapted to part of the classes would drift towards them), and so is a kind whose labels
the base models find unlikely on more than half the samples (`check_agreement`: wrong
labels, or a session that did not follow its prompts). The result is a complete
models directory (written atomically) with ``enrollment.json`` and, in every adapted
model's ``model.json``, an ``enrollment`` entry (base directory, user data hash).
See docs/recognition.md, "Enrolment".
"""
from __future__ import annotations

import json
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from threadpoolctl import threadpool_limits

from gesture_hri.atomic_io import atomic_output_dir
from gesture_hri.data.locate import DYNAMIC_FILES, STATIC_EULER_FILE, STATIC_QUATERNION_FILE
from gesture_hri.data.uc2017 import (NON_GESTURE, DynamicSet, StaticSet, UC2017Error, file_kind, load_dynamic,
                                    load_static)
from gesture_hri.online.motion_span import motion_span
from gesture_hri.recognition.deployed import LEAD_CROP_MIN_FRAMES
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.motion_frame import (MIN_GAIN, class_templates, fit_user_rotation, in_user_frame,
                                                  is_significant, rotation_deg, set_user_rotation)
from gesture_hri.recognition.persistence import ModelFormatError, data_hash, load_model, read_metadata
from gesture_hri.recognition.training import (INDEX_FILE, ROLES, holdout_metrics, holdout_split, role_training_data,
                                              segmented_training_samples, training_sets, write_index)

ENROLLMENT_FILE = "enrollment.json"
REPORT_FILE = "enrollment_report.json"
KIND_OF_ROLE = {"sg": "static", "dg_online": "dynamic", "dg_full": "dynamic"}
AGREEMENT_TOP = 3  # a user's label "agrees" with the base models when among their 3 most likely classes
MAX_FORGETTING = 0.01  # accuracy on the training subjects' hold-out may drop by at most 1 point


class EnrollmentError(ValueError):
    """Enrolment input (base models, user data, output directory) that cannot give a sound model."""


@dataclass(frozen=True)
class EnrollmentParams:
    """How strongly the user's samples count (chosen in docs/recognition.md, "Enrolment")."""

    sg_calibration: bool = True  # standardise each subject's glove channels with their own statistics
    sg_copies: int = 20  # each user SG frame enters the extra trees this many times
    dg_motion_frame: bool = True  # rotate the user's DG paths into the training population's frame
    dg_motion_frame_min_gain: float = MIN_GAIN  # ... where the rotation takes this much off their distance (noise)
    dg_copies: int = 5  # each user DG sample enters the DG training set this many times
    dg_full_prior_weight: float = 0.3  # the base full-gesture model's weight in the enrolled one's scores (0: none)
    lstm_epochs: int = 2  # fine-tuning epochs of the online LSTM
    lstm_lr: float = 1e-4  # small: the user refits the full-gesture model; the LSTM keeps what it learnt (docs)
    min_per_class: int = 1  # user samples needed per class of a kind that is given (0: any)
    min_agreement: float = 0.5  # least fraction of user samples whose label the base models find likely
    seed: int = 0

    def __post_init__(self):
        for name in ("sg_copies", "dg_copies", "lstm_epochs"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.min_per_class < 0 or not 0 <= self.min_agreement <= 1:
            raise ValueError("min_per_class must be >= 0 and min_agreement within [0, 1]")
        if not self.lstm_lr > 0:
            raise ValueError(f"lstm_lr must be > 0, got {self.lstm_lr}")
        if not 0 <= self.dg_full_prior_weight < 1:
            raise ValueError(f"dg_full_prior_weight must be in [0, 1), got {self.dg_full_prior_weight}")
        if not 0 <= self.dg_motion_frame_min_gain < 1:
            raise ValueError(f"dg_motion_frame_min_gain must be in [0, 1), got {self.dg_motion_frame_min_gain}")


@dataclass
class UserSamples:
    """A user's labelled samples: static frames and/or dynamic gestures (either may be None)."""

    static: StaticSet | None = None
    dynamic: DynamicSet | None = None
    source: str = ""

    def hash(self) -> str:
        parts = []
        if self.static is not None:
            parts += [self.static.frames, self.static.labels]
        if self.dynamic is not None:
            parts += [self.dynamic.samples, self.dynamic.labels]
        return data_hash(*parts)

    def counts(self) -> dict:
        out = {}
        for kind, data in (("static", self.static), ("dynamic", self.dynamic)):
            if data is not None:
                names, counts = np.unique(data.labels, return_counts=True)
                out[kind] = {data.class_names[int(c) - 1]: int(n) for c, n in zip(names, counts)}
        return out


def load_user_data(path) -> UserSamples:
    """The user's samples from an SG24 file, a DG10 file, or a directory holding one or both (UC2017 layout)."""
    path = Path(path)
    if path.is_dir():
        names = (STATIC_EULER_FILE, STATIC_QUATERNION_FILE) + DYNAMIC_FILES
        files = [path / n for n in names if (path / n).is_file()] or sorted(path.glob("*.h5"))
    elif path.is_file():
        files = [path]
    else:
        raise EnrollmentError(f"{path}: no such file or directory")
    if not files:
        raise EnrollmentError(f"{path}: no SG24 / DG10 file (.h5) in this directory")
    found = {}
    for f in files:
        try:
            kind = file_kind(f)
            if kind in found:
                continue  # the euler file came first; the quaternion copy holds the same samples
            found[kind] = load_static(f) if kind == "static" else load_dynamic(f)
        except UC2017Error as exc:
            raise EnrollmentError(str(exc)) from None
    return UserSamples(found.get("static"), found.get("dynamic"), str(path))


def without_non_gestures(user: UserSamples, class_names: dict, log=print) -> UserSamples:
    """``user`` without its non-gesture samples (a guided session's transitions) when the base's DG models have no
    non-gesture class (trained without segmented streams): such a model has nothing to map them to."""
    data = user.dynamic
    if data is None or NON_GESTURE in class_names["dynamic"] or NON_GESTURE not in data.class_names:
        return user
    keep = np.asarray(data.labels) != data.class_names.index(NON_GESTURE) + 1
    if np.all(keep):
        return user
    log(f"{user.source}: {int(np.sum(~keep))} non-gesture samples left out (the base DG models have no "
        f"{NON_GESTURE} class)")
    kept = DynamicSet([s for s, k in zip(data.samples, keep) if k], np.asarray(data.labels)[keep],
                      np.asarray(data.subjects)[keep], data.source,
                      data.class_names[:-1] if data.class_names[-1] == NON_GESTURE else data.class_names) \
        if np.any(keep) else None
    return UserSamples(user.static, kept, user.source)


def labels_for(base_names, data) -> np.ndarray:
    """``data``'s labels as the base model's class indices (1-based), matched by class name."""
    names = list(base_names)
    return np.array([names.index(data.class_names[int(c) - 1]) + 1 for c in data.labels], dtype=np.int64)


def _ng_label(base_names) -> int:
    """The base model's non-gesture class index (1-based), -1 when it has none."""
    return list(base_names).index(NON_GESTURE) + 1 if NON_GESTURE in base_names else -1


def check_user_samples(user: UserSamples, class_names: dict, params: EnrollmentParams) -> None:
    """Refuse user samples that would give a silently worse model: no samples, unknown or missing classes."""
    if user.static is None and user.dynamic is None:
        raise EnrollmentError(f"{user.source or 'user data'}: no static or dynamic samples")
    for kind, data in (("static", user.static), ("dynamic", user.dynamic)):
        if data is None:
            continue
        names = class_names[kind]
        labels = [data.class_names[int(c) - 1] if 1 <= int(c) <= len(data.class_names) else str(c)
                  for c in data.labels]
        unknown = sorted(set(labels) - set(names))
        if unknown:
            raise EnrollmentError(f"{user.source}: {kind} labels {unknown} are not classes of the base models "
                                  f"({names[0]}..{names[-1]})")
        counts = {n: labels.count(n) for n in names if n != NON_GESTURE}  # no user samples of non-gestures
        short = [n for n, c in counts.items() if c < params.min_per_class]
        if short:
            raise EnrollmentError(
                f"{user.source}: {kind} classes {short} have fewer than {params.min_per_class} sample(s); "
                f"enrolment needs every class of a kind it adapts (give all of them, or leave that kind out)")


@dataclass
class BaseModels:
    """A base models directory: per role its metadata, and the re-derived training data with its split."""

    directory: Path
    metadata: dict
    data: dict  # role -> StaticSet / DynamicSet
    split: dict  # role -> (train indices, hold-out indices)
    segmented: object = None  # SegmentedSamples the DG models were also trained on (None: trained without)


def read_base(base_dir) -> dict:
    """Per-role metadata of a models directory (ModelFormatError -> EnrollmentError)."""
    base_dir = Path(base_dir)
    try:
        index = json.loads((base_dir / INDEX_FILE).read_text())
        return {role: read_metadata(base_dir / index[role]) for role in ROLES}
    except FileNotFoundError:
        raise EnrollmentError(f"{base_dir}: not a models directory (no {INDEX_FILE}; run `gesture-hri train`)") from None
    except (KeyError, TypeError, json.JSONDecodeError, ModelFormatError) as exc:
        raise EnrollmentError(f"{base_dir}: invalid models directory ({exc})") from None


def rederive_training_data(base_dir, metadata: dict) -> BaseModels:
    """Rebuild the data the base models were trained on; fails if they are not available (hash differs)."""
    recipes = {role: meta.get("training_data") for role, meta in metadata.items()}
    if any(r is None for r in recipes.values()):
        raise EnrollmentError(f"{base_dir}: the models record no training_data (trained by an older "
                              f"`gesture-hri train`); retrain them to enrol")
    recipe = recipes["sg"]
    try:
        sources, _ = training_sets(recipe["data_dir"], recipe["seed"], recipe["exclude_subjects"],
                                   recipe.get("synthetic_static", False), log=lambda *_: None)
    except (OSError, ValueError) as exc:
        raise EnrollmentError(f"{base_dir}: the base models' training data are not available ({exc})") from None
    split = {}
    for role in ROLES:
        data = sources[role]
        X = data.frames if role == "sg" else data.samples
        if data_hash(X, data.labels, data.subjects) != metadata[role].get("data_hash"):
            raise EnrollmentError(
                f"{base_dir}: the training data of '{role}' re-derived from {recipe['data_dir'] or 'generated data'} "
                f"(seed {recipe['seed']}) differ from those the model was trained on (data_hash); "
                f"the base models' data are not available here")
        split[role] = holdout_split(data, metadata[role].get("seed", recipe["seed"]))
    segmented = None
    if recipe.get("segmented_streams", 0):  # as `train_deployable` cut them from its training part
        segmented = segmented_training_samples(sources["sg"].subset(split["sg"][0]),
                                               sources["dg_full"].subset(split["dg_full"][0]), recipe["seed"],
                                               recipe["segmented_streams"], log=lambda *_: None)
    return BaseModels(Path(base_dir), metadata, sources, split, segmented)


def _rows(X, idx):
    return X[idx] if isinstance(X, np.ndarray) else [X[i] for i in idx]


USER_ID = -1  # subject id of the user's samples among the training subjects'


def _adapt(role: str, base_model, train, user_X, user_y, params: EnrollmentParams):
    """The role's model adapted to the user's samples (a new estimator); ``train`` = (X, y, subjects)."""
    train_X, train_y, train_subjects = train
    base_params = base_model.get_params(deep=False)  # a file's older defaults already applied (`legacy_params`)
    copies = params.sg_copies if role == "sg" else params.dg_copies
    y = np.concatenate([train_y, np.repeat(user_y, copies)])
    if role == "sg":
        X = np.concatenate([train_X, np.repeat(user_X, copies, axis=0)])
        subjects = np.concatenate([train_subjects, np.full(len(user_y) * copies, USER_ID)])
        if not params.sg_calibration:
            return type(base_model)(**base_params).fit(X, y)
        model = type(base_model)(**{**base_params, "user_calibration": True}).fit(X, y, subjects)
        return model.calibrate(user_X)
    X = list(train_X) + [s for s in user_X for _ in range(copies)]
    if role == "dg_online" and hasattr(base_model, "fine_tune"):
        return base_model.fine_tune(X, y, params.lstm_epochs, params.lstm_lr, seed=params.seed)
    if role == "dg_full" and isinstance(base_model, FullGestureClassifier):
        # the refit blended with the population model it started from: less forgetting (docs/recognition.md)
        weight = params.dg_full_prior_weight
        return type(base_model)(**{**base_params, "prior_weight": weight}).fit(
            X, y, prior=base_model if weight > 0 else None)
    return type(base_model)(**base_params).fit(X, y)


def user_motion_frame(base: "BaseModels", user_samples, user_labels,
                      min_gain: float = MIN_GAIN) -> tuple[np.ndarray | None, dict]:
    """The user's motion frame (`motion_frame.fit_user_rotation`) against the base's DG training samples
    (their clean samples, without the segmented blocks), and what to record of it.

    Each user sample is fitted by its fast movement (`motion_span`, the cut of the dg_classifier's
    optional motion crop): a guided session's blocks begin with the lead-in from the previous pose,
    whose path is not the gesture's (docs/recognition.md, "Why the motion frame"). The rotation is None
    (none used; ``used`` false and a ``reason`` in the record) with fewer than two samples of classes that
    have a template, or when the fit takes less than ``min_gain`` off the paths' distance from their
    templates (the fit's noise: docs/recognition.md, "The noise gate")."""
    data, (tr, _) = base.data["dg_full"], base.split["dg_full"]
    templates = class_templates(_rows(data.samples, tr), data.labels[tr])
    spans = [sample[motion_span(sample, min_frames=LEAD_CROP_MIN_FRAMES)] for sample in user_samples]
    matrix, rms_before, rms_after = fit_user_rotation(spans, user_labels, templates)
    if not np.isfinite(rms_before):
        return None, {"used": False, "reason": "fewer than 2 samples of classes with a template",
                      "rotation_deg": 0.0, "rms_cm_without": None, "rms_cm": None, "matrix": np.eye(3).tolist()}
    used = is_significant(rms_before, rms_after, min_gain)
    record = {"used": used, "rotation_deg": round(rotation_deg(matrix), 2), "rms_cm_without": round(rms_before, 3),
              "rms_cm": round(rms_after, 3), "matrix": np.round(matrix, 6).tolist()}
    if not used:
        record["reason"] = (f"the rotation takes {100 * (1 - rms_after / rms_before):.1f} % off the paths' distance, "
                            f"under {100 * min_gain:g} %: the fit's noise")
    return (matrix if used else None), record


def training_subjects_accuracy(model, X_ho, y_ho, subjects_ho, train_X, train_subjects) -> float:
    """Accuracy on the training subjects' hold-out; a user-calibrated SG model gets each subject's own calibration
    (from that subject's training frames), as it would after enrolling them, and keeps the user's afterwards."""
    if not getattr(model, "user_calibration", False):
        return holdout_metrics(model, X_ho, y_ho)["holdout_accuracy"]
    user_calibration, hits = model.calibration_, []
    try:
        for s in np.unique(subjects_ho):
            rows = subjects_ho == s
            model.calibrate(train_X[train_subjects == s])
            hits.append(model.predict(X_ho[rows]) == y_ho[rows])
    finally:
        model.calibration_ = user_calibration
    return float(np.mean(np.concatenate(hits)))


def check_agreement(base_dir, index: dict, user: UserSamples, params: EnrollmentParams) -> dict:
    """Per kind, the fraction of the user's samples whose given label is among the base models' ``AGREEMENT_TOP``
    most probable classes; below ``min_agreement`` the enrolment is refused (wrong labels, or a session that did
    not follow its prompts: labels at random agree on about AGREEMENT_TOP / classes)."""
    out = {}
    for kind, role, data in (("static", "sg", user.static), ("dynamic", "dg_full", user.dynamic)):
        if data is None:
            continue
        model, meta = load_model(Path(base_dir) / index[role])
        labels = labels_for(meta["class_names"], data)
        given = labels != _ng_label(meta["class_names"])  # the user's gestures: non-gestures come from the session
        if not np.any(given):
            continue
        X = data.frames[given] if kind == "static" else [s for s, g in zip(data.samples, given) if g]
        proba = model.predict_proba(X)
        top = model.classes_[np.argsort(-proba, axis=1)[:, :AGREEMENT_TOP]]
        agree = float(np.mean(np.any(top == labels[given][:, None], axis=1)))
        out[kind] = agree
        if agree < params.min_agreement:
            raise EnrollmentError(
                f"{user.source}: only {100 * agree:.0f} % of the {kind} samples have their given label among the "
                f"base models' {AGREEMENT_TOP} most likely classes (at least {100 * params.min_agreement:.0f} % "
                f"expected): wrong labels, or gestures that do not follow the prompts")
    return out


def enroll(base_dir, user: UserSamples, out_dir, params: EnrollmentParams = EnrollmentParams(), *,
           overwrite: bool = False, report: dict | None = None, log=print) -> dict:
    """Adapt the models of ``base_dir`` to ``user`` and write a complete models directory ``out_dir``.

    Returns the enrolment record (also written to ``out_dir/enrollment.json``); ``report``
    (e.g. the block matching of a guided session) is written next to it.
    """
    base_dir, out_dir = Path(base_dir), Path(out_dir)
    metadata = read_base(base_dir)
    check_out_dir(out_dir, base_dir, overwrite)
    class_names = {"static": tuple(metadata["sg"]["class_names"]),
                   "dynamic": tuple(metadata["dg_online"]["class_names"])}
    user = without_non_gestures(user, class_names, log)
    check_user_samples(user, class_names, params)
    if report is not None and "non_gesture_samples" in report:  # what is enrolled, after `without_non_gestures`
        report = {**report, "non_gesture_samples": user.counts().get("dynamic", {}).get(NON_GESTURE, 0)}
    index = json.loads((base_dir / INDEX_FILE).read_text())
    agreement = check_agreement(base_dir, index, user, params)
    torch.set_num_threads(2)
    with threadpool_limits(1, user_api="blas"):  # threaded BLAS on small matrices only waits on a busy machine
        return _enroll(base_dir, user, out_dir, params, metadata, index, agreement, report, log)


def _enroll(base_dir, user, out_dir, params, metadata, index, agreement, report, log) -> dict:
    t0 = time.perf_counter()
    base = rederive_training_data(base_dir, metadata)
    derive_s = time.perf_counter() - t0
    user_hash = user.hash()
    record = {"format_version": 1, "base": str(base_dir.resolve()), "user_data_hash": user_hash,
              "user_source": user.source, "user_samples": user.counts(), "params": asdict(params),
              "base_agreement": agreement, "adapted": [], "kept": [], "holdout_accuracy_training_subjects": {}, "warnings": []}
    rotation, motion_frame_s, motion_frame_cpu_s = None, 0.0, 0.0  # the user's motion frame for the DG models
    if user.dynamic is not None and params.dg_motion_frame:
        t0, c0 = time.perf_counter(), time.process_time()
        rotation, record["dg_motion_frame"] = user_motion_frame(
            base, user.dynamic.samples, labels_for(metadata["dg_full"]["class_names"], user.dynamic),
            params.dg_motion_frame_min_gain)
        frame = record["dg_motion_frame"]
        if frame["used"]:
            log(f"user's motion frame: rotated {frame['rotation_deg']:.1f} deg onto the training population's (paths "
                f"{frame['rms_cm_without']:.1f} -> {frame['rms_cm']:.1f} cm rms from their classes' mean paths)")
        else:
            log(f"user's motion frame: not rotated ({frame['reason']})")
        motion_frame_s, motion_frame_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    with atomic_output_dir(out_dir, is_ours=is_enrolled_dir, overwrite=True, what="enrolled models directory") as tmp:
        tmp.mkdir()
        compute_s, compute_cpu_s, per_role = motion_frame_s, motion_frame_cpu_s, {}
        for role in ROLES:
            user_data = user.static if KIND_OF_ROLE[role] == "static" else user.dynamic
            if user_data is None:
                shutil.copytree(base_dir / index[role], tmp / role)
                record["kept"].append(role)
                continue
            base_model, meta = load_model(base_dir / index[role])
            data, (tr, ho) = base.data[role], base.split[role]
            X = data.frames if role == "sg" else data.samples
            user_X = user_data.frames if role == "sg" else user_data.samples
            if role != "sg" and rotation is not None:  # the user's gestures as the population performs them
                user_X = [in_user_frame(sample, rotation) for sample in user_X]
            held_out = (_rows(X, ho), data.labels[ho], data.subjects[ho], _rows(X, tr), data.subjects[tr])
            if role != "sg":  # an enrolled base's DG models carry its user's motion frame: not the new user's
                set_user_rotation(base_model, None)
            before = training_subjects_accuracy(base_model, *held_out)
            log(f"enrolling {role}: {len(user_data)} user samples + {len(tr)} training samples")
            t1, c1 = time.perf_counter(), time.process_time()
            train = (_rows(X, tr), data.labels[tr], data.subjects[tr])
            if role != "sg":  # the DG models keep the segmented blocks (and their NG class) they were trained on;
                # the SG model's per-subject calibration needs one subject per sample: its clean samples only
                train = (*role_training_data(role, train[0], train[1], data.class_names, base.segmented)[:2], None)
            model = _adapt(role, base_model, train, user_X, labels_for(meta["class_names"], user_data), params)
            per_role[role] = round(time.perf_counter() - t1, 3)
            compute_s += per_role[role]
            compute_cpu_s += time.process_time() - c1
            after = training_subjects_accuracy(model, *held_out)  # the training subjects in their own frame
            if role != "sg":  # then the model takes the user's
                set_user_rotation(model, rotation)
            record["holdout_accuracy_training_subjects"][role] = {"base": before, "enrolled": after}
            if before - after > MAX_FORGETTING:
                record["warnings"].append(f"{role}: accuracy on the training subjects' hold-out dropped from "
                                          f"{100 * before:.1f} to {100 * after:.1f} %")
            keep = {k: v for k, v in meta.items() if k not in ("format_version", "model_class", "params",
                                                                "feature_config", "classes", "class_names",
                                                                "enrollment")}  # an enrolled base's: replaced
            keep["metrics"] = {**keep.get("metrics", {}), "holdout_accuracy": after}
            model.save(tmp / role, class_names=meta["class_names"], **keep,
                       enrollment={"base": record["base"], "user_data_hash": user_hash, "user_source": user.source,
                                   "user_samples": len(user_data), "params": asdict(params)})
            record["adapted"].append(role)
        # wall time, and CPU time of all threads (on an otherwise idle machine the wall time is at most that)
        record["compute_s"], record["compute_cpu_s"] = round(compute_s, 3), round(compute_cpu_s, 3)
        record["compute_s_per_role"] = per_role
        record["rederive_s"] = round(derive_s, 3)
        write_index(tmp)
        (tmp / ENROLLMENT_FILE).write_text(json.dumps(record, indent=2) + "\n")
        if report is not None:
            (tmp / REPORT_FILE).write_text(json.dumps(report, indent=2) + "\n")
    for warning in record["warnings"]:
        log(f"warning: {warning}")
    return record


def check_out_dir(out_dir: Path, base_dir: Path, overwrite: bool) -> None:
    """Refuse an existing output (unless ``overwrite`` and it is an enrolled models directory) or the base itself."""
    if out_dir.resolve() == base_dir.resolve():
        raise EnrollmentError(f"{out_dir}: the output would replace the base models; choose another --out")
    if not out_dir.parent.is_dir():
        raise EnrollmentError(f"{out_dir.parent}: no such directory")
    if out_dir.exists():
        if not overwrite:
            raise EnrollmentError(f"{out_dir}: exists; pass --overwrite to replace an enrolled models directory")
        if not is_enrolled_dir(out_dir):
            raise EnrollmentError(f"{out_dir}: exists and is not an enrolled models directory (no {ENROLLMENT_FILE}); "
                                  f"not replacing it")


def is_enrolled_dir(path) -> bool:
    """True for a models directory that ``enroll`` wrote."""
    return (Path(path) / ENROLLMENT_FILE).is_file()
