"""Batch manifests: a CSV (or TOML) list of key pairs, parsed into bounded, typed jobs.

This is the one place a manifest is read; everything after it trusts :class:`Job`. Problems of
the whole file (not a manifest, no ``reference``/``deformed``/``rig`` column, two rows writing
the same rig) raise :class:`ManifestError`; a problem of one row (a bad ``inbetweens``, an
unknown ``set`` name) becomes that job's :attr:`Job.error`, so the job
fails alone and the others run. See ``docs/batch.md``.
"""

from __future__ import annotations

import csv
import io
import os
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import Config, parse_setting
from ..errors import ToonrigError

#: Columns a manifest must have, and the optional ones.
REQUIRED = ("reference", "deformed", "rig")
OPTIONAL = ("name", "export", "inbetweens", "format", "easing", "size", "fps", "set",
            "corrections")
FORMATS = ("svg", "png", "gif", "lottie", "animated-svg")  # = toonrig export --format
EASINGS = ("linear", "ease-in", "ease-out", "ease-in-out")  # = interpolate.EASINGS
#: Bounds on what a manifest may hold.
MAX_MANIFEST_BYTES = 50_000_000
MAX_JOBS = 1_000_000


class ManifestError(ToonrigError):
    """The manifest as a whole cannot be used (one line, naming the file)."""


@dataclass(frozen=True)
class Job:
    """One row of a manifest: rig a key pair, optionally export its in-betweens.

    Attributes
    ----------
    index : int
        0-based position in the manifest.
    row : str
        Where it came from, for messages (``"scene.csv:4"``).
    name : str
        Display name (the ``name`` column, else the rig file's name without ``.rig.json``).
    reference : Path
    deformed : tuple of Path
        The deformed key(s): several make one rig over many keys (``toonrig rig REF K1 K2``).
    rig : Path
        The rig file to write.
    export : Path or None
        Folder for the frames (``None``: rig only).
    inbetweens : int or None
    format, easing : str
    size : int or None
        Longer side in pixels (png/gif).
    fps : float or None
        GIF frame rate.
    settings : tuple of str
        ``NAME=VALUE`` items (defaults first, the row's last), as ``toonrig rig --set`` takes.
    corrections : Path or None
        A corrections file the solve must respect (``toonrig rig --corrections``).
    error : str or None
        Why the row cannot run (the job then fails with this message without starting).
    """

    index: int
    row: str
    name: str
    reference: Path
    deformed: tuple[Path, ...]
    rig: Path
    export: Path | None = None
    inbetweens: int | None = None
    format: str = "svg"
    easing: str = "linear"
    size: int | None = None
    fps: float | None = None
    settings: tuple[str, ...] = ()
    corrections: Path | None = None
    error: str | None = None

    def config(self) -> Config:
        """The job's effective solver settings (defaults plus :attr:`settings`)."""
        changes: dict[str, Any] = {}
        for item in self.settings:
            changes.update(parse_setting(item))
        return Config(**changes)

    def rig_argv(self) -> list[str]:
        """The ``toonrig rig`` command line this job runs."""
        argv = ["rig", str(self.reference), *map(str, self.deformed), "-o", str(self.rig), "-q"]
        if self.corrections is not None:
            argv += ["--corrections", str(self.corrections)]
        for item in self.settings:
            argv += ["--set", item]
        return argv

    def export_argv(self, allow_outside: bool = False) -> list[str] | None:
        """The ``toonrig export`` command line this job runs (``None``: no export).

        ``allow_outside`` adds ``--allow-outside`` (the rig names SVGs outside its folder).
        """
        if self.export is None:
            return None
        argv = ["export", str(self.rig), "-o", str(self.export),
                "--inbetweens", str(self.inbetweens), "--format", self.format,
                "--easing", self.easing, "-q"]
        if allow_outside:
            argv.append("--allow-outside")
        if self.size is not None:
            argv += ["--size", str(self.size)]
        if self.fps is not None:
            argv += ["--fps", repr(self.fps)]
        return argv


@dataclass(frozen=True)
class Manifest:
    """A parsed manifest: its path, its jobs in order and warnings (ignored columns...)."""

    path: Path
    jobs: tuple[Job, ...]
    warnings: tuple[str, ...] = ()


def load_manifest(path: str | os.PathLike[str],
                  defaults: Mapping[str, Any] | None = None,
                  report: Path | None = None) -> Manifest:
    """Read a ``.csv`` or ``.toml`` manifest.

    Parameters
    ----------
    path : path-like
        The manifest; relative paths inside it are relative to its folder.
    defaults : mapping, optional
        Values for every job that a row (or the TOML's ``[defaults]``) does not set; ``set``
        items here come before the TOML's and the row's.
    report : Path, optional
        The report the batch will write: no job may write it.

    Raises
    ------
    ManifestError
        Unreadable, too large, not CSV/TOML, a required column missing, two jobs writing
        the same file, or a job writing an input (any job's SVGs or corrections, the
        manifest, the CSV a TOML manifest reads, the report).
    """
    path = Path(os.path.abspath(path))  # workers elsewhere need absolute paths
    text = _read_text(path)
    base = dict(defaults or {})
    protected = {} if report is None else {Path(os.path.abspath(report)): "the report"}
    if path.suffix.lower() == ".toml":
        rows, more_defaults, warnings = _toml_rows(path, text, protected)
        try:
            base = _merge_defaults(base, more_defaults)
        except _RowError as exc:
            raise ManifestError(f"{path}: [defaults]: {exc}") from None
    else:
        rows, warnings = _csv_rows(path, text)
    jobs = [_job(i, row_name, values, base, path.parent)
            for i, (row_name, values) in enumerate(rows)]
    if not jobs:
        raise ManifestError(f"{path}: the manifest lists no jobs")
    if len(jobs) > MAX_JOBS:
        raise ManifestError(f"{path}: more than {MAX_JOBS} jobs")
    _check_outputs(path, jobs, protected)
    return Manifest(path, tuple(_unique_names(jobs)), tuple(warnings))


def _read_text(path: Path) -> str:
    from ..safepaths import read_regular

    # untrusted: a regular file within the limit only (a FIFO would block, /dev/zero not end)
    raw = read_regular(path, MAX_MANIFEST_BYTES, ManifestError, "manifest")
    try:
        return raw.decode("utf-8-sig")  # Excel writes a BOM
    except UnicodeDecodeError:
        raise ManifestError(f"{path}: not a text file (UTF-8 expected)") from None


def _csv_rows(path: Path, text: str) -> tuple[list[tuple[str, dict[str, str]]], list[str]]:
    reader = csv.reader(io.StringIO(text), strict=True)
    numbered: list[tuple[int, list[str]]] = []
    try:
        for cells in reader:
            # Blank lines and lines starting with '#' are comments.
            if any(c.strip() for c in cells) and not cells[0].lstrip().startswith("#"):
                numbered.append((reader.line_num, cells))
    except csv.Error as exc:
        raise ManifestError(f"{path}: line {reader.line_num}: not CSV ({exc})") from None
    if not numbered:
        raise ManifestError(f"{path}: empty manifest (expected a header "
                            f"{','.join(REQUIRED)},...)")
    columns = [c.strip().lower() for c in numbered[0][1]]
    missing = [c for c in REQUIRED if c not in columns]
    if missing:
        raise ManifestError(f"{path}: the header lacks the column(s) {', '.join(missing)} "
                            f"(it needs {','.join(REQUIRED)}; read {','.join(columns)})")
    doubled = sorted({c for c in columns if c and columns.count(c) > 1})
    if doubled:
        raise ManifestError(f"{path}: column(s) {', '.join(doubled)} appear twice")
    warnings = [f"{path}: column {c!r} ignored (not one of "
                f"{', '.join(REQUIRED + OPTIONAL)})"
                for c in columns if c and c not in REQUIRED + OPTIONAL]
    rows = []
    for number, cells in numbered[1:]:
        values = {c: v.strip() for c, v in zip(columns, cells, strict=False) if c}
        if len(cells) > len(columns) and any(v.strip() for v in cells[len(columns):]):
            values["__error__"] = f"{len(cells)} cells but the header has {len(columns)}"
        rows.append((f"{path.name}:{number}", values))
    return rows, warnings


def _toml_rows(path: Path, text: str, sources: dict[Path, str]
               ) -> tuple[list[tuple[str, dict[str, Any]]], dict[str, Any], list[str]]:
    """The rows, defaults and warnings of a TOML manifest; the CSV it reads is added to
    ``sources`` (no job may write it)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ManifestError(f"{path}: not a TOML file ({exc})") from None
    unknown = sorted(set(data) - {"defaults", "job", "csv"})
    if unknown:
        raise ManifestError(f"{path}: unknown key(s) {', '.join(unknown)} "
                            "(expected [defaults], [[job]] and csv)")
    defaults = data.get("defaults", {})
    if not isinstance(defaults, dict):
        raise ManifestError(f"{path}: [defaults] must be a table")
    bad = sorted(set(defaults) - (set(OPTIONAL) - {"name"}))
    if bad:
        raise ManifestError(f"{path}: [defaults] cannot set {', '.join(bad)} (only "
                            f"{', '.join(k for k in OPTIONAL if k != 'name')})")
    jobs = data.get("job", [])
    if not isinstance(jobs, list) or not all(isinstance(j, dict) for j in jobs):
        raise ManifestError(f"{path}: jobs are [[job]] tables")
    rows: list[tuple[str, dict[str, Any]]] = []
    warnings: list[str] = []
    if "csv" in data:
        if not isinstance(data["csv"], str):
            raise ManifestError(f"{path}: csv must be a file name")
        csv_path = _resolve(data["csv"], path.parent)
        sources[csv_path] = "the CSV the manifest reads"
        csv_rows, warnings = _csv_rows(csv_path, _read_text(csv_path))
        # Paths in the CSV are relative to the CSV; make them absolute here.
        for name, values in csv_rows:
            for key in ("reference", "deformed", "rig", "export", "corrections"):
                if values.get(key):
                    values[key] = ";".join(str(_resolve(v, csv_path.parent))
                                           for v in str(values[key]).split(";") if v.strip())
            rows.append((name, values))
    for number, job in enumerate(jobs, 1):
        unknown_keys = sorted(set(job) - set(REQUIRED) - set(OPTIONAL))
        values = dict(job)
        if unknown_keys:
            values["__error__"] = f"unknown key(s) {', '.join(unknown_keys)}"
        rows.append((f"{path.name}:job {number}", values))
    return rows, defaults, warnings


def _merge_defaults(base: dict[str, Any], more: Mapping[str, Any]) -> dict[str, Any]:
    merged = dict(base)
    for key, value in more.items():
        if key == "set":
            merged["set"] = list(_settings(base.get("set"))) + list(_settings(value))
        else:
            merged[key] = value
    return merged


class _RowError(Exception):
    """Internal: one row's problem (becomes :attr:`Job.error`)."""


def _settings(value: Any) -> Iterable[str]:
    """``set`` as ``NAME=VALUE`` strings: from ``"a=1;b=2"``, a list, or a TOML table."""
    if value is None or value == "":
        return []
    if isinstance(value, str):
        return [item.strip() for item in value.split(";") if item.strip()]
    if isinstance(value, Mapping):
        return [f"{k}={_toml_text(v)}" for k, v in value.items()]
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return [v.strip() for v in value if v.strip()]
    raise _RowError(f"set must be NAME=VALUE;NAME=VALUE, got {value!r}")


def _toml_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return str(value)
    raise _RowError(f"set values must be numbers, booleans or strings, got {value!r}")


def _resolve(value: str, folder: Path) -> Path:
    p = Path(os.path.expanduser(value.strip()))
    return Path(os.path.normpath(p if p.is_absolute() else folder / p))


def _job(index: int, row: str, values: Mapping[str, Any], defaults: Mapping[str, Any],
         folder: Path) -> Job:
    def get(key: str) -> Any:
        value = values.get(key)
        if value is None or value == "":
            value = defaults.get(key)
        return None if value == "" else value

    rig_text = str(get("rig") or "").strip()
    rig = _resolve(rig_text, folder) if rig_text else folder / f"row{index + 1}.rig.json"
    name = str(values.get("name") or "").strip() or _stem(rig)
    ref_text = str(get("reference") or "").strip()
    reference = _resolve(ref_text, folder) if ref_text else Path()
    deformed_value = get("deformed")
    if isinstance(deformed_value, list):
        keys = [str(v) for v in deformed_value]
    else:
        keys = [v for v in str(deformed_value or "").split(";")]
    deformed = tuple(_resolve(k, folder) for k in keys if k.strip())
    job = Job(index, row, name, reference, deformed, rig)
    try:
        if values.get("__error__"):
            raise _RowError(str(values["__error__"]))
        missing = [k for k, v in (("reference", ref_text), ("deformed", deformed),
                                  ("rig", rig_text)) if not v]
        if missing:
            raise _RowError(f"no {' or '.join(missing)} given")
        export_text = str(get("export") or "").strip()
        export = _resolve(export_text, folder) if export_text else None
        inbetweens = _integer(get("inbetweens"), "inbetweens", 0)
        if export is not None and inbetweens is None:
            raise _RowError("export needs inbetweens (frames between the keys)")
        if export is None and inbetweens is not None:
            raise _RowError("inbetweens given but no export folder")
        fmt = str(get("format") or "svg").strip().lower()
        if fmt not in FORMATS:
            raise _RowError(f"format {fmt!r} is not one of {', '.join(FORMATS)}")
        easing = str(get("easing") or "linear").strip().lower()
        if easing not in EASINGS:
            raise _RowError(f"easing {easing!r} is not one of {', '.join(EASINGS)}")
        size = _integer(get("size"), "size", 1)
        fps = _number(get("fps"), "fps")
        settings = tuple(_settings(defaults.get("set"))) + tuple(
            _settings(values.get("set")) if "set" in values else ())
        corrections_text = str(get("corrections") or "").strip()
        corrections = _resolve(corrections_text, folder) if corrections_text else None
        job = Job(index, row, name, reference, deformed, rig, export, inbetweens, fmt,
                  easing, size, fps, settings, corrections)
        try:
            job.config()
        except (ValueError, TypeError) as exc:
            raise _RowError(f"set {exc}") from None
        return job
    except _RowError as exc:
        return Job(index, row, name, reference, deformed, rig, error=f"{row}: {exc}")


def _integer(value: Any, name: str, least: int) -> int | None:
    if value is None:
        return None
    try:
        number = int(str(value).strip())
    except ValueError:
        raise _RowError(f"{name} must be a whole number, got {value!r}") from None
    if number < least:
        raise _RowError(f"{name} must be at least {least}, got {number}")
    return number


def _number(value: Any, name: str) -> float | None:
    if value is None:
        return None
    try:
        number = float(str(value).strip())
    except ValueError:
        raise _RowError(f"{name} must be a number, got {value!r}") from None
    if not number > 0 or number == float("inf"):
        raise _RowError(f"{name} must be a positive number, got {value!r}")
    return number


def _stem(rig: Path) -> str:
    name = rig.name
    for suffix in (".rig.json", ".json"):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return name


def _key(path: Path, manifest: Path) -> Path:
    try:
        return path.resolve()
    except (OSError, ValueError):  # a NUL byte, a loop of links
        raise ManifestError(f"{manifest}: the path {str(path)!r} cannot be used") from None


def stamp_path(rig: Path) -> Path:
    """``NAME.batch.json`` beside ``NAME.rig.json`` (or ``NAME.json``): the batch's stamp
    (:mod:`.stamp`)."""
    return rig.with_name(_stem(rig) + ".batch.json")


def _check_outputs(path: Path, jobs: list[Job],
                   protected: Mapping[Path, str] | None = None) -> None:
    """Two jobs writing one file, or a job overwriting any job's input, the manifest (or the
    CSV it reads) or the report would race or destroy work."""
    inputs = {_key(p, path): what for p, what in {path: "the manifest",
                                                  **(protected or {})}.items()}
    for job in jobs:
        for given in (job.reference, *job.deformed, job.corrections):
            if given is not None:
                inputs.setdefault(_key(given, path), f"an input of {job.row}")
    seen: dict[Path, str] = {}
    for job in jobs:
        if job.rig in {job.reference, *job.deformed}:
            raise ManifestError(f"{path}: {job.row}: the rig {job.rig} is one of its SVGs")
        for out in (job.rig, job.export, stamp_path(job.rig)):
            if out is None:
                continue
            key = _key(out, path)
            if key in inputs:
                raise ManifestError(f"{path}: {job.row} would write {out}, which is "
                                    f"{inputs[key]}")
            if key in seen:
                if seen[key] == job.row:
                    raise ManifestError(f"{path}: {job.row} writes {out} twice (its rig and "
                                        "its export)")
                raise ManifestError(f"{path}: {seen[key]} and {job.row} both write {out}")
            seen[key] = job.row


def _unique_names(jobs: list[Job]) -> list[Job]:
    from dataclasses import replace

    counts: dict[str, int] = {}
    for job in jobs:
        counts[job.name] = counts.get(job.name, 0) + 1
    return [replace(job, name=f"{job.name}#{job.index + 1}") if counts[job.name] > 1 else job
            for job in jobs]
