"""Static-gesture classifiers: glove + orientation features (`static_features`) -> one of several heads.

Tree-ensemble heads (rf, et) are evaluated with `CompiledForest` at inference (same
probabilities as scikit-learn, ~100x faster for one frame; `compiled_forest`, as the
full-gesture models: built at the first call, not stored in the model's file). ``augment`` adds that
many glove-fit-augmented copies of the training frames (`augmentation`).
``user_calibration=True`` standardises each user's glove channels with statistics
of that user's own unlabelled frames: per training subject in `fit` (``subjects``
required), and for the current user through `calibrate(frames)` before predicting.
"""
import numpy as np
from sklearn.discriminant_analysis import QuadraticDiscriminantAnalysis
from sklearn.ensemble import (ExtraTreesClassifier, HistGradientBoostingClassifier,
                              RandomForestClassifier, VotingClassifier)
from sklearn.gaussian_process import GaussianProcessClassifier
from sklearn.gaussian_process.kernels import RBF
from sklearn.naive_bayes import GaussianNB
from sklearn.neighbors import KNeighborsClassifier
from sklearn.utils.validation import check_is_fitted

from gesture_hri.recognition.augmentation import expand_static
from gesture_hri.recognition.compiled_forest import compiled_forest
from gesture_hri.recognition.estimator import GestureModel
from gesture_hri.recognition.heads import rbf_svm
from gesture_hri.recognition.static_features import (DEFAULT_FEATURES, PAPER_FEATURES, StaticFeatures,
                                                     UserGloveCalibration)

STATIC_METHODS = ("ann", "qda", "svm", "gp", "knn", "nb", "rf", "et", "hgb", "ensemble")
STATIC_METHOD_LABELS = {
    "ann": "ANN", "qda": "QDA", "svm": "RBF SVM", "gp": "Gaussian Process", "knn": "KNN",
    "nb": "Naive Bayes", "rf": "Random Forest", "et": "Extra Trees", "hgb": "Hist. gradient boosting",
    "ensemble": "ET+SVM+ANN vote",
}
# Extra trees: 200 trees, 30 % of the features per split (chosen by leave-one-subject-out
# over the paper split's training subjects 1-6 only).
ET_TREES, ET_MAX_FEATURES = 200, 0.3


def make_static_head(method: str, seed: int = 0):
    """The scikit-learn classifier behind a static-gesture method name."""
    if method == "ann":
        # imported here: torch takes seconds to import, and a node serving another head never needs it
        from gesture_hri.recognition.torch_nets import NoisyMLPClassifier

        return NoisyMLPClassifier(hidden=(200, 200), noise_std=0.6, weight_decay=1e-4, batch_size=64,
                                  max_epochs=100, seed=seed)
    if method == "qda":
        return QuadraticDiscriminantAnalysis(reg_param=0.05)
    if method == "svm":
        return rbf_svm(10.0, seed)
    if method == "gp":
        return GaussianProcessClassifier(1.0 * RBF(4.0), optimizer=None, max_iter_predict=20, random_state=seed)
    if method == "knn":
        return KNeighborsClassifier(n_neighbors=5)
    if method == "nb":
        return GaussianNB()
    if method == "rf":
        return RandomForestClassifier(n_estimators=100, random_state=seed)
    if method == "et":
        return ExtraTreesClassifier(n_estimators=ET_TREES, max_features=ET_MAX_FEATURES, random_state=seed)
    if method == "hgb":
        return HistGradientBoostingClassifier(max_iter=200, learning_rate=0.1, early_stopping=True, random_state=seed)
    if method == "ensemble":
        return VotingClassifier([("et", make_static_head("et", seed)), ("svm", make_static_head("svm", seed)),
                                 ("ann", make_static_head("ann", seed))], voting="soft")
    raise ValueError(f"unknown static method '{method}'; choose from {STATIC_METHODS}")


class StaticGestureClassifier(GestureModel):
    """SG classifier: (N, 28) frames -> standardised ``features`` (`static_features.FEATURE_SETS`) -> ``method``
    head."""

    input_kind = "static"
    legacy_params = {"augment": 0, "user_calibration": False, "features": PAPER_FEATURES}

    def __init__(self, method: str = "rf", seed: int = 0, augment: int = 0, user_calibration: bool = False,
                 features: str = DEFAULT_FEATURES):
        self.method = method
        self.seed = seed
        self.augment = augment
        self.user_calibration = user_calibration
        self.features = features

    def _feature_params(self):
        params = {"features": self.features, "scaling": "standardise"}
        if self.user_calibration:
            params["user_calibration"] = "glove standardised per user (unlabelled frames)"
        return params

    def fit(self, frames, y, subjects=None):
        """Fit on (N, 28) frames; ``subjects`` (N,) is required with ``user_calibration``."""
        frames, y = np.asarray(frames, dtype=np.float64), np.asarray(y)
        if self.user_calibration:
            if subjects is None or len(subjects) != len(frames):
                raise ValueError("user_calibration=True: fit needs subjects, one id per frame")
            frames = UserGloveCalibration.per_subject(frames, np.asarray(subjects))
        if self.augment:
            frames, y = expand_static(frames, y, self.augment, seed=self.seed)
        self.features_ = StaticFeatures(self.features).fit(frames)
        self.head_ = make_static_head(self.method, self.seed).fit(self.features_.transform(frames), y)
        self.classes_ = np.asarray(self.head_.classes_)
        self.calibration_ = None
        return self

    def calibrate(self, frames):
        """Set the current user's glove statistics from their own unlabelled frames (N, 28)."""
        if not self.user_calibration:
            raise ValueError("this model was trained without user_calibration")
        self.calibration_ = UserGloveCalibration().fit(frames)
        return self

    def predict_proba(self, frames):
        check_is_fitted(self)
        frames = np.asarray(frames, dtype=np.float64)
        if self.user_calibration:
            if self.calibration_ is None:
                raise RuntimeError("user_calibration=True: call calibrate(frames of the current user) first")
            frames = self.calibration_.transform(frames)
        X = self.features_.transform(frames)
        if isinstance(self.head_, (RandomForestClassifier, ExtraTreesClassifier)):
            return compiled_forest(self.head_).predict_proba(X)
        return self.head_.predict_proba(X)

    def __setstate__(self, state):
        state = dict(state)
        state.pop("compiled_", None)  # files written before 2026-12-25 carry a marker of the compiled forest
        super().__setstate__(state)
