"""Scoring: paper-protocol rows, LOSO, per-class / per-subject reports, threshold trade-off."""
import time

import numpy as np
from sklearn.metrics import confusion_matrix

COMPLETIONS = (0.25, 0.50, 0.75, 1.00)


def prefix_lengths(n: int, fractions=COMPLETIONS) -> list[int]:
    """ceil(q * n) for each completion fraction q (at least 1 frame)."""
    return [max(1, int(np.ceil(q * n - 1e-9))) for q in fractions]


def online_probas(model, samples, fractions=COMPLETIONS) -> np.ndarray:
    """(len(fractions), N, K) probabilities of every sample's prefixes."""
    out = [model.predict_proba_prefixes(s, prefix_lengths(len(s), fractions)) for s in samples]
    return np.stack(out, axis=1)


def _inputs(data, idx):
    sub = data.subset(idx)
    return (sub.frames if hasattr(sub, "frames") else sub.samples), sub.labels


def _accuracies(model, X, y, fractions):
    if len(y) == 0:
        return None
    if model.online:
        proba = online_probas(model, X, fractions)
        return [float(np.mean(model.classes_[p.argmax(axis=1)] == y)) for p in proba]
    return float(np.mean(model.predict(X) == y))


def evaluate_split(name, factory, data, split, fractions=COMPLETIONS) -> dict:
    """Fit ``factory()`` on split.train; accuracy on train / val / test / other and timings."""
    X_tr, y_tr = _inputs(data, split.train)
    t0 = time.perf_counter()
    model = factory().fit(X_tr, y_tr)
    train_s = time.perf_counter() - t0
    row = {"model": name, "online": bool(model.online), "train_s": train_s}
    t0 = time.perf_counter()
    for part in ("train", "val", "test", "other"):
        X, y = _inputs(data, getattr(split, part))
        row[part] = _accuracies(model, X, y, fractions)
    row["test_s"] = time.perf_counter() - t0
    row["fitted"] = model
    return row


def _calibrated_accuracy(model, data, idx, calibration_idx_of) -> float | None:
    if len(idx) == 0:
        return None
    correct = 0
    for s in np.unique(data.subjects[idx]):
        rows = idx[data.subjects[idx] == s]
        model.calibrate(data.frames[calibration_idx_of(s, rows)])
        correct += int(np.sum(model.predict(data.frames[rows]) == data.labels[rows]))
    return correct / len(idx)


def evaluate_split_calibrated(name, factory, data, split) -> dict:
    """`evaluate_split` for SG models with user calibration (``fit(frames, y, subjects)``, ``calibrate``).

    Each user is calibrated with unlabelled frames of their own: a trained subject with
    their training frames, the held-out subject with all of their frames.
    """
    t0 = time.perf_counter()
    model = factory().fit(data.frames[split.train], data.labels[split.train], subjects=data.subjects[split.train])
    row = {"model": name, "online": False, "train_s": time.perf_counter() - t0}
    trained = set(data.subjects[split.train].tolist())

    def calibration_idx(s, rows):
        return split.train[data.subjects[split.train] == s] if s in trained else rows

    t0 = time.perf_counter()
    for part in ("train", "val", "test", "other"):
        row[part] = _calibrated_accuracy(model, data, np.asarray(getattr(split, part)), calibration_idx)
    row["test_s"] = time.perf_counter() - t0
    row["fitted"] = model
    return row


def evaluate_loso_calibrated(factory, data) -> dict:
    """LOSO for SG models with user calibration: the left-out user is calibrated with their own frames."""
    from gesture_hri.recognition.protocol import loso_folds
    out = {}
    for subject, train, test in loso_folds(data.subjects):
        model = factory().fit(data.frames[train], data.labels[train], subjects=data.subjects[train])
        out[subject] = _calibrated_accuracy(model, data, test, lambda s, rows: rows)
    return out


def evaluate_loso(factory, data, fractions=COMPLETIONS) -> dict:
    """Leave-one-subject-out: {subject: accuracy (or list per completion for online models)}."""
    from gesture_hri.recognition.protocol import loso_folds
    out = {}
    for subject, train, test in loso_folds(data.subjects):
        X_tr, y_tr = _inputs(data, train)
        X_te, y_te = _inputs(data, test)
        out[subject] = _accuracies(factory().fit(X_tr, y_tr), X_te, y_te, fractions)
    return out


def _pct(v):
    if v is None:
        return "-"
    if isinstance(v, list):
        return " ".join(f"{100 * a:5.1f}" for a in v)
    return f"{100 * v:5.1f}"


def format_table(rows, title: str, fractions=COMPLETIONS) -> str:
    """Paper-style table: time (s) train / test, accuracy (%) train / val / test (other)."""
    online = any(r["online"] for r in rows)
    head = "acc. at " + "/".join(f"{int(100 * q)}" for q in fractions) + " %" if online else "accuracy (%)"
    lines = [title, f"{'model':<26}{'train s':>8}{'test s':>8}   {head}",
             f"{'':<26}{'':>8}{'':>8}   train | validation | test (other)"]
    for r in rows:
        lines.append(f"{r['model']:<26}{r['train_s']:8.1f}{r['test_s']:8.1f}   "
                     f"{_pct(r['train'])} | {_pct(r['val'])} | {_pct(r['test'])} ({_pct(r['other'])})")
    return "\n".join(lines)


def threshold_tradeoff(scores, correct, thresholds=None):
    """Reject classifications whose winning score < threshold.

    Returns (thresholds, fnr, tnr): fnr = share of correct classifications rejected,
    tnr = share of misclassifications rejected (the paper's Fig. on score thresholds).
    """
    scores, correct = np.asarray(scores, dtype=float), np.asarray(correct, dtype=bool)
    thresholds = np.linspace(0.0, 1.0, 101) if thresholds is None else np.asarray(thresholds)
    rejected = scores[None, :] < thresholds[:, None]
    n_ok, n_bad = max(correct.sum(), 1), max((~correct).sum(), 1)
    fnr = (rejected & correct[None, :]).sum(axis=1) / n_ok
    tnr = (rejected & ~correct[None, :]).sum(axis=1) / n_bad
    return thresholds, fnr, tnr


def score_report(model, data, class_names, fractions=COMPLETIONS) -> dict:
    """Overall, per-class and per-subject accuracy of a fitted model on a data set (JSON-ready)."""
    X = data.frames if hasattr(data, "frames") else data.samples
    y, subjects = np.asarray(data.labels), np.asarray(data.subjects)
    if model.online:
        proba_q = online_probas(model, X, fractions)
        pred = model.classes_[proba_q[-1].argmax(axis=1)]
    else:
        pred = model.predict(X)
    ok = pred == y
    report = {
        "n_samples": int(len(y)),
        "accuracy": float(ok.mean()),
        "per_class": {class_names[int(c) - 1] if 0 < int(c) <= len(class_names) else str(c):
                      float(ok[y == c].mean()) for c in np.unique(y)},
        "per_subject": {str(int(s)): float(ok[subjects == s].mean()) for s in np.unique(subjects)},
    }
    if model.online:
        report["accuracy_at_completion"] = {
            str(q): float(np.mean(model.classes_[p.argmax(axis=1)] == y)) for q, p in zip(fractions, proba_q)}
    return report


def confusion(model, X, y):
    """Confusion matrix (rows: true class, columns: predicted) over model.classes_."""
    if model.online:
        pred = model.classes_[online_probas(model, X, (1.0,))[0].argmax(axis=1)]
    else:
        pred = model.predict(X)
    return confusion_matrix(y, pred, labels=model.classes_)


def winning_scores(model, X, y, fraction=1.0):
    """(score of the winning class, whether it is correct) for every sample."""
    proba = online_probas(model, X, (fraction,))[0] if model.online else model.predict_proba(X)
    return proba.max(axis=1), model.classes_[proba.argmax(axis=1)] == np.asarray(y)
