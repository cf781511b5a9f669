"""Training of the deployable models (one SG, one online DG, one full-gesture DG model)."""
import json
import time
from pathlib import Path

import numpy as np
import torch
from sklearn.model_selection import train_test_split
from tqdm import tqdm

from gesture_hri.atomic_io import atomic_output_dir, check_replaceable
from gesture_hri.data.locate import dynamic_file, static_file
from gesture_hri.data.sources import locate_data_dir, static_data
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.data.synthetic_static import generate_static
from gesture_hri.data.uc2017 import load_dynamic, load_static
from gesture_hri.recognition.deployed import INDEX_FILE, ROLES
from gesture_hri.recognition.evaluation import COMPLETIONS, online_probas
from gesture_hri.recognition.full_models import DEPLOYED_FULL_HEAD, FullGestureClassifier
from gesture_hri.recognition.online_rocket import RocketOnlineClassifier
from gesture_hri.recognition.online_sequence import SequenceNetClassifier
from gesture_hri.recognition.persistence import data_hash
from gesture_hri.recognition.segmented_samples import DEFAULT_STREAMS, SegmentedSamples, segmented_samples
from gesture_hri.recognition.static_models import StaticGestureClassifier

ONLINE_CHOICES = ("rocket", "lstm", "cnn")
HOLDOUT_FRACTION = 0.15
# Augmented copies per DG training sample (full-gesture model / online LSTM): the full
# model's chosen by leave-one-subject-out over the training subjects, the LSTM's (with its
# 10 epochs) on synthetic performers no benchmark uses (docs/recognition.md, "Online LSTM
# for unseen performers").
DG_AUGMENT = 3
LSTM_AUGMENT = 2
# The SYNTHETIC DG training set (when no DG10 file exists): performers x samples per class.
# Performer variety is what carries over to people the models never saw: 12 performers
# with 11 samples per class decide more of an unseen performer's DG in a stream than
# 6 with 22 (the same 1320 samples; docs/recognition.md, "Synthetic DG training set").
TRAIN_DG_SUBJECTS = 12
TRAIN_DG_REPS = 11
# Copies of each sample cut from the segmented training streams added to the clean
# training data (docs/recognition.md, "Training on segmented streams").
SEGMENTED_COPIES = 1


def make_deployable(role: str, seed: int = 0, online: str = "lstm"):
    """The model trained for a deployment role ('sg', 'dg_online', 'dg_full')."""
    if role == "sg":
        return StaticGestureClassifier(method="et", seed=seed)
    if role == "dg_full":
        return FullGestureClassifier(features="ci", seed=seed, augment=DG_AUGMENT, **DEPLOYED_FULL_HEAD)
    if role == "dg_online":
        if online == "rocket":
            return RocketOnlineClassifier(seed=seed)
        if online == "lstm":
            return SequenceNetClassifier(arch="lstm", dense=128, hidden=128, epochs=10, lr=3e-3, augment=LSTM_AUGMENT,
                                         schedule="onecycle", clip=1.0, seed=seed)
        if online == "cnn":
            return SequenceNetClassifier(arch="cnn", dense=128, hidden=128, epochs=8, seed=seed)
        raise ValueError(f"unknown online model '{online}'; choose from {ONLINE_CHOICES}")
    raise ValueError(f"unknown role '{role}'; choose from {ROLES}")


def dynamic_training_set(data_dir, seed: int = 0, log=print, static_set=None, generate=None):
    """The DG10 file of ``data_dir`` if there is one, else a generated SYNTHETIC set (announced on ``log``).

    The synthetic set is ``generate(seed=, static_set=)`` (default:
    :func:`synthetic_dynamic_training_set`) with hand shapes from ``static_set`` (default: the
    SG24 file of ``data_dir``); ``data_dir`` may be None when no UC2017 directory exists.
    """
    path = dynamic_file(data_dir) if data_dir is not None else None
    if path is not None:
        return load_dynamic(path)
    log(f"no DG10 file in {data_dir or 'any UC2017 directory'}: training the DG models on SYNTHETIC data "
        f"(gesture_hri.data.synthetic)")
    if static_set is None:
        static_set = load_static(static_file(data_dir))
    return (generate or synthetic_dynamic_training_set)(seed=seed, static_set=static_set)


def synthetic_dynamic_training_set(seed: int, static_set):
    """The SYNTHETIC DG training set: ``TRAIN_DG_SUBJECTS`` performers x ``TRAIN_DG_REPS`` samples per class."""
    return generate_dynamic(n_subjects=TRAIN_DG_SUBJECTS, reps_per_class=TRAIN_DG_REPS, seed=seed,
                            static_set=static_set)


def segmented_training_samples(static, dynamic, seed: int = 0, n_streams: int = DEFAULT_STREAMS,
                               log=print) -> SegmentedSamples:
    """Samples cut by the live segmentation from streams composed of ``static`` and ``dynamic`` (training data)."""
    t0 = time.perf_counter()
    seg = segmented_samples(static, dynamic, n_streams=n_streams, seed=seed)
    c = seg.counts()
    log(f"segmented training streams: {c['n_streams']} streams, {c['dg_blocks']} DG blocks, {c['ng_blocks']} "
        f"non-gesture blocks, {c['static_samples']} static samples ({time.perf_counter() - t0:.1f} s)")
    return seg


def role_training_data(role: str, X, y, class_names, segmented: SegmentedSamples | None = None,
                       copies: int = SEGMENTED_COPIES):
    """(samples, labels, class names) of ``role``: the clean data plus ``copies`` of each segmented sample.

    The DG roles get the non-gesture class when the segmented samples hold any.
    """
    if segmented is None or copies == 0:
        return X, y, tuple(class_names)
    if role == "sg":
        extra_X, extra_y = segmented.static_frames, segmented.static_labels
        return (np.concatenate([X] + [extra_X] * copies), np.concatenate([y] + [extra_y] * copies),
                tuple(class_names))
    extra_X = segmented.online if role == "dg_online" else segmented.full
    names = tuple(class_names)
    if np.any(segmented.dynamic_labels == segmented.ng_label):
        names = segmented.dynamic_class_names
    return list(X) + list(extra_X) * copies, np.concatenate([y] + [segmented.dynamic_labels] * copies), names


def holdout_metrics(model, X, y):
    """Hold-out accuracy (online models: also at each of COMPLETIONS)."""
    if model.online:
        proba = online_probas(model, X, COMPLETIONS)
        accs = {str(q): float(np.mean(model.classes_[p.argmax(axis=1)] == y)) for q, p in zip(COMPLETIONS, proba)}
        return {"holdout_accuracy": accs["1.0"], "holdout_accuracy_at_completion": accs}
    return {"holdout_accuracy": float(np.mean(model.predict(X) == y))}


def training_sets(data_dir=None, seed: int = 0, exclude_subjects=(), synthetic_static: bool = False, log=print):
    """The data every role is trained on, as `train_deployable` uses them: ({role: data set}, data directory).

    ``exclude_subjects`` drops those subjects (static and dynamic ids) after the data are
    loaded or generated; ``synthetic_static`` takes the SYNTHETIC static set even where
    UC2017 files exist (to re-derive the data of models trained without them).
    """
    static = generate_static(seed=seed) if synthetic_static else static_data(data_dir, seed=seed, log=log)
    directory = None if synthetic_static else locate_data_dir(data_dir)
    dynamic = dynamic_training_set(directory, seed=seed, log=log, static_set=static)
    if len(exclude_subjects):
        static = static.subset(~np.isin(static.subjects, list(exclude_subjects)))
        dynamic = dynamic.subset(~np.isin(dynamic.subjects, list(exclude_subjects)))
        if not len(static) or not len(dynamic):
            raise ValueError(f"excluding subjects {sorted(exclude_subjects)} leaves no training data")
    return {"sg": static, "dg_online": dynamic, "dg_full": dynamic}, directory


def holdout_split(data, seed: int = 0):
    """(training, hold-out) indices of a data set: stratified, HOLDOUT_FRACTION held out."""
    return train_test_split(np.arange(len(data)), test_size=HOLDOUT_FRACTION, stratify=data.labels,
                            random_state=seed)


def train_deployable(data_dir=None, out_dir="models", seed: int = 0, online: str = "lstm",
                     progress: bool = True, log=print, exclude_subjects=(), make_model=None,
                     segmented: bool = True, segmented_streams: int = DEFAULT_STREAMS) -> dict:
    """Train and save the three deployable models under ``out_dir``; returns a summary per role.

    Each model is fitted on a stratified 85 % of its data; the other 15 % gives the
    recorded hold-out metrics. With ``segmented`` (default) the training part also gets
    the samples the live segmentation cuts from ``segmented_streams`` composed streams of
    that training part (`segmented_samples`; the DG models then have a non-gesture
    class). Torch uses 2 threads. Without UC2017 static files the
    SG model is trained on the SYNTHETIC static set (see gesture_hri.data.sources;
    its metadata records ``synthetic: true``); an explicit ``data_dir`` must hold them.
    ``exclude_subjects`` leaves those subjects out (`training_sets`); ``make_model(role,
    seed, online)`` builds the models (default `make_deployable`; tests pass small ones). The metadata's
    ``training_data`` records what re-derives the data (`gesture-hri enroll` does).
    """
    torch.set_num_threads(2)
    out_dir = Path(out_dir)
    check_replaceable(out_dir, is_models_dir, True, "models directory")  # before hours of training
    make_model = make_model or make_deployable
    sources, directory = training_sets(data_dir, seed, exclude_subjects, log=log)
    recipe = {"data_dir": str(Path(directory).resolve()) if directory is not None else None, "seed": seed,
              "exclude_subjects": sorted(int(s) for s in exclude_subjects),
              "synthetic_static": bool(sources["sg"].synthetic),
              "segmented_streams": int(segmented_streams) if segmented else 0}
    splits = {role: holdout_split(data, seed) for role, data in sources.items()}
    seg = None
    if segmented:
        seg = segmented_training_samples(sources["sg"].subset(splits["sg"][0]),
                                         sources["dg_full"].subset(splits["dg_full"][0]), seed, segmented_streams, log)
    summary, trained = {}, {}
    bar = tqdm(ROLES, desc="training", unit="model", disable=not progress)
    for role in bar:
        data = sources[role]
        X_all = data.frames if role == "sg" else data.samples
        tr, ho = splits[role]
        model = make_model(role, seed, online)
        bar.set_postfix_str(f"{role}: {type(model).__name__}")
        X_tr = data.frames[tr] if role == "sg" else [X_all[i] for i in tr]
        X_ho = data.frames[ho] if role == "sg" else [X_all[i] for i in ho]
        X_tr, y_tr, class_names = role_training_data(role, X_tr, data.labels[tr], data.class_names, seg)
        t0 = time.perf_counter()
        model.fit(X_tr, y_tr)
        train_s = time.perf_counter() - t0
        metrics = {"train_s": round(train_s, 3), **holdout_metrics(model, X_ho, data.labels[ho])}
        synthetic = bool(getattr(data, "synthetic", False))
        trained[role] = (model, dict(
            class_names=class_names, role=role, data_source=str(data.source) if data.source else "generated",
            data_hash=data_hash(X_all, data.labels, data.subjects),
            synthetic=synthetic, description=getattr(data, "description", ""), seed=seed,
            training_data=recipe, metrics=metrics, segmented_streams=_segmented_metadata(seg)))
        summary[role] = {"model": type(model).__name__, "params": model.get_params(), "synthetic": synthetic,
                         **metrics}
    bar.close()
    save_deployable(trained, out_dir)
    return summary


def is_models_dir(path) -> bool:
    """True for a models directory that ``train`` wrote (an index and role sub-directories only), or an empty one."""
    entries = {p.name for p in Path(path).iterdir()}
    return not entries or (INDEX_FILE in entries and entries <= {INDEX_FILE, *ROLES})


def save_deployable(trained: dict, out_dir) -> Path:
    """Save the models ({role: (model, save metadata)}) and the index as ``out_dir``, all at once.

    They are written into a temporary sibling renamed into place at the end: the
    old models stay until the new set is complete, a crash or Ctrl-C leaves them
    as they were. An existing ``out_dir`` that is not a models directory is refused.
    """
    with atomic_output_dir(out_dir, is_ours=is_models_dir, overwrite=True, what="models directory") as staged:
        staged.mkdir()
        for role, (model, meta) in trained.items():
            model.save(staged / role, **meta)
        write_index(staged)
    return Path(out_dir)


def _segmented_metadata(seg: SegmentedSamples | None) -> dict | None:
    """What the models' metadata record about the segmented training streams (None: trained without)."""
    if seg is None:
        return None
    return {"copies": SEGMENTED_COPIES, **seg.provenance()}


def write_index(out_dir) -> Path:
    """Write the index (role -> model sub-directory) that `load_deployed` reads."""
    path = Path(out_dir) / INDEX_FILE
    path.write_text(json.dumps({role: role for role in ROLES}, indent=2) + "\n")
    return path
