"""RAW-LSTM and RAW-CNN: online DG classifiers on scaled local-frame frames (torch)."""
import numpy as np
import torch
from torch import nn

from gesture_hri.recognition.augmentation import expand_dynamic
from gesture_hri.recognition.estimator import OnlineGestureModel
from gesture_hri.recognition.local_frame import LocalFrameTracker, to_local_frame
from gesture_hri.recognition.sequence_scaler import ChannelScaler
from gesture_hri.recognition.torch_nets import (CausalCNNNet, LSTMNet, load_module_bytes, make_stepper,
                                               module_to_bytes)

SEQUENCE_ARCHS = ("lstm", "cnn")
SCHEDULES = ("constant", "onecycle")


class SequenceNetClassifier(OnlineGestureModel):
    """A per-timestep sequence network (``arch`` = "lstm" or "cnn") on Psi + channel-scaled frames.

    The loss weights timesteps after ``late_from`` of the gesture by ``late_weight``
    (the paper weights later timesteps more so the model is best near the end).
    ``augment`` adds that many augmented copies of every training sample
    (`augmentation.expand_dynamic`); ``schedule="onecycle"`` uses a one-cycle learning
    rate (peak ``lr``) instead of a constant one; gradients are clipped to norm ``clip``.
    """

    legacy_params = {"augment": 0, "schedule": "constant", "clip": 0.0}

    def __init__(self, arch: str = "lstm", dense: int = 512, hidden: int = 256, noise_std: float = 0.4,
                 dropout: float = 0.5, epochs: int = 30, lr: float = 2e-3, batch_size: int = 32,
                 late_from: float = 0.5, late_weight: float = 2.0, augment: int = 0, schedule: str = "constant",
                 clip: float = 0.0, seed: int = 0):
        self.arch = arch
        self.dense = dense
        self.hidden = hidden
        self.noise_std = noise_std
        self.dropout = dropout
        self.epochs = epochs
        self.lr = lr
        self.batch_size = batch_size
        self.late_from = late_from
        self.late_weight = late_weight
        self.augment = augment
        self.schedule = schedule
        self.clip = clip
        self.seed = seed

    def _feature_params(self):
        return {"features": "raw", "local_frame": True, "channel_scaling": True}

    def _build(self, n_in, n_classes):
        if self.arch == "lstm":
            return LSTMNet(n_in, n_classes, self.dense, self.hidden, self.noise_std, self.dropout)
        if self.arch == "cnn":
            return CausalCNNNet(n_in, n_classes, self.dense, self.hidden, 5, self.noise_std)
        raise ValueError(f"unknown sequence arch '{self.arch}'; choose from {SEQUENCE_ARCHS}")

    def _scaled(self, samples):
        return self.channels_.transform([to_local_frame(s) for s in samples])

    def fit(self, samples, y, progress=None):
        """Train; ``progress`` is an optional callable(epoch, loss) for progress bars."""
        samples, y = list(samples), np.asarray(y)
        if self.schedule not in SCHEDULES:
            raise ValueError(f"unknown schedule '{self.schedule}'; choose from {SCHEDULES}")
        if self.augment:
            samples, y = expand_dynamic(samples, y, self.augment, seed=self.seed)
        self.classes_, yi = np.unique(y, return_inverse=True)
        self.channels_ = ChannelScaler().fit([to_local_frame(s) for s in samples])
        scaled = self._scaled(samples)
        torch.manual_seed(self.seed)
        self.net_ = self._build(scaled[0].shape[1], len(self.classes_))
        self._train(scaled, yi, self.epochs, self.lr, self.schedule, np.random.default_rng(self.seed), progress)
        return self

    def fine_tune(self, samples, y, epochs: int, lr: float, seed: int = 0):
        """Continue training the fitted network on ``samples`` (no augmentation, same scaling), constant ``lr``."""
        y = np.asarray(y)
        unknown = set(y.tolist()) - set(self.classes_.tolist())
        if unknown:
            raise ValueError(f"fine_tune: classes {sorted(unknown)} are not among the model's {self.classes_.tolist()}")
        yi = np.searchsorted(self.classes_, y)
        torch.manual_seed(seed)
        self._train(self._scaled(list(samples)), yi, epochs, lr, "constant", np.random.default_rng(seed))
        return self

    def _train(self, scaled, yi, epochs, lr, schedule, rng, progress=None):
        opt = torch.optim.Adam(self.net_.parameters(), lr=lr)
        lengths = np.array([len(s) for s in scaled])
        n_batches = int(np.ceil(len(scaled) / self.batch_size))
        sched = (torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=epochs * n_batches)
                 if schedule == "onecycle" else None)
        for epoch in range(epochs):
            self.net_.train()
            order = rng.permutation(len(scaled))
            # batches of similar length waste less padding
            order = order[np.argsort(lengths[order] + rng.uniform(0, 10, len(order)), kind="stable")]
            batches = [order[i:i + self.batch_size] for i in range(0, len(order), self.batch_size)]
            total = 0.0
            for b in rng.permutation(len(batches)):
                idx = batches[b]
                t_max = lengths[idx].max()
                x = torch.zeros(len(idx), t_max, scaled[0].shape[1])
                w = torch.zeros(len(idx), t_max)
                for row, i in enumerate(idx):
                    n = lengths[i]
                    x[row, :n] = torch.from_numpy(scaled[i]).float()
                    w[row, :n] = torch.where(torch.arange(n) >= self.late_from * n, self.late_weight, 1.0)
                target = torch.from_numpy(np.repeat(yi[idx], t_max).reshape(len(idx), t_max))
                logits = self.net_(x)
                ce = nn.functional.cross_entropy(logits.reshape(-1, logits.shape[-1]), target.reshape(-1),
                                                 reduction="none").view_as(w)
                loss = (ce * w).sum() / w.sum()
                opt.zero_grad()
                loss.backward()
                if self.clip:
                    nn.utils.clip_grad_norm_(self.net_.parameters(), self.clip)
                opt.step()
                if sched is not None:
                    sched.step()
                total += loss.item()
            if progress is not None:
                progress(epoch, total / len(batches))
        self.net_.eval()
        self.stepper_ = make_stepper(self.net_)

    def predict_proba_prefixes(self, sample, lengths):
        x = torch.from_numpy(self._scaled([sample])[0][:max(lengths)]).float()[None]
        with torch.no_grad():
            proba = torch.softmax(self.net_(x)[0], dim=-1).numpy()
        return proba[np.asarray(lengths) - 1].astype(np.float64)

    def start(self):
        return {"frame": LocalFrameTracker(), "net": self.stepper_.start()}

    def step(self, state, frame):
        local = self.channels_.transform_frame(state["frame"].push(frame))
        logits, state["net"] = self.stepper_.step(state["net"], local)
        z = np.exp(logits.astype(np.float64) - logits.max())
        return z / z.sum()

    def __getstate__(self):
        state = self.__dict__.copy()
        if "net_" in state:
            state["net_"] = module_to_bytes(state["net_"])
        state.pop("stepper_", None)
        return state

    def __setstate__(self, state):
        net = state.get("net_")
        super().__setstate__(state)
        if isinstance(net, bytes):
            self.net_ = load_module_bytes(self._build(len(self.channels_.mean_), len(self.classes_)), net)
            self.stepper_ = make_stepper(self.net_)
