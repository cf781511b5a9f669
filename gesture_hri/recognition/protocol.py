"""Evaluation splits: the paper's protocol and leave-one-subject-out."""
from dataclasses import dataclass

import numpy as np
from sklearn.model_selection import train_test_split


@dataclass(frozen=True)
class Split:
    """Index arrays of one evaluation split; ``other`` is the held-out subject's samples."""

    train: np.ndarray
    val: np.ndarray
    test: np.ndarray
    other: np.ndarray
    other_subject: int | None


def default_other_subject(subjects) -> int:
    """The subject held out by default: the one with the highest id."""
    return int(np.max(subjects))


def paper_split(labels, subjects, other_subject=None, seed: int = 0, fractions=(0.70, 0.15, 0.15)) -> Split:
    """Shuffled stratified 70/15/15 split of the trained subjects; ``other_subject`` kept out entirely.

    ``other_subject=None`` picks `default_other_subject`; pass -1 to keep every subject.
    """
    labels, subjects = np.asarray(labels), np.asarray(subjects)
    if other_subject is None:
        other_subject = default_other_subject(subjects)
    other_subject = None if other_subject == -1 else int(other_subject)
    if other_subject is not None and other_subject not in set(subjects.tolist()):
        raise ValueError(f"subject {other_subject} is not in the data (subjects: {sorted(set(subjects.tolist()))})")
    other = np.flatnonzero(subjects == other_subject) if other_subject is not None else np.array([], dtype=int)
    trained = np.flatnonzero(subjects != other_subject)
    strata = labels[trained]
    train, rest = train_test_split(trained, train_size=fractions[0], stratify=strata, random_state=seed)
    val, test = train_test_split(rest, test_size=fractions[2] / (fractions[1] + fractions[2]),
                                 stratify=labels[rest], random_state=seed)
    return Split(np.sort(train), np.sort(val), np.sort(test), other, other_subject)


def loso_folds(subjects):
    """Leave-one-subject-out: yields (subject, train_index, test_index)."""
    subjects = np.asarray(subjects)
    for s in np.unique(subjects):
        yield int(s), np.flatnonzero(subjects != s), np.flatnonzero(subjects == s)
