"""Training of the deployable models (one SG, one online DG, one full-gesture DG model)."""
import json
import time
from pathlib import Path

import numpy as np
import torch
from sklearn.model_selection import train_test_split
from tqdm import tqdm

from gesture_hri.data.locate import dynamic_file, find_data_dir, static_file
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.data.uc2017 import load_dynamic, load_static
from gesture_hri.recognition.evaluation import COMPLETIONS, online_probas
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.online_rocket import RocketOnlineClassifier
from gesture_hri.recognition.online_sequence import SequenceNetClassifier
from gesture_hri.recognition.persistence import data_hash
from gesture_hri.recognition.static_models import StaticGestureClassifier

ROLES = ("sg", "dg_online", "dg_full")
ONLINE_CHOICES = ("rocket", "lstm", "cnn")
INDEX_FILE = "deployed.json"
HOLDOUT_FRACTION = 0.15


def make_deployable(role: str, seed: int = 0, online: str = "lstm"):
    """The model trained for a deployment role ('sg', 'dg_online', 'dg_full')."""
    if role == "sg":
        return StaticGestureClassifier(method="ann", seed=seed)
    if role == "dg_full":
        return FullGestureClassifier(features="ci", method="ann", seed=seed)
    if role == "dg_online":
        if online == "rocket":
            return RocketOnlineClassifier(seed=seed)
        if online in ("lstm", "cnn"):
            return SequenceNetClassifier(arch=online, dense=128, hidden=128, epochs=8, seed=seed)
        raise ValueError(f"unknown online model '{online}'; choose from {ONLINE_CHOICES}")
    raise ValueError(f"unknown role '{role}'; choose from {ROLES}")


def dynamic_training_set(data_dir, seed: int = 0, log=print):
    """The DG10 file of ``data_dir`` if there is one, else a generated SYNTHETIC set (announced on ``log``)."""
    path = dynamic_file(data_dir)
    if path is not None:
        return load_dynamic(path)
    log(f"no DG10 file in {data_dir}: training the DG models on SYNTHETIC data (gesture_hri.data.synthetic)")
    return generate_dynamic(seed=seed, static_set=load_static(static_file(data_dir)))


def _holdout_metrics(model, X, y):
    if model.online:
        proba = online_probas(model, X, COMPLETIONS)
        accs = {str(q): float(np.mean(model.classes_[p.argmax(axis=1)] == y)) for q, p in zip(COMPLETIONS, proba)}
        return {"holdout_accuracy": accs["1.0"], "holdout_accuracy_at_completion": accs}
    return {"holdout_accuracy": float(np.mean(model.predict(X) == y))}


def train_deployable(data_dir=None, out_dir="models", seed: int = 0, online: str = "lstm",
                     progress: bool = True, log=print) -> dict:
    """Train and save the three deployable models under ``out_dir``; returns a summary per role.

    Each model is fitted on a stratified 85 % of its data; the other 15 % gives the
    recorded hold-out metrics. Torch uses 2 threads.
    """
    torch.set_num_threads(2)
    data_dir = find_data_dir(data_dir)
    out_dir = Path(out_dir)
    static = load_static(static_file(data_dir))
    dynamic = dynamic_training_set(data_dir, seed=seed, log=log)
    sources = {"sg": static, "dg_online": dynamic, "dg_full": dynamic}
    summary = {}
    bar = tqdm(ROLES, desc="training", unit="model", disable=not progress)
    for role in bar:
        data = sources[role]
        X_all = data.frames if role == "sg" else data.samples
        tr, ho = train_test_split(np.arange(len(data)), test_size=HOLDOUT_FRACTION, stratify=data.labels,
                                  random_state=seed)
        model = make_deployable(role, seed, online)
        bar.set_postfix_str(f"{role}: {type(model).__name__}")
        X_tr = data.frames[tr] if role == "sg" else [X_all[i] for i in tr]
        X_ho = data.frames[ho] if role == "sg" else [X_all[i] for i in ho]
        t0 = time.perf_counter()
        model.fit(X_tr, data.labels[tr])
        train_s = time.perf_counter() - t0
        metrics = {"train_s": round(train_s, 3), **_holdout_metrics(model, X_ho, data.labels[ho])}
        synthetic = bool(getattr(data, "synthetic", False))
        model.save(out_dir / role, class_names=data.class_names, role=role,
                   data_source=str(data.source) if data.source else "generated",
                   data_hash=data_hash(X_all if role != "sg" else data.frames, data.labels, data.subjects),
                   synthetic=synthetic, description=getattr(data, "description", ""), seed=seed,
                   metrics=metrics)
        summary[role] = {"model": type(model).__name__, "params": model.get_params(), "synthetic": synthetic,
                         **metrics}
    bar.close()
    write_index(out_dir)
    return summary


def write_index(out_dir) -> Path:
    """Write the index (role -> model sub-directory) that `load_deployed` reads."""
    path = Path(out_dir) / INDEX_FILE
    path.write_text(json.dumps({role: role for role in ROLES}, indent=2) + "\n")
    return path
