"""PNG plots (matplotlib, Agg): confusion matrix, accuracy vs completion, threshold trade-off."""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (backend must be chosen first)
import numpy as np  # noqa: E402


def plot_confusion(cm, class_names, title, path) -> Path:
    """Row-normalised confusion matrix."""
    cm = np.asarray(cm, dtype=float)
    norm = cm / np.maximum(cm.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(6, 5.5))
    im = ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
    ax.set_xticks(range(len(class_names)), class_names, rotation=90, fontsize=7)
    ax.set_yticks(range(len(class_names)), class_names, fontsize=7)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.046)
    return _save(fig, path)


def plot_completion(curves: dict, title, path) -> Path:
    """Accuracy against gesture completion; curves = {label: (fractions, accuracies)}."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, (fractions, accs) in curves.items():
        ax.plot(100 * np.asarray(fractions), 100 * np.asarray(accs), marker="o", label=label)
    ax.set_xlabel("gesture completion (%)")
    ax.set_ylabel("accuracy (%)")
    ax.set_ylim(0, 101)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    return _save(fig, path)


def plot_threshold(scores, correct, thresholds, fnr, tnr, title, path) -> Path:
    """Sorted winning scores (errors marked) and FNR / TNR against the acceptance threshold."""
    scores, correct = np.asarray(scores), np.asarray(correct, dtype=bool)
    order = np.argsort(scores)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.8))
    ax1.plot(scores[order], ".", ms=2, label="winning score")
    bad = np.flatnonzero(~correct[order])
    ax1.plot(bad, scores[order][bad], "rx", label="misclassified")
    ax1.set_xlabel("sample (sorted)")
    ax1.set_ylabel("score")
    ax1.legend(fontsize=7)
    ax2.plot(thresholds, fnr, label="FNR (correct rejected)")
    ax2.plot(thresholds, tnr, label="TNR (errors rejected)")
    ax2.set_xlabel("score threshold")
    ax2.set_ylabel("ratio")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    return _save(fig, path)


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
