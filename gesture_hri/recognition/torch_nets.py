"""Torch networks: a noisy MLP classifier head, an LSTM and a causal CNN sequence model.

The sequence models map (B, T, C) to per-timestep logits (B, T, K) and offer a
one-frame ``step`` that carries a state, giving the same output as ``forward``
on the same prefix (the LSTM keeps its hidden state, the CNN a window of inputs).
"""
import io

import numpy as np
import torch
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data
from torch import nn


class GaussianNoise(nn.Module):
    """Adds N(0, sigma^2) noise in training mode; identity at inference."""

    def __init__(self, sigma: float):
        super().__init__()
        self.sigma = sigma

    def forward(self, x):
        if self.training and self.sigma > 0:
            return x + torch.randn_like(x) * self.sigma
        return x


def make_mlp(n_in, n_out, hidden, noise_std, dropout) -> nn.Sequential:
    """Dense ReLU layers, each followed by Gaussian noise (and dropout), softmax-free output."""
    layers, width = [], n_in
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU(), GaussianNoise(noise_std)]
        if dropout > 0:
            layers.append(nn.Dropout(dropout))
        width = h
    layers.append(nn.Linear(width, n_out))
    return nn.Sequential(*layers)


def module_to_bytes(module: nn.Module) -> bytes:
    """Serialise a module's state_dict with torch.save."""
    buf = io.BytesIO()
    torch.save(module.state_dict(), buf)
    return buf.getvalue()


def load_module_bytes(module: nn.Module, data: bytes) -> nn.Module:
    """Load a state_dict written by `module_to_bytes` (weights_only: no code is executed)."""
    module.load_state_dict(torch.load(io.BytesIO(data), weights_only=True))
    return module.eval()


class NoisyMLPClassifier(ClassifierMixin, BaseEstimator):
    """scikit-learn style feed-forward ANN (torch): ReLU layers with Gaussian noise.

    Trained with Adam on cross-entropy plus L2 weight decay; early stopping on a
    stratified validation fraction of the training data (patience in epochs).
    """

    def __init__(self, hidden=(200, 200), noise_std=0.6, dropout=0.0, lr=1e-3, weight_decay=1e-4,
                 batch_size=32, max_epochs=200, patience=10, validation_fraction=0.1, seed=0):
        self.hidden = hidden
        self.noise_std = noise_std
        self.dropout = dropout
        self.lr = lr
        self.weight_decay = weight_decay
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.patience = patience
        self.validation_fraction = validation_fraction
        self.seed = seed

    def fit(self, X, y):
        X, y = validate_data(self, X, y, dtype=np.float32)
        check_classification_targets(y)
        self.classes_, yi = np.unique(y, return_inverse=True)
        rng = np.random.default_rng(self.seed)
        torch.manual_seed(self.seed)
        n_val = int(round(len(X) * self.validation_fraction)) if self.patience else 0
        order = rng.permutation(len(X))
        val_idx, tr_idx = order[:n_val], order[n_val:]
        self.net_ = make_mlp(X.shape[1], len(self.classes_), tuple(self.hidden), self.noise_std, self.dropout)
        opt = torch.optim.Adam(self.net_.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        Xt, yt = torch.from_numpy(X), torch.from_numpy(yi.astype(np.int64))
        best, best_state, waited = np.inf, None, 0
        loss_fn = nn.CrossEntropyLoss()
        for _ in range(self.max_epochs):
            self.net_.train()
            perm = torch.from_numpy(rng.permutation(tr_idx))
            for start in range(0, len(perm), self.batch_size):
                b = perm[start:start + self.batch_size]
                opt.zero_grad()
                loss_fn(self.net_(Xt[b]), yt[b]).backward()
                opt.step()
            if n_val:
                self.net_.eval()
                with torch.no_grad():
                    val_loss = loss_fn(self.net_(Xt[val_idx]), yt[val_idx]).item()
                if val_loss < best - 1e-4:
                    best, waited = val_loss, 0
                    best_state = {k: v.clone() for k, v in self.net_.state_dict().items()}
                else:
                    waited += 1
                    if waited >= self.patience:
                        break
        if best_state is not None:
            self.net_.load_state_dict(best_state)
        self.net_.eval()
        return self

    def predict_proba(self, X):
        check_is_fitted(self)
        return self.proba_of(validate_data(self, X, dtype=np.float32, reset=False))

    def proba_of(self, X) -> np.ndarray:
        """Class probabilities of a 2-D array of the fitted width, unchecked (`predict_proba` checks it)."""
        with torch.no_grad():
            logits = self.net_(torch.as_tensor(np.asarray(X, dtype=np.float32)))
            return torch.softmax(logits, dim=-1).numpy().astype(np.float64)

    def predict(self, X):
        proba = self.predict_proba(X)  # checks the fit first
        return self.classes_[np.argmax(proba, axis=1)]

    def __getstate__(self):
        state = self.__dict__.copy()
        if "net_" in state:
            state["net_"] = module_to_bytes(state["net_"])
        return state

    def __setstate__(self, state):
        net = state.get("net_")
        self.__dict__.update(state)
        if isinstance(net, bytes):
            n_in = torch.load(io.BytesIO(net), weights_only=True)["0.weight"].shape[1]
            self.net_ = load_module_bytes(
                make_mlp(n_in, len(self.classes_), tuple(self.hidden), self.noise_std, self.dropout), net)


class LSTMNet(nn.Module):
    """Dense(tanh) + Gaussian noise -> LSTM -> dropout -> per-timestep logits."""

    def __init__(self, n_in, n_classes, dense=512, hidden=256, noise_std=0.4, dropout=0.5):
        super().__init__()
        self.dense = nn.Linear(n_in, dense)
        self.noise = GaussianNoise(noise_std)
        self.lstm = nn.LSTM(dense, hidden, batch_first=True)
        self.drop = nn.Dropout(dropout)
        self.out = nn.Linear(hidden, n_classes)

    def forward(self, x):
        h, _ = self.lstm(self.noise(torch.tanh(self.dense(x))))
        return self.out(self.drop(h))

    def start(self):
        """Empty recurrent state."""
        return None

    def step(self, state, frame):
        """One frame (C,) -> (logits (K,), new state)."""
        h, state = self.lstm(torch.tanh(self.dense(frame.view(1, 1, -1))), state)
        return self.out(h[0, 0]), state


class CausalCNNNet(nn.Module):
    """Dense(tanh) -> two causal Conv1d(ReLU) + Gaussian noise -> per-timestep logits.

    Causal (left) zero padding: the output at t only sees frames <= t, so a
    prefix's last output is final as soon as that frame arrives.
    """

    def __init__(self, n_in, n_classes, dense=512, filters=100, kernel=5, noise_std=0.2):
        super().__init__()
        self.kernel = kernel
        self.dense = nn.Linear(n_in, dense)
        self.conv1 = nn.Conv1d(dense, filters, kernel)
        self.conv2 = nn.Conv1d(filters, filters, kernel)
        self.noise = GaussianNoise(noise_std)
        self.out = nn.Linear(filters, n_classes)

    def forward(self, x):
        pad = self.kernel - 1
        h = torch.tanh(self.dense(x)).transpose(1, 2)
        h = self.noise(torch.relu(self.conv1(nn.functional.pad(h, (pad, 0)))))
        h = self.noise(torch.relu(self.conv2(nn.functional.pad(h, (pad, 0)))))
        return self.out(h.transpose(1, 2))

    def start(self):
        """Zero windows (the causal padding) for both convolutions."""
        return (torch.zeros(self.dense.out_features, self.kernel),
                torch.zeros(self.conv1.out_channels, self.kernel))

    def step(self, state, frame):
        """One frame (C,) -> (logits (K,), new state)."""
        win1, win2 = state
        win1 = torch.cat([win1[:, 1:], torch.tanh(self.dense(frame)).view(-1, 1)], dim=1)
        h1 = torch.relu((self.conv1.weight * win1).sum(dim=(1, 2)) + self.conv1.bias)
        win2 = torch.cat([win2[:, 1:], h1.view(-1, 1)], dim=1)
        h2 = torch.relu((self.conv2.weight * win2).sum(dim=(1, 2)) + self.conv2.bias)
        return self.out(h2), (win1, win2)


def _sigmoid(x):
    return 0.5 * (1.0 + np.tanh(0.5 * x))


class NumpyLSTMStepper:
    """Float32 numpy copy of an `LSTMNet` for one-frame inference (same maths as `LSTMNet.step`).

    Avoids torch's per-call overhead: one online step is a handful of small matrix-vector products.
    """

    def __init__(self, net: LSTMNet):
        sd = {k: v.detach().numpy().astype(np.float32) for k, v in net.state_dict().items()}
        self.w_dense, self.b_dense = sd["dense.weight"], sd["dense.bias"]
        self.w_ih, self.w_hh = sd["lstm.weight_ih_l0"], sd["lstm.weight_hh_l0"]
        self.b_gates = sd["lstm.bias_ih_l0"] + sd["lstm.bias_hh_l0"]
        self.w_out, self.b_out = sd["out.weight"], sd["out.bias"]

    def start(self):
        """Zero hidden and cell state."""
        zeros = np.zeros(self.w_hh.shape[1], dtype=np.float32)
        return zeros, zeros.copy()

    def step(self, state, frame):
        """One frame (C,) -> (logits (K,), new state)."""
        h, c = state
        a = np.tanh(self.w_dense @ frame.astype(np.float32) + self.b_dense)
        i, f, g, o = np.split(self.w_ih @ a + self.w_hh @ h + self.b_gates, 4)  # torch gate order
        c = _sigmoid(f) * c + _sigmoid(i) * np.tanh(g)
        h = _sigmoid(o) * np.tanh(c)
        return self.w_out @ h + self.b_out, (h, c)


class TorchStepper:
    """Wraps a sequence net's torch ``step`` with numpy in and out."""

    def __init__(self, net):
        self.net = net

    def start(self):
        return self.net.start()

    def step(self, state, frame):
        with torch.no_grad():
            logits, state = self.net.step(state, torch.from_numpy(np.asarray(frame, dtype=np.float32)))
        return logits.numpy(), state


def make_stepper(net):
    """The fastest one-frame inference object for a sequence net."""
    return NumpyLSTMStepper(net) if isinstance(net, LSTMNet) else TorchStepper(net)
