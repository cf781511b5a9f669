"""Fast evaluation of a fitted full-gesture pipeline (`FullGestureClassifier.pipeline_`) on a few samples.

scikit-learn validates the input of every step of ``Pipeline.predict_proba`` (and of every member of a
voting ensemble): for the four crops of a live block that is over half of the call's ~0.9 ms. `pipeline_proba`
computes the same probabilities from the fitted steps' own attributes and functions, for the step types the
full-gesture models use (Psi, channel scaling, CI or PV features, standardisation; logistic regression, the
torch MLP, their soft vote, and tree ensembles through `CompiledForest`, built once per fitted forest and kept
while it lives), and returns None for any other pipeline, which then takes scikit-learn's path.
``test/test_fast_pipeline.py`` checks both paths give the same numbers.
"""
from __future__ import annotations

import numpy as np
from sklearn.ensemble import ExtraTreesClassifier, RandomForestClassifier, VotingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler
from sklearn.utils.extmath import softmax

from gesture_hri.recognition.compiled_forest import compiled_forest
from gesture_hri.recognition.cubic_resample import CubicResample, cubic_resample
from gesture_hri.recognition.local_frame import LocalFrame, to_local_frame
from gesture_hri.recognition.principal_vector import PrincipalVectorFeatures, principal_vector
from gesture_hri.recognition.sequence_scaler import ChannelScaler
from gesture_hri.recognition.torch_nets import NoisyMLPClassifier


def _transform(step, X):
    """One fitted transformer applied as its ``transform`` would, or NotImplemented."""
    kind = type(step)
    if kind is LocalFrame:
        return [to_local_frame(s) for s in X]
    if kind is ChannelScaler:
        return [step.transform_frame(s) for s in X]
    if kind is CubicResample:
        return np.stack([cubic_resample(s, step.n_knots).ravel() for s in X])
    if kind is PrincipalVectorFeatures:
        return np.stack([principal_vector(s) for s in X])
    if kind is StandardScaler and step.with_mean and step.with_std and step.scale_ is not None:
        return (np.asarray(X, dtype=np.float64) - step.mean_) / step.scale_
    return NotImplemented


def _head_proba(head, X):
    """A fitted classifier's ``predict_proba(X)``, or NotImplemented."""
    kind = type(head)
    if kind is NoisyMLPClassifier:
        return head.proba_of(X)
    if kind in (ExtraTreesClassifier, RandomForestClassifier):  # (scikit-learn's own path for NaN features)
        return compiled_forest(head).predict_proba(X) if np.isfinite(X).all() else NotImplemented
    if kind is LogisticRegression and len(head.classes_) > 2:  # multinomial: softmax of the decision function
        return softmax(X @ head.coef_.T + head.intercept_, copy=False)
    if kind is VotingClassifier and head.voting == "soft" and head.weights is None:
        members = [_head_proba(member, X) for member in head.estimators_]
        if any(p is NotImplemented for p in members):
            return NotImplemented
        return np.mean(members, axis=0)
    return NotImplemented


def pipeline_proba(pipeline, samples) -> np.ndarray | None:
    """``pipeline.predict_proba(samples)`` without the per-step validation; None where a step is not one of the
    supported kinds or the samples are not finite (scikit-learn's path then raises its own error)."""
    X = [np.asarray(s, dtype=np.float64) for s in samples]
    if not all(np.isfinite(s).all() for s in X):
        return None
    for _, step in pipeline.steps[:-1]:
        X = _transform(step, X)
        if X is NotImplemented:
            return None
    proba = _head_proba(pipeline.steps[-1][1], X)
    return None if proba is NotImplemented else proba
