"""Where the UC2017 files are: an explicit directory, $UC2017_DIR, the shared folder, or the user cache.

``GESTURE_HRI_DATA_SEARCH=off`` turns the search of the shared folders and the user
cache off (only an explicit directory or $UC2017_DIR is used): the way to run
everything as on a machine without the UC2017 files.
"""
from __future__ import annotations

import os
from pathlib import Path

ENV_VAR = "UC2017_DIR"
SEARCH_ENV_VAR = "GESTURE_HRI_DATA_SEARCH"
STATIC_EULER_FILE = "SG24_dataset_euler.h5"
STATIC_QUATERNION_FILE = "SG24_dataset.h5"
DYNAMIC_FILES = ("DG10_dataset_euler.h5", "DG10_dataset.h5")

REPO_ROOT = Path(__file__).resolve().parents[2]


class DataNotFoundError(FileNotFoundError):
    """No UC2017 data directory (or file) where one was looked for."""


def cache_dir() -> Path:
    """The user cache directory for downloaded UC2017 files ($XDG_CACHE_HOME or ~/.cache)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "gesture_hri" / "uc2017"


def _holds_data(directory: Path) -> bool:
    names = (STATIC_EULER_FILE, STATIC_QUATERNION_FILE) + DYNAMIC_FILES
    return directory.is_dir() and any((directory / name).is_file() for name in names)


def search_enabled() -> bool:
    """False when $GESTURE_HRI_DATA_SEARCH is ``off``: no search beyond --data and $UC2017_DIR.

    Any value but ``on``, ``off`` or empty is a DataNotFoundError (the commands print it as one line).
    """
    value = os.environ.get(SEARCH_ENV_VAR, "").strip().lower() or "on"
    if value not in ("on", "off"):
        raise DataNotFoundError(f"${SEARCH_ENV_VAR} must be 'on' or 'off', not {os.environ[SEARCH_ENV_VAR]!r}")
    return value == "on"


def candidate_dirs(explicit: str | Path | None = None) -> list[tuple[str, Path]]:
    """Every (origin, directory) find_data_dir tries, in order."""
    candidates = []
    if explicit is not None:
        candidates.append(("--data", Path(explicit).expanduser()))
    if os.environ.get(ENV_VAR):
        candidates.append((f"${ENV_VAR}", Path(os.environ[ENV_VAR]).expanduser()))
    if not search_enabled():
        return candidates
    candidates.append(("repository shared/", REPO_ROOT / "shared" / "data" / "uc2017"))
    candidates.append(("repository's parent shared/", REPO_ROOT.parent / "shared" / "data" / "uc2017"))
    candidates.append(("user cache", cache_dir()))
    return candidates


def find_data_dir(explicit: str | Path | None = None) -> Path:
    """The first directory holding UC2017 files: explicit, $UC2017_DIR, shared/data/uc2017, user cache.

    An explicit directory or $UC2017_DIR that holds no UC2017 file is an error, not skipped.
    """
    tried = []
    for origin, directory in candidate_dirs(explicit):
        if _holds_data(directory):
            return directory
        tried.append(f"  {origin}: {directory}")
        if origin in ("--data", f"${ENV_VAR}"):
            raise DataNotFoundError(
                f"{directory} (from {origin}) holds no UC2017 file "
                f"({STATIC_EULER_FILE}, {STATIC_QUATERNION_FILE} or {DYNAMIC_FILES[0]})"
            )
    if not search_enabled():
        tried.append(f"  (shared folders and user cache not searched: ${SEARCH_ENV_VAR}=off)")
    raise DataNotFoundError(
        "no UC2017 data directory found; tried:\n" + "\n".join(tried)
        + "\nrun `gesture-hri data fetch` or pass --data DIR / set $UC2017_DIR"
    )


def static_file(data_dir, euler: bool = True) -> Path:
    """The SG24 file in ``data_dir``: the euler file, or with ``euler=False`` the quaternion file."""
    path = Path(data_dir) / (STATIC_EULER_FILE if euler else STATIC_QUATERNION_FILE)
    if not path.is_file():
        raise DataNotFoundError(f"{path}: no such file")
    return path


def dynamic_file(data_dir) -> Path | None:
    """The DG10 file in ``data_dir`` (euler file preferred), or None if the directory has none."""
    for name in DYNAMIC_FILES:
        path = Path(data_dir) / name
        if path.is_file():
            return path
    return None
