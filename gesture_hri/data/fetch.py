"""Download the public UC2017 release into the user cache, checking SHA-256 per file.

Files are streamed to a temporary sibling of their own (``atomic_io.temporary_file``, never a
file of the user's; a killed download's is cleared by the next one), checked against the
manifest, and only then renamed into place, so an interrupted or corrupted download never
looks complete.
"""
from __future__ import annotations

import hashlib
import os
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from gesture_hri.atomic_io import remove_stale_siblings, temporary_file
from gesture_hri.data.locate import cache_dir
from gesture_hri.data.uc2017 import UC2017Error, file_kind, load_dynamic, load_static

URL_ENV = "GESTURE_HRI_DATA_URL"
RELEASE_REPO = "MiguelSimao/UC2017_Classification"
RELEASE_COMMIT = "190c52e723a046bed9843380de44ffa4269056c9"
# Pinned to the commit whose tree lists dataset/SG24_dataset*.h5. Not reachable from here: unverified.
DEFAULT_URL_BASE = f"https://raw.githubusercontent.com/{RELEASE_REPO}/{RELEASE_COMMIT}"
_CHUNK = 1 << 16


class FetchError(RuntimeError):
    """A download failed, or a downloaded file did not pass its checks."""


@dataclass(frozen=True)
class ManifestEntry:
    """One file of the release: where it lives under the URL base and what it must hash to."""

    name: str
    path: str
    sha256: str | None
    size: int | None
    note: str


# The SG hashes are those of the 7-subject copies this project was developed against
# (shared/data/uc2017). Whether the release's files are byte-identical is not known
# here: the release may also hold subject 8, and then fetch reports a mismatch
# (accept with allow_unverified after the structural check). No hash is known for
# the DG10 files, which the indexed repository tree does not list.
MANIFEST = {
    e.name: e
    for e in (
        ManifestEntry(
            "LICENSE.md", "LICENSE.md",
            "2a2d57db1d7a416bef1eb5b7e4335715ea45ec74d052ee0afe5c6133a12e76e0", 1081,
            "MIT licence of the data; hash of the shared copy (its text matches the repository's)",
        ),
        ManifestEntry(
            "SG24_dataset_euler.h5", "dataset/SG24_dataset_euler.h5",
            "1063b1383ec63a9c97508af377772c73021125758243992f59d7bfd731a1e977", 517328,
            "hash of the 7-subject shared copy; release file not verified",
        ),
        ManifestEntry(
            "SG24_dataset.h5", "dataset/SG24_dataset.h5",
            "8c0945d40d5e836765f9b2b1c8fe9b3be7d53f7c9685790e2f4260323585785c", 535568,
            "hash of the 7-subject shared copy; release file not verified",
        ),
        ManifestEntry(
            "DG10_dataset_euler.h5", "dataset/DG10_dataset_euler.h5", None, None,
            "no known hash; not in the indexed repository tree, URL unverified",
        ),
        ManifestEntry(
            "DG10_dataset.h5", "dataset/DG10_dataset.h5", None, None,
            "no known hash; not in the indexed repository tree, URL unverified",
        ),
    )
}
DEFAULT_FILES = ("LICENSE.md", "SG24_dataset_euler.h5", "SG24_dataset.h5")
DYNAMIC_FILES = ("DG10_dataset_euler.h5", "DG10_dataset.h5")


def sha256_of(path) -> str:
    """Hex SHA-256 of a file."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(_CHUNK), b""):
            digest.update(chunk)
    return digest.hexdigest()


def url_base(explicit: str | None = None) -> str:
    """The release URL base: explicit, else $GESTURE_HRI_DATA_URL, else the pinned GitHub raw URL."""
    return (explicit or os.environ.get(URL_ENV) or DEFAULT_URL_BASE).rstrip("/")


def _structure_check(path: Path, name: str) -> None:
    if name.endswith(".h5"):
        kind = file_kind(path)
        (load_static if kind == "static" else load_dynamic)(path)


def _download(url: str, part: Path, timeout: float) -> tuple[str, int]:
    digest, size = hashlib.sha256(), 0
    try:
        with urllib.request.urlopen(url, timeout=timeout) as response, open(part, "wb") as out:
            for chunk in iter(lambda: response.read(_CHUNK), b""):
                out.write(chunk)
                digest.update(chunk)
                size += len(chunk)
    except urllib.error.HTTPError as exc:
        raise FetchError(f"{url}: HTTP {exc.code} {exc.reason}") from exc
    except (urllib.error.URLError, OSError) as exc:
        reason = getattr(exc, "reason", exc)
        raise FetchError(
            f"{url}: cannot download ({reason}). No network? Copy the files into a directory and "
            f"pass --data DIR or set $UC2017_DIR, or point --url-base / ${URL_ENV} at a mirror."
        ) from exc
    return digest.hexdigest(), size


def fetch_file(entry: ManifestEntry, dest: Path, base: str, allow_unverified=False, force=False,
               timeout: float = 30.0) -> tuple[Path, bool]:
    """Download one manifest entry into ``dest``; returns (path, verified against the manifest)."""
    target = dest / entry.name
    if target.is_file() and not force and entry.sha256 and sha256_of(target) == entry.sha256:
        return target, True
    dest.mkdir(parents=True, exist_ok=True)
    remove_stale_siblings(target)  # what killed downloads left
    part = temporary_file(target)  # (opened "wb" by _download: mode 0666 less the umask)
    url = f"{base}/{entry.path}"
    try:
        digest, size = _download(url, part, timeout)
        verified = entry.sha256 is not None and digest == entry.sha256
        if not verified:
            if entry.sha256 is None:
                problem = f"no known SHA-256 for {entry.name} ({entry.note}); got {digest}"
            else:
                problem = (f"SHA-256 mismatch for {entry.name}: expected {entry.sha256}, got {digest} "
                           f"({size} bytes, expected {entry.size})")
            if not allow_unverified:
                raise FetchError(f"{url}: {problem}; file discarded (use --allow-unverified to accept it "
                                 f"after a structural check)")
            try:
                _structure_check(part, entry.name)
            except UC2017Error as exc:
                raise FetchError(f"{url}: {problem}, and the file is not a valid UC2017 file: {exc}") from exc
        os.replace(part, target)
        return target, verified
    finally:
        part.unlink(missing_ok=True)


def fetch(names=None, dest=None, base: str | None = None, allow_unverified=False, force=False,
          timeout: float = 30.0) -> list[tuple[Path, bool]]:
    """Download the named release files (default: licence and both SG24 files) into ``dest`` (the cache)."""
    names = list(names or DEFAULT_FILES)
    unknown = [n for n in names if n not in MANIFEST]
    if unknown:
        raise FetchError(f"unknown file(s) {', '.join(unknown)}; known: {', '.join(MANIFEST)}")
    dest = Path(dest) if dest is not None else cache_dir()
    base = url_base(base)
    return [fetch_file(MANIFEST[n], dest, base, allow_unverified, force, timeout) for n in names]
