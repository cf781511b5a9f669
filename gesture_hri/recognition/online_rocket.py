"""MiniRocket-style online DG classifier: causal random convolutions, PPV pooling, logistic head.

Each kernel has 9 taps with MiniRocket weights (three taps 2, six taps -1), a
dilation, and a random subset of channels whose values it sums. Its output at
time t uses frames t, t-d, ..., t-8d only (causal; before the gesture start the
first frame is repeated). The features of a prefix are the proportions of
positive values (PPV) of every kernel output minus each of its biases over the
prefix; they are running counts, so one frame costs the same however long the
gesture is.
"""
import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

from gesture_hri.recognition.estimator import OnlineGestureModel
from gesture_hri.recognition.local_frame import LocalFrameTracker, to_local_frame
from gesture_hri.recognition.sequence_scaler import ChannelScaler

N_TAPS = 9
# Kernel outputs are rounded to this many decimals so the batch (matrix) and the
# incremental (vector) paths, whose summation orders differ, compare identically
# with the biases (a constant window gives exactly 0 for these zero-sum kernels).
OUTPUT_DECIMALS = 9


class CausalRocketFeatures:
    """Random causal convolution kernels (fitted biases) with running PPV pooling."""

    def __init__(self, dilations=(1, 2, 4, 8, 16), kernels_per_dilation=32, n_biases=4, max_channels=3, seed=0):
        self.dilations = tuple(dilations)
        self.kernels_per_dilation = kernels_per_dilation
        self.n_biases = n_biases
        self.max_channels = max_channels
        self.seed = seed

    def fit(self, samples):
        rng = np.random.default_rng(self.seed)
        n_ch = samples[0].shape[1]
        k = self.kernels_per_dilation
        self.weights_ = np.zeros((len(self.dilations), k, N_TAPS, n_ch))
        for g in range(len(self.dilations)):
            for i in range(k):
                taps = np.full(N_TAPS, -1.0)
                taps[rng.choice(N_TAPS, 3, replace=False)] = 2.0
                chans = rng.choice(n_ch, rng.integers(1, self.max_channels + 1), replace=False)
                self.weights_[g, i][:, chans] = taps[:, None]
        pick = rng.choice(len(samples), min(len(samples), 64), replace=False)
        outputs = np.concatenate([self.conv_outputs(samples[i]) for i in pick])
        levels = rng.uniform(0.1, 0.9, (outputs.shape[1], self.n_biases))
        self.biases_ = np.stack([np.quantile(outputs[:, j], levels[j]) for j in range(outputs.shape[1])])
        return self

    @property
    def n_features(self):
        return self.biases_.size

    def conv_outputs(self, sample) -> np.ndarray:
        """Kernel outputs at every timestep (n, n_kernels)."""
        n = len(sample)
        reach = (N_TAPS - 1) * max(self.dilations)
        padded = np.concatenate([np.repeat(sample[:1], reach, axis=0), sample])
        t = np.arange(n) + reach
        outs = []
        for g, d in enumerate(self.dilations):
            idx = t[:, None] - d * np.arange(N_TAPS - 1, -1, -1)[None, :]
            taps = padded[idx].reshape(n, -1)
            outs.append(taps @ self.weights_[g].reshape(self.kernels_per_dilation, -1).T)
        return np.round(np.concatenate(outs, axis=1), OUTPUT_DECIMALS)

    def prefix_features(self, sample) -> np.ndarray:
        """PPV features of every prefix (n, n_features)."""
        positive = self.conv_outputs(sample)[:, :, None] > self.biases_[None]
        counts = np.cumsum(positive, axis=0).reshape(len(sample), -1)
        return counts / np.arange(1, len(sample) + 1)[:, None]

    def start(self):
        """Empty running state."""
        reach = (N_TAPS - 1) * max(self.dilations)
        return {"buffer": None, "reach": reach, "counts": np.zeros(self.biases_.shape), "n": 0}

    def step(self, state, frame) -> np.ndarray:
        """Push one frame; returns the PPV features of the prefix so far."""
        if state["buffer"] is None:
            state["buffer"] = np.repeat(frame[None, :], state["reach"] + 1, axis=0)
        else:
            state["buffer"] = np.concatenate([state["buffer"][1:], frame[None, :]])
        last = state["reach"]
        outs = []
        for g, d in enumerate(self.dilations):
            taps = state["buffer"][last - d * np.arange(N_TAPS - 1, -1, -1)].ravel()
            outs.append(self.weights_[g].reshape(self.kernels_per_dilation, -1) @ taps)
        state["counts"] += np.round(np.concatenate(outs), OUTPUT_DECIMALS)[:, None] > self.biases_
        state["n"] += 1
        return state["counts"].ravel() / state["n"]


class RocketOnlineClassifier(OnlineGestureModel):
    """Psi -> channel scaling -> causal random-convolution PPV features -> logistic regression."""

    def __init__(self, kernels_per_dilation: int = 24, n_biases: int = 4, prefix_stride: int = 6,
                 min_prefix: int = 5, C: float = 0.1, seed: int = 0):
        self.kernels_per_dilation = kernels_per_dilation
        self.n_biases = n_biases
        self.prefix_stride = prefix_stride
        self.min_prefix = min_prefix
        self.C = C
        self.seed = seed

    def _feature_params(self):
        return {"features": "causal-rocket-ppv", "kernels_per_dilation": self.kernels_per_dilation,
                "n_biases": self.n_biases, "local_frame": True, "channel_scaling": True}

    def _scaled(self, sample):
        return self.channels_.transform([to_local_frame(sample)])[0]

    def fit(self, samples, y):
        samples = list(samples)
        self.channels_ = ChannelScaler().fit([to_local_frame(s) for s in samples])
        scaled = [self._scaled(s) for s in samples]
        self.rocket_ = CausalRocketFeatures(kernels_per_dilation=self.kernels_per_dilation,
                                            n_biases=self.n_biases, seed=self.seed).fit(scaled)
        feats, labels = [], []
        for sample, label in zip(scaled, np.asarray(y)):
            f = self.rocket_.prefix_features(sample)
            idx = np.unique(np.r_[np.arange(min(self.min_prefix, len(f)) - 1, len(f), self.prefix_stride),
                                  len(f) - 1])
            feats.append(f[idx])
            labels.append(np.full(len(idx), label))
        feats, labels = np.concatenate(feats), np.concatenate(labels)
        self.scaler_ = StandardScaler().fit(feats)
        self.head_ = LogisticRegression(C=self.C, max_iter=200).fit(self.scaler_.transform(feats), labels)
        self.classes_ = np.asarray(self.head_.classes_)
        return self

    def _proba(self, feats):
        z = self.scaler_.transform(feats) @ self.head_.coef_.T + self.head_.intercept_
        z = np.exp(z - z.max(axis=1, keepdims=True))
        return z / z.sum(axis=1, keepdims=True)

    def predict_proba_prefixes(self, sample, lengths):
        return self._proba(self.rocket_.prefix_features(self._scaled(sample))[np.asarray(lengths) - 1])

    def start(self):
        return {"frame": LocalFrameTracker(), "rocket": self.rocket_.start()}

    def step(self, state, frame):
        local = self.channels_.transform_frame(state["frame"].push(frame))
        return self._proba(self.rocket_.step(state["rocket"], local)[None, :])[0]
