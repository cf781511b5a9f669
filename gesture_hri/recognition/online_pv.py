"""PV-TS: an online DG classifier on the principal vector of the gesture so far."""
import numpy as np
from sklearn.ensemble import RandomForestClassifier
from sklearn.neighbors import KNeighborsClassifier
from sklearn.preprocessing import StandardScaler

from gesture_hri import channels as ch
from gesture_hri.recognition.heads import rbf_svm
from gesture_hri.recognition.estimator import OnlineGestureModel
from gesture_hri.recognition.local_frame import LocalFrameTracker, to_local_frame
from gesture_hri.recognition.principal_vector import IncrementalPrincipalVector, prefix_principal_vectors
from gesture_hri.recognition.sequence_scaler import ChannelScaler
from gesture_hri.recognition.torch_nets import NoisyMLPClassifier

PV_METHODS = ("ann", "rf", "svm", "knn")


def make_pv_head(method: str, seed: int = 0):
    """The classifier behind a PV-TS method name."""
    if method == "ann":
        return NoisyMLPClassifier(hidden=(512, 256), noise_std=0.1, dropout=0.5, batch_size=128,
                                  max_epochs=60, patience=5, seed=seed)
    if method == "rf":
        return RandomForestClassifier(n_estimators=100, min_samples_leaf=2, random_state=seed)
    if method == "svm":
        return rbf_svm(10.0, seed)
    if method == "knn":
        return KNeighborsClassifier(n_neighbors=5)
    raise ValueError(f"unknown PV-TS method '{method}'; choose from {PV_METHODS}")


class PVOnlineClassifier(OnlineGestureModel):
    """PV-TS: Psi -> channel scaling -> PV of prefix -> standardise -> head.

    Trained on the PVs of the prefixes j = 2, 2 + stride, ... and the full sample
    of every training gesture (the paper uses every j >= 2: stride 1).
    """

    def __init__(self, method: str = "ann", prefix_stride: int = 3, seed: int = 0):
        self.method = method
        self.prefix_stride = prefix_stride
        self.seed = seed

    def _feature_params(self):
        return {"features": "pv-ts", "local_frame": True, "channel_scaling": True}

    def _prefix_features(self, sample):
        return prefix_principal_vectors(self.channels_.transform([to_local_frame(sample)])[0])

    def fit(self, samples, y):
        samples = list(samples)
        self.channels_ = ChannelScaler().fit([to_local_frame(s) for s in samples])
        feats, labels = [], []
        for sample, label in zip(samples, np.asarray(y)):
            pv = self._prefix_features(sample)
            idx = np.unique(np.r_[np.arange(1, len(pv), self.prefix_stride), len(pv) - 1])
            feats.append(pv[idx])
            labels.append(np.full(len(idx), label))
        feats, labels = np.concatenate(feats), np.concatenate(labels)
        self.scaler_ = StandardScaler().fit(feats)
        self.head_ = make_pv_head(self.method, self.seed).fit(self.scaler_.transform(feats), labels)
        self.classes_ = np.asarray(self.head_.classes_)
        return self

    def predict_proba_prefixes(self, sample, lengths):
        pv = self._prefix_features(sample)
        return self.head_.predict_proba(self.scaler_.transform(pv[np.asarray(lengths) - 1]))

    def start(self):
        return {"frame": LocalFrameTracker(), "pv": IncrementalPrincipalVector(ch.N_CHANNELS)}

    def step(self, state, frame):
        local = self.channels_.transform_frame(state["frame"].push(frame))
        pv = state["pv"].push(local)
        return self.head_.predict_proba(self.scaler_.transform(pv[None, :]))[0]
