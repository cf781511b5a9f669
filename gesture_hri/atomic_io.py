"""Outputs written atomically: into a temporary sibling, renamed into place when complete.

A crash, Ctrl-C or kill while writing leaves the old output (or nothing) and at
most a hidden ``.NAME.tmp-PID-*`` sibling, removed by the next write of the same
output once process PID is gone (`remove_stale_siblings`); two writers of the same output never mix:
each writes its own sibling and the last rename wins whole. An existing output is
only replaced when ``is_ours`` recognises it as something this tool wrote.
"""
import contextlib
import errno
import os
import re
import secrets
import shutil
from pathlib import Path
from typing import Callable, Iterator

from gesture_hri.processes import process_alive

_RENAME_ATTEMPTS = 20


class OutputInTheWay(RuntimeError):
    """The output path holds something this tool did not write (or overwriting was not asked for)."""


def listing(path: Path, limit: int = 8) -> str:
    """The first entries of directory ``path`` (or the file itself), for error messages."""
    path = Path(path)
    if not path.is_dir():
        return f"a {'file' if path.is_file() else 'non-directory'}"
    names = sorted(p.name + ("/" if p.is_dir() else "") for p in path.iterdir())
    more = f", ... ({len(names)} entries)" if len(names) > limit else ""
    return "holds " + (", ".join(names[:limit]) + more if names else "nothing")


def check_replaceable(path, is_ours: Callable[[Path], bool], overwrite: bool, what: str,
                      is_file: bool = False) -> None:
    """Raise :class:`OutputInTheWay` unless ``path`` is absent, or ``overwrite`` and ``is_ours(path)`` (a
    directory, or with ``is_file`` a regular file)."""
    path = Path(path)
    if not (path.exists() or path.is_symlink()):
        return
    if not overwrite:
        raise OutputInTheWay(f"{path}: exists already (choose overwrite to replace it)")
    if path.is_symlink() or not (path.is_file() if is_file else path.is_dir()) or not is_ours(path):
        raise OutputInTheWay(f"{path}: exists and is not a {what} written by gesture_hri ({listing(path)}); "
                             f"not replacing it: remove it or choose another path")


def remove_stale_siblings(path) -> list:
    """Remove the temporary siblings of ``path`` left by writers that were killed (their PID is gone).

    Only names this module makes (``.NAME.tmp-PID-HEX``) are touched; a backup of the old
    output (``.NAME.old-*``) is never removed. Returns the removed paths.
    """
    path = Path(path)
    pattern = re.compile(rf"\.{re.escape(path.name)}\.tmp-(\d+)-[0-9a-f]{{8}}")
    removed = []
    if not path.parent.is_dir():
        return removed
    for entry in path.parent.iterdir():
        m = pattern.fullmatch(entry.name)
        if m is None or int(m.group(1)) == os.getpid() or process_alive(int(m.group(1))):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                entry.unlink()
        removed.append(entry)
    return removed


def temporary_sibling(path, kind: str) -> Path:
    """A new, empty, uniquely named hidden directory next to ``path`` (same file system)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        candidate = path.parent / f".{path.name}.{kind}-{os.getpid()}-{secrets.token_hex(4)}"
        try:
            candidate.mkdir()  # mode 0777 less the umask, like any new directory
            return candidate
        except FileExistsError:
            continue


@contextlib.contextmanager
def atomic_output_dir(path, *, is_ours: Callable[[Path], bool], overwrite: bool = False,
                      what: str = "directory") -> Iterator[Path]:
    """Yield where to create the new output (a not yet existing path named like ``path``, inside a
    hidden temporary sibling); once the block ends without error it is renamed to ``path``.

    An existing ``path`` is refused (before and again at the end) unless
    ``overwrite`` and ``is_ours(path)``; it is kept until the new output is
    complete, then replaced whole (:func:`replace_dir`). On any error (also
    KeyboardInterrupt) the new output is removed and ``path`` stays as it was.
    """
    path = Path(path)
    check_replaceable(path, is_ours, overwrite, what)
    remove_stale_siblings(path)
    stage = temporary_sibling(path, "tmp")
    try:
        yield stage / path.name
        if not (stage / path.name).is_dir():
            raise FileNotFoundError(f"{stage / path.name}: the new {what} was not created")
        replace_dir(stage / path.name, path, is_ours=is_ours, overwrite=overwrite, what=what)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def replace_dir(new, path, *, is_ours: Callable[[Path], bool], overwrite: bool, what: str) -> None:
    """Rename directory ``new`` to ``path``; an existing ``path`` (checked with ``is_ours``) is replaced whole.

    Another writer may rename its own output into ``path`` at the same moment:
    the rename onto a non-empty directory fails, and the replacement is retried,
    so ``path`` always holds one writer's complete output.
    """
    new, path = Path(new), Path(path)
    for _ in range(_RENAME_ATTEMPTS):
        backup = None
        if path.exists() or path.is_symlink():
            check_replaceable(path, is_ours, overwrite, what)
            backup = temporary_sibling(path, "old")
            try:
                os.rename(path, backup / "old")
            except FileNotFoundError:  # another writer moved it away first
                backup.rmdir()
                backup = None
        try:
            os.rename(new, path)
        except OSError as exc:
            if exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
                # another writer's output arrived in between: replace that one (the last rename wins)
                if backup is not None:
                    shutil.rmtree(backup, ignore_errors=True)
                continue
            if backup is not None:  # put the old output back
                os.rename(backup / "old", path)
                backup.rmdir()
            raise
        if backup is not None:
            shutil.rmtree(backup, ignore_errors=True)
        return
    raise OutputInTheWay(f"{path}: kept being replaced by another writer; gave up after {_RENAME_ATTEMPTS} tries")


def temporary_file(path) -> Path:
    """A new, uniquely named hidden file name next to ``path`` (``.NAME.tmp-PID-HEX``: what
    :func:`remove_stale_siblings` clears once its writer is gone)."""
    path = Path(path)
    return path.parent / f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"


def write_bytes_atomic(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary sibling file and a rename (never half-written)."""
    path = Path(path)
    tmp = temporary_file(path)
    try:
        with open(tmp, "xb") as f:  # mode 0666 less the umask, like any new file
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def write_text_atomic(path, text: str) -> Path:
    """:func:`write_bytes_atomic` of ``text`` in UTF-8."""
    return write_bytes_atomic(path, text.encode())
