"""Atomic file writing: a temporary file in the target folder, then ``os.replace``."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import OutputError


def _check_target(target: Path) -> Path:
    """The folder of ``target`` if it exists and ``target`` is not a folder."""
    folder = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise OutputError(f"{target}: is a folder, not a file")
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{target}: {folder} is a file, not a folder")
    if not folder.is_dir():
        raise OutputError(f"{target}: folder {folder} does not exist")
    return folder


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one.

    Parameters
    ----------
    path : path-like
        Destination file. Its folder must exist.
    data : bytes
        The complete new content.

    Returns
    -------
    Path
        The destination path.

    Raises
    ------
    OutputError
        If the folder does not exist or cannot be written; no partial file is left behind.
    """
    target = Path(path)
    folder = _check_target(target)
    fd = -1
    tmp = ""
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
        with os.fdopen(fd, "wb") as handle:
            fd = -1
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
        tmp = ""
    except OSError as exc:
        raise OutputError(f"{target}: cannot write ({exc.strerror or exc})") from None
    finally:
        if fd >= 0:
            os.close(fd)
        if tmp and os.path.exists(tmp):
            os.unlink(tmp)
    return target


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Check, before any long work, that :func:`atomic_write_bytes` could write ``path``.

    Creates and removes a temporary file in the target folder, so a read-only or virtual
    file system (``/proc``) is caught too; nothing is left behind.

    Raises
    ------
    OutputError
        ``path`` is a folder, its folder is missing or is a file, or it cannot be written.
    """
    target = Path(path)
    folder = _check_target(target)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OutputError(f"{target}: cannot write ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(tmp)
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` atomically; see :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))
