"""Export folders that always hold one whole set of frames: the old one or the new one.

A set (``frame_0000.svg`` … of one extension) is written into a hidden staging folder inside the
export folder, ``.toonrig-export-new-*``; only when every frame is there does the *switch*
move the old set's files into ``.toonrig-export-old`` and the new ones in, then delete the old
set. A failure, a cancel, ``Ctrl-C`` or a full disk while frames are written leaves the old set
untouched (and the staging folder is removed); a ``kill -9`` leaves at most a hidden staging
folder, which the next export into that folder removes. The switch itself is a few renames in
one folder, journalled by marker files, so a kill *during* it is completed by the next export
(:func:`recover`).

Exports into one folder are serialised by a lock (``.toonrig-export.lock``, ``flock``): a
second export into a folder being written is refused at once with a one-line message. A folder
the export created is removed again if the export fails or is cancelled before anything is
written. See docs/limits.md, "Outputs".
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import shutil
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from .errors import OutputError
from .safepaths import PathLike, check_replaceable

LOCK_NAME = ".toonrig-export.lock"
STAGE_PREFIX = ".toonrig-export-new-"
OLD_NAME = ".toonrig-export-old"
#: In the staging folder: every frame is written (the switch may start).
COMPLETE_MARK = ".complete"
#: In the old-set folder: every old file has been moved out (the new ones may move in).
MOVED_MARK = ".moved"

#: (folder resolved, thread) -> lock descriptor held by this thread of this process.
_held: dict[tuple[str, int], int] = {}


def set_pattern(ext: str) -> re.Pattern[str]:
    """The names of one set: ``frame_NNNN.<ext>`` (4 digits or more: padded to the count)."""
    return re.compile(rf"frame_\d{{4,}}\.{re.escape(ext)}")


@contextlib.contextmanager
def export_folder(folder: PathLike) -> Iterator[Path]:
    """Create (if needed) and lock ``folder`` for one export; undo the creation on failure.

    Raises
    ------
    OutputError
        The folder cannot be created or is a file, or another export holds its lock.
    """
    folder = Path(folder)
    created = _make_folders(folder)
    try:
        with _locked(folder):
            try:
                yield folder
            except BaseException:  # still locked: what is in a new folder is this export's
                if created:
                    _clear(folder, keep=folder / LOCK_NAME)
                raise
    finally:  # unlocked: only empty ones go (a refused export's new folder is the holder's)
        _remove_empty(created)


def _make_folders(folder: Path) -> list[Path]:
    """``mkdir -p`` returning the folders it created, deepest last."""
    missing = []
    probe = folder
    while not probe.exists() and not probe.is_symlink() and probe != probe.parent:
        missing.append(probe)
        probe = probe.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{folder}: is a file, not a folder") from None
    except OSError as exc:
        raise OutputError(f"{folder}: cannot create the folder ({exc.strerror or exc})") from None
    if not folder.is_dir():
        raise OutputError(f"{folder}: is a file, not a folder")
    return missing[::-1]


def _clear(folder: Path, keep: Path) -> None:
    """Delete what is in ``folder`` (a folder this export created and still holds the lock
    ``keep`` of), except ``keep``."""
    with contextlib.suppress(OSError):
        for child in folder.iterdir():
            if child == keep:
                continue
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child, ignore_errors=True)
            else:
                child.unlink()


def _remove_empty(created: list[Path]) -> None:
    """Remove the folders this export created that are empty (deepest first)."""
    for path in reversed(created):
        with contextlib.suppress(OSError):
            path.rmdir()


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    key = (str(folder.resolve()), threading.get_ident())
    if key in _held:  # this process already holds it (export_folder around write_frames)
        yield
        return
    lock = folder / LOCK_NAME
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as exc:
            raise OutputError(f"{folder}: cannot write ({exc.strerror or exc})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise OutputError(f"{folder}: another toonrig export is writing into this folder; "
                              "wait for it to finish") from None
        try:  # the file may have been removed by the holder we waited for: lock the new one
            same = os.path.samestat(os.fstat(fd), os.stat(lock))
        except OSError:
            same = False
        if same:
            break
        os.close(fd)
    _held[key] = fd
    try:
        yield
    finally:
        del _held[key]
        with contextlib.suppress(OSError):
            lock.unlink()
        os.close(fd)


def _is_frame(entry: os.DirEntry[str], pattern: re.Pattern[str]) -> bool:
    return pattern.fullmatch(entry.name) is not None


def _old_files(folder: Path, pattern: re.Pattern[str]) -> list[Path]:
    with os.scandir(folder) as entries:
        return sorted(folder / e.name for e in entries if _is_frame(e, pattern))


def check_set(folder: Path, ext: str, names: Iterable[str] = (),
              inputs: Iterable[PathLike | None] = ()) -> None:
    """Refuse an export whose switch would replace or delete a non-file or an input.

    Every ``frame_NNNN.<ext>`` in ``folder`` and every file of ``names`` is checked by
    :func:`~toonrig.core.safepaths.check_replaceable`.
    """
    inputs = tuple(inputs)
    targets = set(_old_files(folder, set_pattern(ext))) | {folder / n for n in names}
    for path in sorted(targets):
        check_replaceable(path, inputs)


def recover(folder: Path) -> None:
    """Finish or undo what an export killed in ``folder`` left (call with the lock held)."""
    old = folder / OLD_NAME
    stages = sorted(p for p in folder.glob(STAGE_PREFIX + "*") if p.is_dir())
    for stage in stages:
        if (stage / COMPLETE_MARK).exists():
            _switch(folder, stage, None)  # killed during a switch: complete it
        else:
            shutil.rmtree(stage, ignore_errors=True)  # killed while writing: drop it
    if old.is_dir():
        shutil.rmtree(old, ignore_errors=True)


def _fsync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _switch(folder: Path, stage: Path, pattern: re.Pattern[str] | None) -> None:
    """Move the old set out and the staged one in (journalled, so it can be resumed)."""
    old = folder / OLD_NAME
    names = sorted(p.name for p in stage.iterdir() if p.name != COMPLETE_MARK)
    if not (old / MOVED_MARK).exists():
        old.mkdir(exist_ok=True)
        ext = next((n.rsplit(".", 1)[-1] for n in names if "." in n), "")
        pattern = pattern or set_pattern(ext)
        outgoing = set(_old_files(folder, pattern)) | {folder / n for n in names}
        for path in sorted(outgoing):
            with contextlib.suppress(FileNotFoundError):
                os.rename(path, old / path.name)
        (old / MOVED_MARK).touch()
        _fsync_folder(folder)
    for name in names:
        with contextlib.suppress(FileNotFoundError):
            os.rename(stage / name, folder / name)
    _fsync_folder(folder)
    shutil.rmtree(stage, ignore_errors=True)
    shutil.rmtree(old, ignore_errors=True)


class FrameSet:
    """The staging side of one set; see :func:`frame_set`."""

    def __init__(self, folder: Path, stage: Path) -> None:
        self.folder, self.stage = folder, stage
        self.names: list[str] = []
        self.abandoned = False

    def write(self, name: str, data: bytes) -> Path:
        """Stage ``data`` as ``name``; returns the path it will have after the switch."""
        path = self.stage / name
        try:
            with open(path, "xb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
        except OSError as exc:
            raise OutputError(f"{self.folder / name}: cannot write ({exc.strerror or exc}); "
                              "the folder keeps its previous frames") from None
        self.names.append(name)
        return self.folder / name

    def abandon(self) -> None:
        """Drop the staged frames at the end (a cancel): the folder keeps its old set."""
        self.abandoned = True


@contextlib.contextmanager
def frame_set(folder: PathLike, ext: str,
              inputs: Iterable[PathLike | None] = ()) -> Iterator[FrameSet]:
    """Write a whole set of ``frame_NNNN.<ext>`` into ``folder``, or nothing.

    On a normal exit the staged files replace every ``frame_NNNN.<ext>`` in the folder (the
    old set, whatever its length); on an exception or :meth:`FrameSet.abandon` the old set is
    left as it was.

    Raises
    ------
    OutputError
        The folder cannot be created or locked, or the switch would replace a link, device,
        folder or one of ``inputs``.
    """
    inputs = tuple(inputs)
    with export_folder(folder) as root:
        recover(root)
        check_set(root, ext, inputs=inputs)
        try:
            stage = Path(tempfile.mkdtemp(prefix=STAGE_PREFIX, dir=root))
        except OSError as exc:
            raise OutputError(f"{root}: cannot write ({exc.strerror or exc})") from None
        out = FrameSet(root, stage)
        try:
            yield out
            if out.abandoned or not out.names:
                raise _Abandon
            check_set(root, ext, out.names, inputs)
            (stage / COMPLETE_MARK).touch()
        except _Abandon:
            shutil.rmtree(stage, ignore_errors=True)
        except BaseException:
            shutil.rmtree(stage, ignore_errors=True)
            raise
        else:
            try:  # from here on the new set is whole: finish the switch, never drop it
                _switch(root, stage, set_pattern(ext))
            except OSError as exc:
                raise OutputError(f"{root}: the switch to the new frames stopped "
                                  f"({exc.strerror or exc}); the next export into this folder "
                                  "completes it") from None


class _Abandon(Exception):
    pass
