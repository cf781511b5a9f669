"""The estimator interface shared by every gesture classifier.

All models: ``fit(X, y)``, ``predict(X)``, ``predict_proba(X)``, ``save(dir)``,
``load(dir)``, ``feature_config()``. Static models take frames (N, 28); dynamic
models take a list of samples (n_i, 28). Online models also classify prefixes:
``predict_proba_prefix(sample, n)`` (batch) and ``start()`` / ``step(state, frame)``
(incremental, one frame at a time, same answer on the same prefix).
"""
import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted

from gesture_hri.recognition import persistence

FEATURE_VERSION = 1


class GestureModel(ClassifierMixin, BaseEstimator):
    """Base class: subclasses implement fit, predict_proba and _feature_params."""

    input_kind = "static"
    online = False
    # constructor parameters added after model files were first written: a file without one was built with this value
    # (its metadata's params in `persistence.load_model`, its pickle here)
    legacy_params: dict = {}

    def __setstate__(self, state):
        self.__dict__.update({**self.legacy_params, **state})

    def _feature_params(self) -> dict:
        raise NotImplementedError

    def feature_config(self) -> dict:
        """Everything about the input features a saved model depends on."""
        return {"input": self.input_kind, "feature_version": FEATURE_VERSION, **self._feature_params()}

    def predict(self, X):
        check_is_fitted(self)
        return self.classes_[np.argmax(self.predict_proba(X), axis=1)]

    def save(self, directory, class_names=None, **metadata):
        """Write this fitted model as a model directory (see persistence)."""
        return persistence.save_model(self, directory, class_names=class_names, **metadata)

    @classmethod
    def load(cls, directory):
        """Load a model directory written by `save`; checks class and feature configuration."""
        model, _ = persistence.load_model(directory)
        if not isinstance(model, cls):
            raise persistence.ModelFormatError(f"{directory}: holds a {type(model).__name__}, not a {cls.__name__}")
        return model


class OnlineGestureModel(GestureModel):
    """A dynamic-gesture model that classifies any prefix of a gesture."""

    input_kind = "dynamic"
    online = True

    def predict_proba_prefixes(self, sample, lengths) -> np.ndarray:
        """Class probabilities of the prefixes sample[:n] for n in lengths -> (len(lengths), K)."""
        raise NotImplementedError

    def predict_proba_prefix(self, sample, n: int) -> np.ndarray:
        """Class probabilities of the first n frames of a sample -> (K,)."""
        return self.predict_proba_prefixes(sample, [n])[0]

    def predict_proba(self, samples):
        check_is_fitted(self)
        return np.stack([self.predict_proba_prefixes(s, [len(s)])[0] for s in samples])

    def start(self):
        """State for a new gesture (pass it to `step`)."""
        raise NotImplementedError

    def step(self, state, frame) -> np.ndarray:
        """Add one raw frame (28,) to the gesture in ``state`` and return its class probabilities."""
        raise NotImplementedError
