"""Full-gesture DG classifiers: Psi -> channel scaling -> CI or PV features -> head.

``augment`` adds that many augmented copies of every training sample (speed, time warp,
amplitude, rotation about the vertical axis and tilt about a horizontal one, glove fit; see
`augmentation`). ``prior_weight`` > 0 blends a prior model's scores (``fit(..., prior=)``) into
the model's own: enrolment refits the model on the training samples and the user's, and keeps
the population model it started from as the prior, so that the refit's own variance costs the
training subjects less (docs/recognition.md, "Enrolment"). ``proba_power`` raises the scores to that
power and renormalises them (the class order is kept): a forest's soft vote is sharpened before the final
blend with the online model and the decision thresholds (docs/recognition.md, "Extra trees for dg_full").
"""
import copy

import numpy as np
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.ensemble import ExtraTreesClassifier, RandomForestClassifier, VotingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.validation import check_is_fitted

from gesture_hri.recognition.augmentation import expand_dynamic
from gesture_hri.recognition.cubic_resample import CubicResample
from gesture_hri.recognition.fast_pipeline import pipeline_proba
from gesture_hri.recognition.heads import rbf_svm
from gesture_hri.recognition.estimator import GestureModel
from gesture_hri.recognition.local_frame import LocalFrame
from gesture_hri.recognition.principal_vector import PrincipalVectorFeatures
from gesture_hri.recognition.score_blend import geometric_blend, sharpen
from gesture_hri.recognition.sequence_scaler import ChannelScaler
from gesture_hri.recognition.torch_nets import NoisyMLPClassifier

FULL_METHODS = ("ann", "lda", "knn", "rf", "et", "svm", "lr", "ann+lr")
FULL_ET_TREES, FULL_ET_MIN_LEAF = 100, 3  # the "et" head: extra trees, sqrt(n_features) features per split
# the deployed model's head and its vote sharpened (docs/recognition.md, "Extra trees for dg_full"): what the
# shipped final_online_weight and tau_dynamic were chosen for
DEPLOYED_FULL_HEAD = {"method": "et", "proba_power": 4.0}
FULL_FEATURES = ("ci", "pv")


def make_full_head(method: str, features: str, seed: int = 0):
    """The classifier behind a full-gesture method name."""
    if method == "ann":
        hidden = (100, 200) if features == "ci" else (300, 300)
        return NoisyMLPClassifier(hidden=hidden, noise_std=0.1, weight_decay=1e-4, batch_size=64, seed=seed)
    if method == "lda":
        return LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto")
    if method == "knn":
        return KNeighborsClassifier(n_neighbors=5)
    if method == "rf":
        return RandomForestClassifier(n_estimators=200, random_state=seed)
    if method == "et":  # fitted on 2 threads; inference takes `CompiledForest` (fast_pipeline)
        return ExtraTreesClassifier(n_estimators=FULL_ET_TREES, min_samples_leaf=FULL_ET_MIN_LEAF, random_state=seed,
                                    n_jobs=2)
    if method == "svm":
        return rbf_svm(10.0, seed)
    if method == "lr":
        return LogisticRegression(C=0.1, max_iter=3000)
    if method == "ann+lr":
        members = [(m, make_full_head(m, features, seed)) for m in ("ann", "lr")]
        return VotingClassifier(members, voting="soft")
    raise ValueError(f"unknown full-gesture method '{method}'; choose from {FULL_METHODS}")


def full_model_mismatch(model) -> str | None:
    """How a loaded full-gesture model's head differs from the deployed one (`DEPLOYED_FULL_HEAD`); None: it does
    not."""
    params = model.get_params(deep=False) if hasattr(model, "get_params") else {}
    differs = [f"{k} {params.get(k)!r} (shipped: {v!r})" for k, v in DEPLOYED_FULL_HEAD.items() if params.get(k) != v]
    return ", ".join(differs) or None


class FullGestureClassifier(GestureModel):
    """DG classifier on complete gestures (CI-FULL or PV-FULL)."""

    input_kind = "dynamic"
    legacy_params = {"augment": 0, "prior_weight": 0.0, "proba_power": 1.0}

    def __init__(self, features: str = "ci", method: str = "ann", n_knots: int = 20, seed: int = 0,
                 augment: int = 0, prior_weight: float = 0.0, proba_power: float = 1.0):
        self.features = features
        self.method = method
        self.n_knots = n_knots
        self.seed = seed
        self.augment = augment
        self.prior_weight = prior_weight
        self.proba_power = proba_power

    def _feature_params(self):
        if self.features == "ci":
            return {"features": "ci", "n_knots": self.n_knots, "local_frame": True, "channel_scaling": True}
        if self.features == "pv":
            return {"features": "pv", "local_frame": True, "channel_scaling": True}
        raise ValueError(f"unknown full-gesture features '{self.features}'; choose from {FULL_FEATURES}")

    def _extractor(self):
        self._feature_params()
        return CubicResample(self.n_knots) if self.features == "ci" else PrincipalVectorFeatures()

    def fit(self, samples, y, prior=None):
        """Fit on ``samples`` (list of (n_i, 28)) and labels ``y``; ``prior``: a fitted FullGestureClassifier with
        the same classes whose scores are blended in with weight ``prior_weight`` (its own prior, where it has
        one: the population model stays the prior however often a model is re-enrolled; ignored with prior_weight
        0). A blended model's predict_proba runs both pipelines (twice the cost of one)."""
        if not 0.0 <= self.prior_weight < 1.0:
            raise ValueError(f"prior_weight must be in [0, 1), got {self.prior_weight}")
        if not 0.0 < self.proba_power <= 10.0:
            raise ValueError(f"proba_power must be in (0, 10], got {self.proba_power}")
        if self.prior_weight > 0.0:
            if not isinstance(prior, FullGestureClassifier):
                raise ValueError("prior_weight > 0 needs a fitted FullGestureClassifier as fit(..., prior=)")
            check_is_fitted(prior)
            labels = np.unique(np.asarray(y))
            if not np.array_equal(prior.classes_, labels):
                raise ValueError(f"the prior model's classes {list(prior.classes_)} differ from the training "
                                 f"labels' {list(labels)}")
        self.pipeline_ = make_pipeline(LocalFrame(), ChannelScaler(), self._extractor(), StandardScaler(),
                                       make_full_head(self.method, self.features, self.seed))
        samples, y = list(samples), np.asarray(y)
        if self.augment:
            samples, y = expand_dynamic(samples, y, self.augment, seed=self.seed)
        self.pipeline_.fit(samples, y)
        self.classes_ = np.asarray(self.pipeline_.classes_)
        self.prior_ = None
        if self.prior_weight > 0.0:
            self.prior_ = copy.deepcopy(prior.prior_ if prior.prior_ is not None else prior.pipeline_)
        return self

    @staticmethod
    def _pipeline_proba(pipeline, samples):
        proba = pipeline_proba(pipeline, samples)  # the same numbers, without sklearn's per-step checks
        return pipeline.predict_proba(samples) if proba is None else proba

    def predict_proba(self, samples):
        check_is_fitted(self)
        samples = list(samples)
        proba = self._pipeline_proba(self.pipeline_, samples)
        if self.prior_ is not None:
            proba = geometric_blend(proba, self._pipeline_proba(self.prior_, samples), self.prior_weight)
        return proba if self.proba_power == 1.0 else sharpen(proba, self.proba_power)

    def __setstate__(self, state):
        super().__setstate__({"prior_": None, **state})  # fitted before the prior option: no prior
