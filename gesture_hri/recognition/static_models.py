"""Static-gesture classifiers: glove + pitch features -> one of several heads."""
import numpy as np
from sklearn.discriminant_analysis import QuadraticDiscriminantAnalysis
from sklearn.ensemble import ExtraTreesClassifier, RandomForestClassifier, VotingClassifier
from sklearn.gaussian_process import GaussianProcessClassifier
from sklearn.gaussian_process.kernels import RBF
from sklearn.naive_bayes import GaussianNB
from sklearn.neighbors import KNeighborsClassifier

from gesture_hri.recognition.heads import rbf_svm
from gesture_hri.recognition.estimator import GestureModel
from gesture_hri.recognition.static_features import StaticFeatures
from gesture_hri.recognition.torch_nets import NoisyMLPClassifier

STATIC_METHODS = ("ann", "qda", "svm", "gp", "knn", "nb", "rf", "et", "ensemble")
STATIC_METHOD_LABELS = {
    "ann": "ANN", "qda": "QDA", "svm": "RBF SVM", "gp": "Gaussian Process", "knn": "KNN",
    "nb": "Naive Bayes", "rf": "Random Forest", "et": "Extra Trees", "ensemble": "ET+SVM+ANN vote",
}


def make_static_head(method: str, seed: int = 0):
    """The scikit-learn classifier behind a static-gesture method name."""
    if method == "ann":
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
        return ExtraTreesClassifier(n_estimators=300, random_state=seed)
    if method == "ensemble":
        return VotingClassifier([("et", make_static_head("et", seed)), ("svm", make_static_head("svm", seed)),
                                 ("ann", make_static_head("ann", seed))], voting="soft")
    raise ValueError(f"unknown static method '{method}'; choose from {STATIC_METHODS}")


class StaticGestureClassifier(GestureModel):
    """SG classifier: (N, 28) frames -> standardised glove + pitch -> ``method`` head."""

    input_kind = "static"

    def __init__(self, method: str = "rf", seed: int = 0):
        self.method = method
        self.seed = seed

    def _feature_params(self):
        return {"features": "glove22+pitch", "scaling": "standardise"}

    def fit(self, frames, y):
        self.features_ = StaticFeatures().fit(frames)
        self.head_ = make_static_head(self.method, self.seed).fit(self.features_.transform(frames), np.asarray(y))
        self.classes_ = np.asarray(self.head_.classes_)
        return self

    def predict_proba(self, frames):
        return self.head_.predict_proba(self.features_.transform(frames))
