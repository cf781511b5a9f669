"""Where the gesture data for composing and training come from: UC2017 when found, else SYNTHETIC.

One rule for every caller (compose, train, the demo scripts): the UC2017 static
file found by :func:`gesture_hri.data.locate.find_data_dir` when there is one;
otherwise, when allowed, the SYNTHETIC static set of
:mod:`gesture_hri.data.synthetic_static`, announced as such. A directory given
explicitly (``--data DIR``, ``$UC2017_DIR``) that holds no SG24 file stays an error.
"""
from __future__ import annotations

import logging
import os
from pathlib import Path

from gesture_hri.data.locate import (
    ENV_VAR, SEARCH_ENV_VAR, STATIC_EULER_FILE, DataNotFoundError, candidate_dirs, find_data_dir, static_file,
)
from gesture_hri.data.synthetic_static import generate_static
from gesture_hri.data.uc2017 import StaticSet, load_static

REAL_MODELS_DIR = "models"
SYNTHETIC_MODELS_DIR = "models-synthetic"
"""Default models directories: models trained on SYNTHETIC static data never land in models/."""

_logger = logging.getLogger(__name__)


def locate_data_dir(data_dir=None) -> Path | None:
    """The UC2017 data directory, or None when none is found and none was asked for.

    ``data_dir`` or ``$UC2017_DIR`` without UC2017 files raises DataNotFoundError.
    """
    try:
        return find_data_dir(data_dir)
    except DataNotFoundError:
        if data_dir is not None or os.environ.get(ENV_VAR):
            raise
        return None


def real_static_file(data_dir=None) -> Path | None:
    """The UC2017 SG24 euler file, or None when there is none and none was asked for (see locate_data_dir)."""
    directory = locate_data_dir(data_dir)
    if directory is None:
        return None
    try:
        return static_file(directory)
    except DataNotFoundError:
        if data_dir is not None or os.environ.get(ENV_VAR):
            raise DataNotFoundError(f"{directory} holds no {STATIC_EULER_FILE} (the UC2017 static gestures)") from None
        return None


def _tried() -> str:
    return ", ".join(str(directory) for _, directory in candidate_dirs()) or f"none: ${SEARCH_ENV_VAR}=off"


def static_data(data_dir=None, allow_synthetic: bool = True, seed: int = 0, log=None) -> StaticSet:
    """The UC2017 static set if found, else (``allow_synthetic``) the SYNTHETIC one, saying so on ``log``.

    ``log`` is a callable taking one message (default: a warning on this module's
    logger, which Python prints on stderr when logging is not configured).
    """
    path = real_static_file(data_dir)
    if path is not None:
        return load_static(path)
    if not allow_synthetic:
        raise DataNotFoundError(
            f"UC2017 static files not found (tried: {_tried()}); "
            f"run `gesture-hri data fetch` or pass --data DIR / set ${ENV_VAR}"
        )
    (log or _logger.warning)(
        f"UC2017 static files not found (tried: {_tried()}): using SYNTHETIC static gestures "
        f"(gesture_hri.data.synthetic_static, seed {seed}); get the real ones with `gesture-hri data fetch`"
    )
    return generate_static(seed=seed)


def default_models_dir(data_dir=None) -> str:
    """models/ when the UC2017 static file is found, else models-synthetic/ (models trained on SYNTHETIC data)."""
    return REAL_MODELS_DIR if real_static_file(data_dir) is not None else SYNTHETIC_MODELS_DIR
