"""The schema of the rig file (versions 1 and 2), validated with pydantic: every field typed and
bounded.

A rig file is untrusted input (it may come from anyone), so :func:`validate` checks the whole
object before anything is built from it: types are strict (``"3"`` and ``1.5`` are not integers,
``"abc"`` is not a number), every number is finite and within a bound, every list has a maximum
length, and the cross-field rules hold (one label, match and weight row per sample; handle
matrices rotations or mirrored rotations; weights in [0, 1] summing to 1; indices in range;
the handle parents a forest). Each problem is one line (:class:`RigSchemaError`). The bounds are
in this module (``docs/rig-file.md`` lists them); the ``params`` are further checked by
:class:`~toonrig.core.config.Config` itself.
"""

from __future__ import annotations

from dataclasses import MISSING, fields
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, model_validator

from .config import Config
from .errors import RigFileError

#: Most samples per frame, handles and curves a rig file may hold.
MAX_SAMPLES, MAX_HANDLES, MAX_CURVES = 200_000, 5_000, 100_000
#: Coordinates (and translations, pivots) beyond this are refused (as the reader's
#: ``max_coordinate``).
MAX_COORDINATE = 1e15
#: Weights and per-control-point weights must sum to 1 within this; the linear part of a
#: handle or pose matrix must be orthonormal within this (``|A^T A - I|``).
SUM_TOLERANCE, ORTHO_TOLERANCE = 1e-6, 1e-6
#: Most keys (besides the reference) a rig file may hold, and in-betweens per segment.
MAX_KEYS, MAX_SEGMENT_INBETWEENS = 1000, 100_000
#: At most this many problems are listed (then "and N more").
MAX_PROBLEMS = 12
#: Upper bounds on integer ``params`` (all must be >= 0); unlisted ones get ``PARAM_INT_MAX``.
PARAM_INT_MAX = 10_000_000
PARAM_INT_BOUNDS: dict[str, tuple[int, int]] = {
    "motion_frames": (2, 1000),
    "export_max_pieces": (1, 64),
    "sample_label_iterations": (0, 100),
    "refine_iterations": (1, 100),
    "coarse_budget": (1, MAX_SAMPLES),
    "coarse_min_per_curve": (1, 1000),
    "samples_per_curve": (1, 1000),
    "min_samples_per_curve": (1, 1000),
    "arclength_resolution": (2, 100_000),
    "iterations": (1, 1000),
    "seed": (0, 2**63 - 1),
    "max_file_bytes": (1, 2_000_000_000),
    "max_curves": (1, MAX_CURVES),
    "max_samples": (1, MAX_SAMPLES),
    "svg_max_visits": (1, 10_000_000),
    "max_nesting_depth": (1, 10_000),
    "svg_write_digits": (1, 17),
    "max_grid_cells": (1, 100_000_000),
    "partner_table_budget": (1, 1_000_000_000),
    "distance_grid": (2, 10_000),
}
#: Float ``params`` must be finite and within [0, this].
PARAM_FLOAT_MAX = 1e15
#: Float settings where a negative value means "off" (core/config.py says so beside each).
PARAM_FLOAT_SIGNED = frozenset({"child_flip_tolerance", "child_merge_tolerance",
                                "child_flip_joint", "tree_open_joint",
                                "repair_mirror_place", "repair_mirror_turn"})


class RigSchemaError(RigFileError):
    """A rig file breaks the schema; ``problems`` holds one line per problem."""

    def __init__(self, path: object, problems: list[str]) -> None:
        self.problems = [f"{path}: corrupt rig file ({p})" for p in problems[:MAX_PROBLEMS]]
        if len(problems) > MAX_PROBLEMS:
            self.problems.append(f"{path}: … and {len(problems) - MAX_PROBLEMS} more problems")
        super().__init__(self.problems[0] if len(self.problems) == 1
                         else f"{self.problems[0]} (and {len(problems) - 1} more problems)")


_STRICT = ConfigDict(extra="ignore", frozen=True)  # strictness is per scalar (tuples take lists)
Coord = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-MAX_COORDINATE,
                               le=MAX_COORDINATE)]
Unit = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=1.0)]
Linear = Annotated[float, Field(strict=True, allow_inf_nan=False,
                                ge=-1.0 - ORTHO_TOLERANCE, le=1.0 + ORTHO_TOLERANCE)]
Index = Annotated[int, Field(strict=True, ge=0, le=MAX_SAMPLES)]
OptIndex = Annotated[int, Field(strict=True, ge=-1, le=MAX_SAMPLES)]
Energy = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-1e300, le=1e300)]
Point = tuple[Coord, Coord]
Row = tuple[Linear, Linear, Coord]
Matrix = tuple[Row, Row]


def _orthonormal(matrices: list[Matrix]) -> list[int]:
    """Indices of the matrices whose linear part is not a (mirrored) rotation."""
    if not matrices:
        return []
    a = np.asarray(matrices, dtype=np.float64)[:, :, :2]
    gram = np.einsum("hji,hjk->hik", a, a)
    return [int(k) for k in np.flatnonzero(np.abs(gram - np.eye(2)).max((1, 2))
                                           > ORTHO_TOLERANCE)]


class SvgEntry(BaseModel):
    model_config = _STRICT
    path: Annotated[str, Field(strict=True, min_length=1, max_length=4096, pattern=r"^[^\x00]*$")]
    sha256: Annotated[str, Field(strict=True, pattern=r"^[0-9a-fA-F]{64}$")]


class SampleSet(BaseModel):
    model_config = _STRICT
    xy: Annotated[list[Point], Field(max_length=MAX_SAMPLES)]
    curve: Annotated[list[Index], Field(max_length=MAX_SAMPLES)]
    t: Annotated[list[Unit], Field(max_length=MAX_SAMPLES)]

    @model_validator(mode="after")
    def _same_length(self) -> SampleSet:
        if not len(self.xy) == len(self.curve) == len(self.t):
            raise ValueError(f"xy, curve and t have different lengths ({len(self.xy)}, "
                             f"{len(self.curve)}, {len(self.t)})")
        return self


class SamplePair(BaseModel):
    model_config = _STRICT
    reference: SampleSet
    deformed: SampleSet


class Handle(BaseModel):
    model_config = _STRICT
    matrix: Matrix
    pivot: Point
    parent: OptIndex = -1
    #: The app's display colour of the handle (``#rrggbb``), optional.
    colour: Annotated[str, Field(strict=True, pattern=r"^#[0-9a-fA-F]{6}$")] | None = None


class PoseEntry(BaseModel):
    model_config = _STRICT
    transforms: Annotated[list[Matrix], Field(max_length=MAX_HANDLES)]


class KeyEntry(BaseModel):
    """A key beyond the first (version 2): its SVG, samples and solved pose."""

    model_config = _STRICT
    path: Annotated[str, Field(strict=True, min_length=1, max_length=4096, pattern=r"^[^\x00]*$")]
    sha256: Annotated[str, Field(strict=True, pattern=r"^[0-9a-fA-F]{64}$")]
    samples: SampleSet
    transforms: Annotated[list[Matrix], Field(max_length=MAX_HANDLES)]
    correspondence: Annotated[list[OptIndex], Field(max_length=MAX_SAMPLES)]
    def_labels: Annotated[list[OptIndex], Field(max_length=MAX_SAMPLES)] | None = None


class PosedEntry(BaseModel):
    """One of the animator's poses over many keys: at a key time or a breakdown (version 2)."""

    model_config = _STRICT
    t: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=MAX_KEYS + 1.0)]
    transforms: Annotated[list[Matrix], Field(max_length=MAX_HANDLES)]


class PosedKeysEntry(BaseModel):
    """The animator's posed keys and breakdowns, and the keys set aside (version 2)."""

    model_config = _STRICT
    poses: Annotated[list[PosedEntry], Field(max_length=100_000)] = []
    solved: Annotated[list[Annotated[int, Field(strict=True, ge=1, le=MAX_KEYS + 1)]],
                      Field(max_length=MAX_KEYS + 1)] = []


Easing = Literal["linear", "ease-in", "ease-out", "ease-in-out"]


class TimingEntry(BaseModel):
    """Per-segment easing and in-betweens, and the loop (version 2)."""

    model_config = _STRICT
    easings: Annotated[list[Easing], Field(max_length=MAX_KEYS + 1)] = []
    inbetweens: Annotated[list[Annotated[int, Field(strict=True, ge=0,
                                                    le=MAX_SEGMENT_INBETWEENS)]],
                          Field(max_length=MAX_KEYS + 1)] = []
    loop: Annotated[bool, Field(strict=True)] = False


def _params_model() -> type[BaseModel]:
    """A strict model of :class:`Config` with a bound on every number."""
    spec: dict[str, Any] = {}
    for f in fields(Config):
        default = f.default if f.default is not MISSING else None
        if isinstance(default, bool):
            kind: Any = Annotated[bool, Field(strict=True)]
        elif isinstance(default, int) or (default is None and "max_handles" in f.name):
            lo, hi = PARAM_INT_BOUNDS.get(f.name, (0, PARAM_INT_MAX))
            kind = Annotated[int, Field(strict=True, ge=lo, le=hi)]
            if default is None or "max_handles" in f.name:  # None: no cap (older rigs' value)
                kind = kind | None
        elif isinstance(default, float) or default is None:
            low = -PARAM_FLOAT_MAX if f.name in PARAM_FLOAT_SIGNED else 0.0
            kind = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=low,
                                          le=PARAM_FLOAT_MAX)]
            if default is None:
                kind = kind | None
        else:
            kind = Annotated[str, Field(strict=True, max_length=64)]
        spec[f.name] = (kind, default)
    return create_model("Params", __config__=_STRICT, **spec)


Params: type[BaseModel] = _params_model()


class RigDocument(BaseModel):
    """The whole rig file, version 1 or 2 (unknown keys are ignored).

    Version 2 adds ``more_keys`` (keys 2 … N-1; key 1 is ``deformed`` as in version 1) and
    ``timing``.
    """

    model_config = _STRICT
    format: Literal["toonrig.rig"]
    version: Literal[1, 2]
    reference: SvgEntry
    deformed: SvgEntry
    params: Params = Field(default_factory=Params)  # type: ignore[valid-type]
    samples: SamplePair
    handles: Annotated[list[Handle], Field(max_length=MAX_HANDLES)]
    labels: Annotated[list[OptIndex], Field(max_length=MAX_SAMPLES)]
    correspondence: Annotated[list[OptIndex], Field(max_length=MAX_SAMPLES)]
    weights: Annotated[list[Annotated[list[Unit], Field(max_length=MAX_HANDLES)]],
                       Field(max_length=MAX_SAMPLES)]
    def_labels: Annotated[list[OptIndex], Field(max_length=MAX_SAMPLES)] | None = None
    control_weights: Annotated[
        list[tuple[Annotated[list[Unit], Field(max_length=MAX_HANDLES)], ...]],
        Field(max_length=MAX_CURVES)] | None = None
    energies: Annotated[list[Energy], Field(max_length=100_000)] = []
    pose: PoseEntry | None = None
    # the animator's corrections (issue 13): checked by corrections_from_dict, which bounds them
    corrections: dict[str, Any] = {}
    unsatisfied: Annotated[list[Annotated[str, Field(strict=True, max_length=1000)]],
                           Field(max_length=10_000)] = []
    more_keys: Annotated[list[KeyEntry], Field(max_length=MAX_KEYS)] = []
    timing: TimingEntry | None = None
    posed_keys: PosedKeysEntry | None = None

    @model_validator(mode="after")
    def _consistent(self) -> RigDocument:
        problems = cross_problems(self)
        if problems:
            raise ValueError(" | ".join(problems))
        return self


def cross_problems(doc: RigDocument) -> list[str]:
    """The rules that tie fields together (counts, index ranges, sums, rotations, the tree)."""
    out: list[str] = []
    n, m = len(doc.samples.reference.xy), len(doc.samples.deformed.xy)
    n_h = len(doc.handles)
    if n_h == 0:  # everything else indexes handles: say only this
        return ["handles: a rig has at least one handle"]
    for name, values, count, top in (
            ("labels", doc.labels, n, n_h), ("correspondence", doc.correspondence, n, m),
            ("def_labels", doc.def_labels, m, n_h)):
        if values is None:
            continue
        if len(values) != count:
            out.append(f"{name}: {len(values)} entries for {count} samples")
        elif values and max(values) >= top:
            out.append(f"{name}: index {max(values)} out of range (0..{top - 1})")
    if len(doc.weights) != n:
        out.append(f"weights: {len(doc.weights)} rows for {n} samples")
    w = _rows(doc.weights, n_h)
    if w is None:
        out.append(f"weights: every row needs {n_h} entries (one per handle)")
    elif w.size and np.abs(w.sum(1) - 1.0).max() > SUM_TOLERANCE:
        out.append("weights: rows must sum to 1")
    if doc.control_weights is not None:
        cw = _rows([row for curve in doc.control_weights for row in curve], n_h)
        if cw is None or any(len(curve) != 4 for curve in doc.control_weights):
            out.append(f"control_weights: each curve needs 4 rows of {n_h} entries")
        elif cw.size and np.abs(cw.sum(1) - 1.0).max() > SUM_TOLERANCE:
            out.append("control_weights: each control point's weights must sum to 1")
    bad = _orthonormal([h.matrix for h in doc.handles])
    if bad:
        out.append(f"handles[{bad[0]}].matrix: not a rotation or mirrored rotation "
                   f"({len(bad)} such)")
    parents = [h.parent for h in doc.handles]
    if any(p >= n_h for p in parents) or not _is_forest(parents):
        out.append("handles.parent: does not form a tree")
    out += _key_problems(doc, n, n_h)
    if doc.pose is not None:
        if len(doc.pose.transforms) != n_h:
            out.append(f"pose.transforms: {len(doc.pose.transforms)} for {n_h} handles")
        bad = _orthonormal(doc.pose.transforms)
        if bad:
            out.append(f"pose.transforms[{bad[0]}]: not a rotation or mirrored rotation")
    return out


def _key_problems(doc: RigDocument, n: int, n_h: int) -> list[str]:
    """The rules of ``more_keys`` and ``timing`` (version 2)."""
    out: list[str] = []
    if doc.version == 1 and (doc.more_keys or doc.timing is not None
                             or doc.posed_keys is not None):
        out.append("more_keys, timing and posed_keys need rig version 2")
    for k, key in enumerate(doc.more_keys):
        where, m = f"more_keys[{k}]", len(key.samples.xy)
        if len(key.transforms) != n_h:
            out.append(f"{where}.transforms: {len(key.transforms)} for {n_h} handles")
        bad = _orthonormal(key.transforms)
        if bad:
            out.append(f"{where}.transforms[{bad[0]}]: not a rotation or mirrored rotation")
        for name, values, count, top in (("correspondence", key.correspondence, n, m),
                                         ("def_labels", key.def_labels, m, n_h)):
            if values is None:
                continue
            if len(values) != count:
                out.append(f"{where}.{name}: {len(values)} entries for {count} samples")
            elif values and max(values) >= top:
                out.append(f"{where}.{name}: index {max(values)} out of range (0..{top - 1})")
    if doc.timing is not None:
        segments = len(doc.more_keys) + 2  # with a loop; one fewer without
        for name in ("easings", "inbetweens"):
            if len(getattr(doc.timing, name)) > segments:
                out.append(f"timing.{name}: {len(getattr(doc.timing, name))} for at most "
                           f"{segments} segments")
    if doc.posed_keys is not None:
        top = len(doc.more_keys) + 2  # t = N - 1, or N with a loop (the reference: not posed)
        times = [p.t for p in doc.posed_keys.poses]
        if times != sorted(set(times)):
            out.append("posed_keys.poses: times not sorted and distinct")
        for i, pose in enumerate(doc.posed_keys.poses):
            if pose.t >= top:
                out.append(f"posed_keys.poses[{i}].t: {pose.t} beyond the last key")
            if len(pose.transforms) != n_h:
                out.append(f"posed_keys.poses[{i}].transforms: {len(pose.transforms)} for "
                           f"{n_h} handles")
            elif _orthonormal(pose.transforms):
                out.append(f"posed_keys.poses[{i}].transforms: not rotations")
    return out


def _rows(rows: list[Any], width: int) -> np.ndarray | None:
    if any(len(r) != width for r in rows):
        return None
    return np.asarray(rows, dtype=np.float64).reshape(len(rows), width)


def _is_forest(parents: list[int]) -> bool:
    for start in range(len(parents)):
        k, steps = start, 0
        while 0 <= parents[k] < len(parents):
            k, steps = parents[k], steps + 1
            if steps > len(parents):
                return False
    return True


def _where(loc: tuple[int | str, ...]) -> str:
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        elif part not in ("function-after",) and not part.startswith("function-"):
            text += f".{part}" if text else str(part)
    return text or "file"


#: Plain words for pydantic's error types that name its internals.
_PLAIN = {"model_type": "should be an object", "dict_type": "should be an object",
          "model_attributes_type": "should be an object", "missing": "is missing",
          "list_type": "should be a list", "tuple_type": "should be a list",
          "float_type": "should be a number", "int_type": "should be an integer",
          "bool_type": "should be true or false", "string_type": "should be a string",
          "finite_number": "should be a finite number"}


def _message(error: Any) -> str:
    kind = error.get("type", "")
    if kind in _PLAIN:
        return _PLAIN[kind]
    ctx = error.get("ctx") or {}
    if kind in ("less_than_equal", "greater_than_equal"):
        bound = ctx.get("le", ctx.get("ge"))
        bound = f"{bound:g}" if isinstance(bound, float) else bound
        return f"should be {'at most' if kind == 'less_than_equal' else 'at least'} {bound}"
    if kind in ("too_long", "too_short"):
        return f"should have {'at most' if kind == 'too_long' else 'at least'} " \
               f"{ctx.get('max_length', ctx.get('min_length'))} items"
    return str(error["msg"]).removeprefix("Value error, ")


def validate(data: Any, path: object) -> RigDocument:
    """The parsed JSON ``data`` as a :class:`RigDocument`, or :class:`RigSchemaError`."""
    try:
        return RigDocument.model_validate(data)
    except ValidationError as exc:
        problems = []
        for error in exc.errors(include_url=False):
            message = _message(error)
            where = _where(tuple(error["loc"]))
            problems += [f"{where}: {m}" if where != "file" else m for m in message.split(" | ")]
        raise RigSchemaError(path, problems) from None


def check_params(doc: RigDocument, path: object) -> Config:
    """The rig's :class:`Config` (its own validation too)."""
    try:
        params: BaseModel = doc.params
        return Config(**params.model_dump())
    except (TypeError, ValueError) as exc:
        raise RigSchemaError(path, [f"params: {exc}"]) from None
