"""Resuming a batch: content keys of a job and the stamp written beside its rig.

A job's **rig key** is the SHA-256 of its inputs' bytes (SVGs, corrections), its effective
solver settings (every :class:`~toonrig.core.config.Config` field) and the toonrig version; its
**export key** adds the export settings. ``NAME.batch.json`` beside ``NAME.rig.json`` records
both keys, the SHA-256 of the rig and of every exported file, and the job's summary. A re-run
skips the job when the keys match and those files are still there unchanged; when only the
export settings changed it re-exports from the rig without solving again. The stamp is written
after the rig and again after the export, atomically; a job interrupted before its rig is in
has no stamp and runs again (see ``docs/batch.md``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..atomic import atomic_write_text
from .manifest import Job, stamp_path

FORMAT = "toonrig.batch"
VERSION = 1


def toonrig_version() -> str:
    """The installed toonrig's version (part of every key)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("toonrig")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes (read in blocks)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _digest(value: Any) -> str:
    text = json.dumps(value, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Keys:
    """The content keys of one job (``export`` is ``None`` for a rig-only job)."""

    rig: str
    export: str | None


def job_keys(job: Job, version: str | None = None) -> Keys:
    """Hash a job's inputs and settings.

    Raises
    ------
    OSError
        If an input cannot be read (the caller reports it as the job's error).
    """
    rig = _digest({
        "toonrig": version or toonrig_version(),
        "reference": file_sha256(job.reference),
        "deformed": [file_sha256(p) for p in job.deformed],
        "corrections": None if job.corrections is None else file_sha256(job.corrections),
        "config": job.config().to_dict(),
    })
    if job.export is None:
        return Keys(rig, None)
    export = _digest({"rig": rig, "folder": str(job.export), "inbetweens": job.inbetweens,
                      "format": job.format, "easing": job.easing, "size": job.size,
                      "fps": job.fps})
    return Keys(rig, export)


def read_stamp(rig: Path) -> dict[str, Any] | None:
    """The stamp beside ``rig``, or ``None`` if missing, unreadable or not a stamp."""
    try:
        data = json.loads(stamp_path(rig).read_text("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT \
            or data.get("version") != VERSION:
        return None
    return data


def _same_files(files: Any, folder: Path) -> bool:
    """Every file of the stamp (names relative to ``folder``) is there, unchanged."""
    if not isinstance(files, dict) or not files:
        return False
    try:
        return all(isinstance(h, str) and file_sha256(folder / name) == h
                   for name, h in files.items())
    except OSError:
        return False


@dataclass(frozen=True)
class Freshness:
    """What of a job's output is up to date (see :func:`freshness`)."""

    rig: bool
    export: bool
    #: The rig file is not the one batch last wrote (saved from the app with a pose, say).
    edited: bool
    stamp: dict[str, Any] | None


def freshness(job: Job, keys: Keys) -> Freshness:
    """Compare a job's keys with the stamp beside its rig.

    The rig is fresh when the stamp's rig key matches and the rig file exists — also when it
    was saved again since (a pose added in the app is the animator's work, not a reason to
    solve again). The export is fresh (always, for a rig-only job) when its key matches too,
    the rig is byte-for-byte the one it was exported from, and every exported file is still
    there unchanged.
    """
    stamp = read_stamp(job.rig)
    try:
        sha = file_sha256(job.rig) if job.rig.is_file() else None
    except OSError:
        sha = None
    edited = stamp is not None and sha is not None and sha != stamp.get("rig_sha256")
    if stamp is None or sha is None or stamp.get("rig_key") != keys.rig:
        return Freshness(False, False, edited, stamp)
    if keys.export is None:
        return Freshness(True, True, edited, stamp)
    export = (stamp.get("export_key") == keys.export and not edited
              and job.export is not None
              and _same_files(stamp.get("files"), job.export.parent))
    return Freshness(True, export, edited, stamp)


def _relative(path: Path, job: Job) -> str:
    assert job.export is not None
    return path.relative_to(job.export.parent).as_posix()


def write_stamp(job: Job, keys: Keys, summary: dict[str, Any],
                files: list[Path] | None) -> Path:
    """Record a job's output beside its rig, atomically.

    Written once the rig is solved with ``files=None`` (the export, if any, still to do), then
    again when the export is done: an interrupted export resumes from the rig.
    """
    done = files is not None
    data = {
        "format": FORMAT, "version": VERSION, "toonrig": toonrig_version(),
        "rig_key": keys.rig, "rig_sha256": file_sha256(job.rig),
        "export_key": keys.export if done else None,
        # Relative to the export's folder: "walk/frame_0000.svg", or "walk.json" (one file).
        "files": {_relative(p, job): file_sha256(p) for p in files or []},
        "summary": summary,
    }
    path = stamp_path(job.rig)
    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=True) + "\n")
    return path


def remove_stamp(rig: Path) -> None:
    """Forget a job's stamp (before re-running it, so a half-done job never looks done)."""
    with contextlib.suppress(FileNotFoundError):
        os.unlink(stamp_path(rig))
