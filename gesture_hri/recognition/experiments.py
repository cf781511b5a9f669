"""The paper's experiments: model line-ups, paper-protocol tables, LOSO and plots."""
import re
from functools import partial
from pathlib import Path

import numpy as np

from gesture_hri.data.locate import find_data_dir, static_file
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.data.uc2017 import load_static
from gesture_hri.recognition import plots
from gesture_hri.recognition.evaluation import (COMPLETIONS, confusion, evaluate_loso, evaluate_loso_calibrated,
                                                evaluate_split, evaluate_split_calibrated, format_table,
                                                threshold_tradeoff, winning_scores)
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.online_pv import PVOnlineClassifier
from gesture_hri.recognition.online_rocket import RocketOnlineClassifier
from gesture_hri.recognition.online_sequence import SequenceNetClassifier
from gesture_hri.recognition.protocol import paper_split
from gesture_hri.recognition.static_features import PAPER_FEATURES
from gesture_hri.recognition.static_models import STATIC_METHOD_LABELS, StaticGestureClassifier
from gesture_hri.recognition.training import DG_AUGMENT, dynamic_training_set, make_deployable


# the slowest paper baselines, left out with skip_slow=True
SLOW_STATIC = ("gp",)
SLOW_ONLINE = ("knn", "svm")


DEPLOYED_LABELS = {"sg": f"{STATIC_METHOD_LABELS[make_deployable('sg').method]} (deployed)",
                   "dg_full": f"CI-FULL {make_deployable('dg_full').method.upper()} aug{DG_AUGMENT} (deployed)",
                   "dg_online": "RAW-LSTM aug (deployed)"}  # each role's deployed model's row in the tables


def static_lineup(seed=0, quick=False, skip_slow=False) -> dict:
    """{label: factory} of the SG models, always with the deployed one (quick: RF, SVM, ANN; skip_slow: no GP)."""
    methods = ("rf", "svm", "ann") if quick else ("ann", "qda", "svm", "gp", "knn", "nb", "rf", "hgb", "ensemble")
    # the paper's methods on the paper's features; the deployed model also without the up direction (before / after)
    lineup = {STATIC_METHOD_LABELS[m]: partial(StaticGestureClassifier, m, seed, features=PAPER_FEATURES)
              for m in methods if not (skip_slow and m in SLOW_STATIC)}
    lineup[f"{STATIC_METHOD_LABELS['et']}, glove + pitch"] = partial(StaticGestureClassifier, "et", seed,
                                                                      features=PAPER_FEATURES)
    lineup[DEPLOYED_LABELS["sg"]] = partial(make_deployable, "sg", seed)
    return lineup


def calibrated_static_lineup(seed=0) -> dict:
    """{label: factory} of the SG models with user calibration (each user's own unlabelled frames)."""
    return {"Extra Trees + user calibration": partial(StaticGestureClassifier, "et", seed, user_calibration=True)}


def full_lineup(seed=0, quick=False) -> dict:
    """{label: factory} of the full-gesture DG models (CI-FULL and PV-FULL, plus the deployed one)."""
    methods = ("ann", "svm") if quick else ("ann", "lda", "knn", "rf", "svm")
    feats = ("ci",) if quick else ("ci", "pv")
    lineup = {f"{f.upper()}-FULL {m.upper()}": partial(FullGestureClassifier, f, m, 20, seed)
              for f in feats for m in methods}
    lineup[f"CI-FULL ANN aug{DG_AUGMENT}"] = partial(FullGestureClassifier, "ci", "ann", 20, seed, DG_AUGMENT)
    # the model deployed before the extra trees (docs/recognition.md, "Extra trees for dg_full")
    lineup[f"CI-FULL ANN+LR aug{DG_AUGMENT}"] = partial(FullGestureClassifier, "ci", "ann+lr", 20, seed, DG_AUGMENT)
    lineup[DEPLOYED_LABELS["dg_full"]] = partial(make_deployable, "dg_full", seed)
    return lineup


def online_lineup(seed=0, quick=False, skip_slow=False) -> dict:
    """{label: factory} of the online DG models (PV-TS, RAW-LSTM, RAW-CNN, causal MiniRocket, deployed LSTM)."""
    lineup = {"ROCKET (causal PPV)": partial(RocketOnlineClassifier, seed=seed)}
    if not quick:
        for m in ("ann", "knn", "rf", "svm"):
            if not (skip_slow and m in SLOW_ONLINE):
                lineup[f"PV-TS {m.upper()}"] = partial(PVOnlineClassifier, m, seed=seed)
        lineup["RAW-LSTM"] = partial(SequenceNetClassifier, "lstm", dense=128, hidden=128, epochs=8, seed=seed)
        lineup["RAW-CNN"] = partial(SequenceNetClassifier, "cnn", dense=128, hidden=100, noise_std=0.2,
                                    epochs=8, seed=seed)
    lineup[DEPLOYED_LABELS["dg_online"]] = partial(make_deployable, "dg_online", seed)
    return lineup


def _table(title, lineup, data, split, log, calibrated=None):
    rows = []
    for name, factory in lineup.items():
        rows.append(evaluate_split(name, factory, data, split))
        log(f"  {name}: done in {rows[-1]['train_s']:.1f} s")
    for name, factory in (calibrated or {}).items():
        rows.append({**evaluate_split_calibrated(name, factory, data, split), "calibrated": True})
        log(f"  {name}: done in {rows[-1]['train_s']:.1f} s")
    log(format_table(rows, title))
    return rows


def _plots(rows, data, split, tag, out_dir):
    rows = [r for r in rows if not r.get("calibrated")]
    best = max(rows, key=lambda r: r["test"][-1] if isinstance(r["test"], list) else r["test"])
    model = best["fitted"]
    test = data.subset(np.r_[split.test, split.other])
    X = test.frames if hasattr(test, "frames") else test.samples
    names = list(data.class_names)
    plots.plot_confusion(confusion(model, X, test.labels), names,
                         f"{tag}: {best['model']} confusion (test + other)", out_dir / f"{_slug(tag)}_confusion.png")
    scores, correct = winning_scores(model, X, test.labels)
    th, fnr, tnr = threshold_tradeoff(scores, correct)
    plots.plot_threshold(scores, correct, th, fnr, tnr, f"{tag}: {best['model']} score threshold trade-off",
                         out_dir / f"{_slug(tag)}_threshold.png")


def _slug(text):
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def run_protocol(data_dir=None, out_dir="runs/evaluation", seed=0, quick=False, loso=True, log=print,
                 skip_slow=False) -> dict:
    """Paper protocol (70/15/15 + one held-out subject) on SG and DG, LOSO, and PNG plots.

    ``quick``: a few models only; ``skip_slow``: every model but the slowest paper
    baselines (GP, PV-TS KNN / SVM).
    """
    data_dir = find_data_dir(data_dir)
    out_dir = Path(out_dir)
    results = {}
    static = load_static(static_file(data_dir))
    split = paper_split(static.labels, static.subjects, seed=seed)
    log(f"SG: {len(static)} samples, subjects {sorted(set(static.subjects.tolist()))}, other = {split.other_subject}")
    results["sg"] = _table("Static gestures (UC2017 SG24), paper protocol", static_lineup(seed, quick, skip_slow),
                           static, split, log, calibrated=calibrated_static_lineup(seed))
    _plots(results["sg"], static, split, "SG", out_dir)
    if loso:
        lineup = static_lineup(seed, quick=True)
        results["sg_loso"] = {name: evaluate_loso(f, static) for name, f in lineup.items()}
        results["sg_loso"].update({name: evaluate_loso_calibrated(f, static)
                                   for name, f in calibrated_static_lineup(seed).items()})
        for name, per in results["sg_loso"].items():
            log(f"SG LOSO {name}: " + " ".join(f"s{s}={100 * a:.1f}" for s, a in per.items())
                + f"  mean {100 * np.mean(list(per.values())):.1f} %")

    # the paper protocol keeps the generator's default layout (6 synthetic performers x 22, one of them the
    # "other" subject), on which its DG figures (docs/recognition.md) were measured; the deployed models
    # are trained on more performers (training.TRAIN_DG_SUBJECTS)
    dynamic = dynamic_training_set(data_dir, seed=seed, log=log, generate=generate_dynamic)
    tag = "DG (SYNTHETIC)" if dynamic.synthetic else "DG"
    dsplit = paper_split(dynamic.labels, dynamic.subjects, seed=seed)
    results["dg_synthetic"] = bool(dynamic.synthetic)
    results["dg_full"] = _table(f"{tag} full gestures, paper protocol", full_lineup(seed, quick), dynamic,
                                dsplit, log)
    _plots(results["dg_full"], dynamic, dsplit, f"{tag} full", out_dir)
    results["dg_online"] = _table(f"{tag} online (accuracy at 25/50/75/100 % of the gesture), paper protocol",
                                  online_lineup(seed, quick, skip_slow), dynamic, dsplit, log)
    _plots(results["dg_online"], dynamic, dsplit, f"{tag} online", out_dir)
    curves = {r["model"]: (COMPLETIONS, r["test"]) for r in results["dg_online"]}
    plots.plot_completion(curves, f"{tag}: test accuracy against gesture completion",
                          out_dir / f"{_slug(tag)}_completion.png")
    log(f"plots written to {out_dir}")
    return results
