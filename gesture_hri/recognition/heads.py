"""Shared classifier heads."""
from sklearn.calibration import CalibratedClassifierCV
from sklearn.svm import SVC


def rbf_svm(C: float = 10.0, seed: int = 0):
    """RBF SVM with probabilities from sigmoid calibration on internal cross-validation."""
    return CalibratedClassifierCV(SVC(C=C, gamma="scale", random_state=seed), ensemble=False, cv=3)
