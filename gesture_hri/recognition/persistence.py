"""Model directories: ``model.json`` (metadata) + ``model.joblib`` (the fitted estimator).

Format (see docs/recognition.md): model.json holds format_version, the model class,
its constructor parameters, the feature configuration, classes, class names and
any training metadata (data hash, metrics, synthetic flag). model.joblib is the
fitted estimator; torch networks inside it are stored as torch.save'd state_dicts
and reloaded with ``weights_only=True``.

Security: joblib files are pickles. Unpickling runs code chosen by whoever wrote
the file, so load model directories only from sources you trust.
"""
import hashlib
import importlib
import json
from pathlib import Path

import joblib
import numpy as np

FORMAT_VERSION = 1
METADATA_FILE = "model.json"
ESTIMATOR_FILE = "model.joblib"
_ALLOWED_PREFIX = "gesture_hri.recognition."


class ModelFormatError(Exception):
    """A model directory is missing, corrupt, or incompatible with this code."""


def data_hash(*arrays) -> str:
    """SHA-256 over the bytes of the given arrays (or lists of arrays): identifies training data."""
    digest = hashlib.sha256()
    for arr in arrays:
        parts = arr if isinstance(arr, (list, tuple)) else [arr]
        for part in parts:
            part = np.ascontiguousarray(part)
            digest.update(str(part.shape).encode())
            digest.update(part.tobytes())
    return digest.hexdigest()


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def save_model(model, directory, class_names=None, **metadata) -> Path:
    """Write a fitted model to ``directory`` (created if needed); returns the directory."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    cls = type(model)
    meta = {
        "format_version": FORMAT_VERSION,
        "model_class": f"{cls.__module__}:{cls.__qualname__}",
        "params": _jsonable(model.get_params()),
        "feature_config": _jsonable(model.feature_config()),
        "classes": _jsonable(model.classes_),
        "class_names": list(class_names) if class_names is not None else [str(c) for c in model.classes_],
        **_jsonable(metadata),
    }
    joblib.dump(model, directory / ESTIMATOR_FILE)
    (directory / METADATA_FILE).write_text(json.dumps(meta, indent=2) + "\n")
    return directory


def read_metadata(directory) -> dict:
    """Parse and validate ``model.json`` of a model directory."""
    path = Path(directory) / METADATA_FILE
    try:
        meta = json.loads(path.read_text())
    except FileNotFoundError:
        raise ModelFormatError(f"{path}: no model metadata file (is {directory} a model directory?)") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFormatError(f"{path}: corrupt metadata ({exc})") from None
    for key in ("format_version", "model_class", "params", "feature_config", "classes"):
        if key not in meta:
            raise ModelFormatError(f"{path}: field '{key}' is missing")
    if meta["format_version"] != FORMAT_VERSION:
        raise ModelFormatError(
            f"{path}: format_version {meta['format_version']!r}, this code reads {FORMAT_VERSION!r}")
    return meta


def _model_class(meta, path):
    module_name, _, name = str(meta["model_class"]).partition(":")
    if not module_name.startswith(_ALLOWED_PREFIX):
        raise ModelFormatError(f"{path}: model_class '{meta['model_class']}' is not a gesture_hri model")
    try:
        return getattr(importlib.import_module(module_name), name)
    except (ImportError, AttributeError):
        raise ModelFormatError(f"{path}: unknown model_class '{meta['model_class']}'") from None


def load_model(directory, expected_feature_config=None):
    """Load a model directory; returns (model, metadata).

    Fails with ModelFormatError if the files are missing or corrupt, or if the
    feature configuration the model was built with differs from the one this
    code (or ``expected_feature_config``) uses.
    """
    directory = Path(directory)
    meta = read_metadata(directory)
    path = directory / METADATA_FILE
    cls = _model_class(meta, path)
    try:
        current = _jsonable(cls(**{**getattr(cls, "legacy_params", {}), **meta["params"]}).feature_config())
    except TypeError as exc:
        raise ModelFormatError(f"{path}: parameters do not fit {cls.__name__} ({exc})") from None
    if meta["feature_config"] != current:
        raise ModelFormatError(
            f"{path}: model built with feature configuration {meta['feature_config']}, "
            f"this code computes {current}; retrain the model")
    if expected_feature_config is not None and meta["feature_config"] != _jsonable(expected_feature_config):
        raise ModelFormatError(
            f"{path}: model built with feature configuration {meta['feature_config']}, "
            f"expected {expected_feature_config}")
    try:
        model = joblib.load(directory / ESTIMATOR_FILE)
    except FileNotFoundError:
        raise ModelFormatError(f"{directory / ESTIMATOR_FILE}: estimator file is missing") from None
    except Exception as exc:  # any unpickling failure means a corrupt or foreign file
        raise ModelFormatError(f"{directory / ESTIMATOR_FILE}: corrupt estimator file ({exc!r})") from None
    if not isinstance(model, cls):
        raise ModelFormatError(f"{directory / ESTIMATOR_FILE}: holds {type(model).__name__}, "
                               f"metadata says {cls.__name__}")
    _check_classes(model, meta, path)
    return model, meta


def _check_classes(model, meta, path) -> None:
    """The metadata's classes and class names must match the estimator's classes (its output size)."""
    classes = _jsonable(np.asarray(getattr(model, "classes_", [])))
    if meta["classes"] != classes:
        raise ModelFormatError(f"{path}: metadata classes {meta['classes']} differ from the estimator's "
                               f"{classes} (in {ESTIMATOR_FILE})")
    names = meta.get("class_names", classes)
    if not isinstance(names, list) or len(names) != len(classes):
        raise ModelFormatError(f"{path}: {len(names) if isinstance(names, list) else 'no list of'} class names "
                               f"for an estimator with {len(classes)} classes")
