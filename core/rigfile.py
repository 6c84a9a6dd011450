"""The rig file (``*.rig.json``, versions 1 and 2): save and load a :class:`~toonrig.core.rig.Rig`.

A rig of two keys with the default timing is written as version 1, exactly as before; a rig of
three or more keys (or with a timing of its own) as version 2, which adds ``more_keys`` (keys
2 … N-1, each with its SVG, samples, transforms and correspondence) and ``timing``. Both load.

The schema is DESIGN "Rig file"; ``docs/rig-file.md`` documents it. Besides the required keys
this writer adds ``def_labels``, ``control_weights``, ``energies`` and ``pose`` (``null`` if
none); unknown keys are ignored on load. Anything wrong with the file is a
:class:`~toonrig.core.errors.RigFileError` with a one-line message.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .atomic import atomic_write_text
from .config import DEFAULT_CONFIG, Config
from .corrections import CorrectionsError, corrections_from_dict
from .drawing import Drawing
from .errors import RigFileError, ToonrigError
from .geometry import bezier_derivative
from .keyposes import EMPTY_POSES, KeyPoses
from .pose import Pose
from .rig import Key, Rig
from .safepaths import inside, read_regular
from .sampling import Samples
from .solver.result import SolveResult
from .svg.reader import GZIP_MAGIC, gunzip
from .timeline import Timing
from .weights import control_weights as compute_control_weights

FORMAT = "toonrig.rig"
#: The newest version this toonrig reads and writes (1 is still written for a plain pair).
VERSION = 2

if TYPE_CHECKING:  # the schema (pydantic, ~0.3 s to import and build) only where rigs are read
    from .rigschema import RigDocument, SampleSet, SvgEntry

Reader = Callable[[Path, Config], Drawing]


class OutsideFolderError(RigFileError):
    """A rig file names an SVG outside its own folder (allowed only on request)."""


def sha256_bytes(data: bytes) -> str:
    """Hex SHA-256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def _svg_entry(drawing: Drawing, folder: Path, which: str) -> dict[str, str]:
    if drawing.source is None:
        raise RigFileError(f"cannot save the rig: the {which} drawing was not read from a file")
    source = Path(drawing.source).resolve()
    data = drawing.document or source.read_bytes()
    try:
        rel = os.path.relpath(source, folder.resolve())
    except ValueError:  # another drive (Windows)
        rel = str(source)
    return {"path": Path(rel).as_posix(), "sha256": sha256_bytes(data)}


def _samples_dict(samples: Samples) -> dict[str, Any]:
    return {"xy": samples.xy.tolist(), "curve": samples.curve.tolist(), "t": samples.t.tolist()}


def _parents(result: SolveResult) -> np.ndarray:
    """Parent per handle, ``-1`` for roots (all roots when the result has no tree)."""
    if result.parents is None:
        return np.full(result.n_handles, -1, dtype=np.int64)
    return result.parents


def rig_version(rig: Rig) -> int:
    """The version a rig is written as: 1 for two keys with the default timing, else 2."""
    return 1 if rig.n_keys == 2 and rig.timing.is_default else 2


def _key_dict(key: Key, folder: Path, index: int) -> dict[str, Any]:
    return _svg_entry(key.drawing, folder, f"key {index}") | {
        "samples": _samples_dict(key.samples),
        "transforms": np.asarray(key.handles).tolist(),
        "correspondence": np.asarray(key.correspondence).tolist(),
        "def_labels": np.asarray(key.labels).tolist()}


def _colours(rig: Rig) -> tuple[str, ...]:
    """Each handle's display colour (``""`` for none: not written)."""
    n = rig.n_handles
    return rig.colours if len(rig.colours) == n else ("",) * n


def rig_to_dict(rig: Rig, folder: str | os.PathLike[str]) -> dict[str, Any]:
    """The rig as the JSON object (version :func:`rig_version`), SVG paths relative to
    ``folder`` where possible."""
    folder = Path(folder)
    res = rig.result
    version = rig_version(rig)
    more: dict[str, Any] = {}
    if version >= 2:
        more = {"more_keys": [_key_dict(key, folder, k)
                              for k, key in enumerate(rig.more_keys, start=2)],
                "timing": rig.timing.to_dict()}
        if not rig.posed_keys.is_empty or rig.posed_keys.solved:
            more["posed_keys"] = {
                "poses": [{"t": float(t), "transforms": p.transforms.tolist()}
                          for t, p in rig.posed_keys.poses],
                "solved": sorted(int(k) for k in rig.posed_keys.solved)}
    return {
        "format": FORMAT,
        "version": version,
        "reference": _svg_entry(rig.reference, folder, "reference"),
        "deformed": _svg_entry(rig.deformed, folder, "deformed"),
        "params": rig.config.to_dict(),
        "samples": {"reference": _samples_dict(res.ref_samples),
                    "deformed": _samples_dict(res.def_samples)},
        "handles": [{"matrix": m.tolist(), "pivot": c.tolist(), "parent": int(parent)}
                    | ({"name": name} if name else {})
                    | ({"colour": colour} if colour else {})
                    for m, c, parent, name, colour in zip(res.handles, res.pivots,
                                                          _parents(res), rig.names,
                                                          _colours(rig), strict=True)],
        "labels": res.ref_labels.tolist(),
        "correspondence": res.correspondence.tolist(),
        "weights": rig.weights.tolist(),
        "def_labels": res.def_labels.tolist(),
        "control_weights": rig.control_weights.tolist(),
        "energies": [float(e) for e in res.energies],
        "pose": None if rig.pose is None else {"transforms": rig.pose.transforms.tolist()},
        "corrections": rig.corrections.to_dict(),
        "unsatisfied": list(res.unsatisfied),
    } | more


def save_rig(rig: Rig, path: str | os.PathLike[str]) -> Path:
    """Write ``rig`` to ``path`` atomically (version :func:`rig_version`).

    Raises
    ------
    RigFileError
        If a drawing was not read from a file.
    OutputError
        If the file cannot be written, is not a regular file, or is one of the rig's SVGs.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    text = json.dumps(rig_to_dict(rig, folder), separators=(",", ":"))
    # Never onto one of the rig's own drawings (the key frames are the user's work).
    return atomic_write_text(path, text + "\n",
                             inputs=tuple(d.source for d in rig.drawings))


def load_rig(path: str | os.PathLike[str], reader: Reader | None = None, *,
             allow_outside: bool = False) -> Rig:
    """Read a rig file and the two SVGs it names, checking everything.

    A rig file is untrusted: it is read only if it is a regular file within
    ``max_file_bytes``, validated as a whole by :mod:`toonrig.core.rigschema`, and the SVGs it
    names must lie in the rig file's folder or below (links resolved) unless
    ``allow_outside``. Those SVGs are read the same way, and a missing one, an unreadable one
    and a changed one give the same message (a rig file is no oracle for which files exist).

    Parameters
    ----------
    path : path-like
        The ``*.rig.json`` file.
    reader : callable, optional
        ``reader(svg_path, config) -> Drawing``; default: parse the bytes that were hashed.
    allow_outside : bool
        Let the rig name SVGs anywhere (``--allow-outside``; the app's own autosave).

    Raises
    ------
    RigFileError
        If the file is missing, not a regular file, too large, not JSON, truncated, breaks the
        schema (:class:`~toonrig.core.rigschema.RigSchemaError`, one line per problem), is a
        newer version, names an SVG outside its folder, or an SVG it names is missing or
        changed since the rig was made (sha256).
    SvgError
        If an SVG cannot be read.
    """
    path = Path(path)
    raw = read_regular(path, DEFAULT_CONFIG.max_file_bytes, RigFileError, "rig file")
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:  # (an int of 4,300+ digits)
        detail = f"line {exc.lineno}" if isinstance(exc, json.JSONDecodeError) else "bad text"
        raise RigFileError(f"{path}: corrupt or truncated rig file (not JSON, {detail})") from None
    return rig_from_dict(data, path, reader, allow_outside=allow_outside)


def _check_header(data: Any, path: Path) -> None:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise RigFileError(f"{path}: not a toonrig rig file (no \"format\": \"{FORMAT}\")")
    version = data.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise RigFileError(f"{path}: corrupt rig file (bad version {version!r})")
    if version > VERSION:
        raise RigFileError(f"{path}: made by a newer toonrig (rig version {version}; "
                           f"this toonrig reads version {VERSION})")


def _array(value: Any, dtype: type, shape: tuple[int, ...]) -> np.ndarray:
    """A validated (schema-checked) list as an array of ``shape``."""
    return np.asarray(value, dtype=dtype).reshape(shape)


def _samples(value: SampleSet, name: str, drawing: Drawing) -> Samples:
    n = len(value.xy)
    xy = _array(value.xy, np.float64, (n, 2))
    curve = _array(value.curve, np.int64, (n,))
    t = _array(value.t, np.float64, (n,))
    if curve.size and curve.max() >= drawing.n_curves:
        raise RigFileError(f"{name}.curve refers to curves its SVG does not have")
    d = bezier_derivative(drawing.curves[curve], t[:, None])[:, 0] if curve.size else xy * 0
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    tangent = np.where(norm > 0, d / np.where(norm > 0, norm, 1), np.array([1.0, 0.0]))
    return Samples(xy, tangent, curve, t)


def _svg_path(entry: SvgEntry, which: str, path: Path, allow_outside: bool) -> Path:
    svg = Path(entry.path)
    if not svg.is_absolute():
        svg = path.parent / svg
    if not allow_outside and not inside(svg, path.parent if str(path.parent) else Path(".")):
        raise OutsideFolderError(f"{path}: the {which} SVG {entry.path} is outside the rig "
                                 "file's folder; move the rig beside its drawings, or allow "
                                 "it with --allow-outside")
    return svg


def _open_svg(entry: SvgEntry, which: str, path: Path, reader: Reader | None, config: Config,
              allow_outside: bool) -> Drawing:
    svg = _svg_path(entry, which, path, allow_outside)
    unusable = RigFileError(f"{path}: the {which} SVG {entry.path} is missing, unreadable or "
                            "not the file the rig was made from (sha256); make the rig again")
    try:
        data = read_regular(svg, config.max_file_bytes, RigFileError)
    except RigFileError:
        raise unusable from None
    document = data
    if data[:2] == GZIP_MAGIC:  # .svgz: the hash is of the document as read (decompressed)
        with contextlib.suppress(ToonrigError):  # bad gzip: hash the raw bytes (a mismatch)
            data = gunzip(data, str(svg), config.max_file_bytes)
    if sha256_bytes(data) != entry.sha256.lower():
        raise unusable
    if reader is not None:
        return reader(svg, config)
    from .svg import parse_svg

    return parse_svg(document, svg, config)  # the very bytes that were hashed


def rig_from_dict(data: Any, path: Path, reader: Reader | None = None, *,
                  allow_outside: bool = False) -> Rig:
    """Validate a parsed rig file and rebuild the :class:`Rig` (see :func:`load_rig`)."""
    from .rigschema import SvgEntry, check_params, validate

    _check_header(data, path)
    doc = validate(data, path)
    config = check_params(doc, path)
    reference = _open_svg(doc.reference, "reference", path, reader, config, allow_outside)
    deformed = _open_svg(doc.deformed, "deformed", path, reader, config, allow_outside)
    drawings = [_open_svg(SvgEntry(path=key.path, sha256=key.sha256), f"key {k}", path,
                          reader, config, allow_outside)
                for k, key in enumerate(doc.more_keys, start=2)]
    try:
        rig = _build(doc, reference, deformed, config)
        return _with_keys(rig, doc, drawings)
    except RigFileError as exc:
        raise RigFileError(f"{path}: corrupt rig file ({exc})") from None


def _with_keys(rig: Rig, doc: RigDocument, drawings: list[Drawing]) -> Rig:
    """``rig`` with version 2's further keys and timing."""
    n, n_h = len(rig.result.ref_samples), rig.n_handles
    keys = []
    for k, (entry, drawing) in enumerate(zip(doc.more_keys, drawings, strict=True), start=2):
        samples = _samples(entry.samples, f"more_keys[{k - 2}].samples", drawing)
        m = len(samples)
        keys.append(Key(drawing, samples,
                        _array(entry.transforms, np.float64, (n_h, 2, 3)),
                        _array(entry.correspondence, np.int64, (n,)),
                        _array(entry.def_labels if entry.def_labels is not None else [0] * m,
                               np.int64, (m,))))
    timing = Timing()
    if doc.timing is not None:
        timing = Timing(tuple(doc.timing.easings), tuple(doc.timing.inbetweens),
                        doc.timing.loop)
    posed = EMPTY_POSES
    if doc.posed_keys is not None:
        posed = KeyPoses(tuple((float(p.t), Pose(_array(p.transforms, np.float64, (n_h, 2, 3))))
                               for p in doc.posed_keys.poses),
                         frozenset(int(k) for k in doc.posed_keys.solved))
    return replace(rig, more_keys=tuple(keys), timing=timing, posed_keys=posed)


def _build(doc: RigDocument, reference: Drawing, deformed: Drawing, config: Config) -> Rig:
    ref_s = _samples(doc.samples.reference, "samples.reference", reference)
    def_s = _samples(doc.samples.deformed, "samples.deformed", deformed)
    n, m, n_h = len(ref_s), len(def_s), len(doc.handles)
    matrices = _array([h.matrix for h in doc.handles], np.float64, (n_h, 2, 3))
    pivots = _array([h.pivot for h in doc.handles], np.float64, (n_h, 2))
    parents = _array([h.parent for h in doc.handles], np.int64, (n_h,))
    labels = _array(doc.labels, np.int64, (n,))
    corr = _array(doc.correspondence, np.int64, (n,))
    weights = _array(doc.weights, np.float64, (n, n_h))
    def_labels = _array(doc.def_labels if doc.def_labels is not None else [0] * m,
                        np.int64, (m,))
    try:
        corrections = corrections_from_dict(doc.corrections)
    except CorrectionsError as exc:
        raise RigFileError(f"corrections: {exc}") from None
    result = SolveResult(ref_s, def_s, matrices, pivots, labels, def_labels, corr,
                         tuple(doc.energies), {}, parents, unsatisfied=tuple(doc.unsatisfied))
    if doc.control_weights is None:
        cw = compute_control_weights(ref_s, weights, reference.curves, config)
    else:
        if len(doc.control_weights) != reference.n_curves:
            raise RigFileError(f"control_weights has {len(doc.control_weights)} curves, its "
                               f"SVG {reference.n_curves}")
        cw = _array(doc.control_weights, np.float64, (reference.n_curves, 4, n_h))
    pose = None
    if doc.pose is not None:
        pose = Pose(_array(doc.pose.transforms, np.float64, (n_h, 2, 3)))
    colours = tuple(h.colour or "" for h in doc.handles)
    return Rig(reference, deformed, config, result, weights, cw, pose, corrections=corrections,
               colours=colours if all(colours) else ())
