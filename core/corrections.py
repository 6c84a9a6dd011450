"""Corrections: what the animator says the solver got wrong, as a small frozen model.

Kinds (issue 13, ``docs/rig-file.md`` "Corrections"):

* **pin** — this reference point corresponds to that deformed point (each in its own SVG's
  root user space);
* **together** — these reference curves move as one handle; **apart** — these curves are in
  different handles;
* **lock** — keep a handle's transform (the handle holding these curves) on the next solve;
* **parent** — the handle holding curve A hangs from the handle holding curve B;
* **name** — a part name for the handle holding a curve.

Handles change number between solves, curves do not: every kind that names a handle names it
by a curve it holds. A curve is named by its element's ``id`` and segment index (``"arm:2"``),
by its element's ``id`` alone (all its segments), or by the rig file's curve index (``7`` or
``"#7"``). The stand-alone JSON file and the rig file's ``"corrections"`` key hold the same
object (:meth:`Corrections.to_dict`); :func:`corrections_from_dict` parses it as untrusted input.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .drawing import Drawing
from .errors import ToonrigError

VERSION = 1
#: Bounds on an untrusted corrections object (far above any hand-made set of hints).
MAX_ITEMS = 10_000
MAX_GROUP = 10_000
MAX_NAME = 200
MAX_FILE_BYTES = 5_000_000
#: Largest coordinate or matrix entry (the SVG reader's ``max_coordinate``): beyond it the
#: solver's k-d trees and transforms overflow.
MAX_NUMBER = 1e15

#: A curve: rig-file index, or ``"ID:SEG"`` / ``"ID"`` / ``"#INDEX"``.
CurveRef = int | str


class CorrectionsError(ToonrigError):
    """A corrections file or object is malformed, or names curves a drawing does not have."""


#: Highest key a pin may name (far above any hand-made set of keys).
MAX_KEY = 10_000


@dataclass(frozen=True)
class Pin:
    """A reference point and the point it must match on key ``key`` (root user space each).

    ``key`` is 1 (the deformed key) unless the rig has more keys (issue 14): a pin on key
    ``k`` constrains the pairwise solve of the reference with key ``k``.
    """

    ref: tuple[float, float]
    deformed: tuple[float, float]
    key: int = 1


@dataclass(frozen=True)
class Lock:
    """Keep the transform of the handle holding ``curves``.

    ``matrix`` is ``((a, b, tx), (c, d, ty))`` reference -> deformed in root user space, or
    ``None``: the transform that handle has in the rig being re-solved (``--from RIG``).
    """

    curves: tuple[CurveRef, ...]
    matrix: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None


@dataclass(frozen=True)
class Corrections:
    """Every correction of one rig; empty by default. Immutable: edits return a copy."""

    pins: tuple[Pin, ...] = ()
    together: tuple[tuple[CurveRef, ...], ...] = ()
    apart: tuple[tuple[CurveRef, ...], ...] = ()
    lock: tuple[Lock, ...] = ()
    #: ``(child curve, parent curve)`` pairs.
    parent: tuple[tuple[CurveRef, CurveRef], ...] = ()
    #: ``(curve, name)`` pairs.
    names: tuple[tuple[CurveRef, str], ...] = field(default=())

    @property
    def is_empty(self) -> bool:
        """No correction of any kind."""
        return not (self.pins or self.together or self.apart or self.lock or self.parent
                    or self.names)

    @property
    def count(self) -> int:
        """Number of corrections of all kinds."""
        return (len(self.pins) + len(self.together) + len(self.apart) + len(self.lock)
                + len(self.parent) + len(self.names))

    def to_dict(self) -> dict[str, Any]:
        """The JSON object (``docs/rig-file.md``): only non-empty kinds besides ``version``."""
        out: dict[str, Any] = {"version": VERSION}
        if self.pins:
            # key 1's pins as before ([xr, yr, xd, yd]); another key's with its index last
            out["pins"] = [[*p.ref, *p.deformed] + ([] if p.key == 1 else [p.key])
                           for p in self.pins]
        if self.together:
            out["together"] = [list(g) for g in self.together]
        if self.apart:
            out["apart"] = [list(g) for g in self.apart]
        if self.lock:
            out["lock"] = [{"curves": list(k.curves)} | (
                {} if k.matrix is None else {"matrix": [list(r) for r in k.matrix]})
                for k in self.lock]
        if self.parent:
            out["parent"] = {str(c): p for c, p in self.parent}
        if self.names:
            out["names"] = {str(c): n for c, n in self.names}
        return out

    def for_key(self, key: int) -> Corrections:
        """The corrections the pairwise solve of the reference with key ``key`` takes: its
        own pins (as that pair's pins), every curve correction, and the locks (which name
        key 1's transforms) only for key 1."""
        pins = tuple(replace(p, key=1) for p in self.pins if p.key == key)
        return replace(self, pins=pins, lock=self.lock if key == 1 else ())

    def pin_keys(self) -> tuple[int, ...]:
        """The keys the pins name, sorted."""
        return tuple(sorted({p.key for p in self.pins}))

    # --- edits (each returns a new object) ---------------------------------------------------
    def with_pin(self, pin: Pin, index: int | None = None) -> Corrections:
        """Add ``pin`` (at the end), or replace the pin at ``index``."""
        pins = list(self.pins)
        if index is None:
            pins.append(pin)
        else:
            pins[index] = pin
        return replace(self, pins=tuple(pins))

    def without_pin(self, index: int) -> Corrections:
        """Remove the pin at ``index``."""
        return replace(self, pins=self.pins[:index] + self.pins[index + 1:])

    def with_parent(self, child: CurveRef, parent: CurveRef) -> Corrections:
        """The handle of ``child`` hangs from the handle of ``parent`` (replaces an earlier
        parent correction of the same child curve)."""
        rest = tuple(pc for pc in self.parent if pc[0] != child)
        return replace(self, parent=rest + ((child, parent),))

    def with_name(self, curve: CurveRef, name: str) -> Corrections:
        """Name the handle of ``curve`` (an empty name removes the name)."""
        rest = tuple(cn for cn in self.names if cn[0] != curve)
        return replace(self, names=rest + (((curve, name),) if name else ()))


EMPTY = Corrections()


# --- parsing (untrusted) ----------------------------------------------------------------------
def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CorrectionsError(f"{where} is not a finite number")
    try:
        number = float(value)
    except OverflowError:  # an integer of hundreds of digits
        number = math.inf
    if not math.isfinite(number) or abs(number) > MAX_NUMBER:
        raise CorrectionsError(f"{where} is not a finite number within ±{MAX_NUMBER:g}")
    return number


def _curve(value: Any, where: str) -> CurveRef:
    if isinstance(value, bool):
        raise CorrectionsError(f"{where} is not a curve (an index, \"ID:SEG\" or \"ID\")")
    if isinstance(value, int):
        if value < 0:
            raise CorrectionsError(f"{where} is a negative curve index")
        return value
    if isinstance(value, str) and 0 < len(value) <= MAX_NAME:
        return value
    raise CorrectionsError(f"{where} is not a curve (an index, \"ID:SEG\" or \"ID\")")


def _list(value: Any, where: str, limit: int) -> list[Any]:
    if not isinstance(value, list):
        raise CorrectionsError(f"{where} is not a list")
    if len(value) > limit:
        raise CorrectionsError(f"{where} has {len(value)} entries (at most {limit})")
    return value


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise CorrectionsError(f"{where} is not an object")
    if len(value) > MAX_ITEMS:
        raise CorrectionsError(f"{where} has {len(value)} entries (at most {MAX_ITEMS})")
    return value


def _key_curve(key: str) -> CurveRef:
    """A dict key naming a curve (keys are strings: ``"#7"`` or ``"7"`` is index 7)."""
    if not 0 < len(key) <= MAX_NAME:
        raise CorrectionsError(f"key {key[:20]!r}… is not a curve name")
    return key


def _groups(data: dict[str, Any], key: str, least: int) -> tuple[tuple[CurveRef, ...], ...]:
    out = []
    for k, group in enumerate(_list(data.get(key, []), key, MAX_ITEMS)):
        where = f"{key}[{k}]"
        items = _list(group, where, MAX_GROUP)
        if len(items) < least:
            raise CorrectionsError(f"{where} needs at least {least} curves")
        out.append(tuple(_curve(c, f"{where}[{i}]") for i, c in enumerate(items)))
    return tuple(out)


def corrections_from_dict(data: Any) -> Corrections:
    """Parse and bound a corrections object (the stand-alone file or the rig file's key).

    Raises
    ------
    CorrectionsError
        One line naming the first problem (``pins[3] is not [xr, yr, xd, yd]``...).
    """
    if not isinstance(data, dict):
        raise CorrectionsError("not a JSON object")
    version = data.get("version", VERSION)
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise CorrectionsError(f"bad version {version!r}")
    if version > VERSION:
        raise CorrectionsError(f"made by a newer toonrig (corrections version {version}; "
                               f"this toonrig reads version {VERSION})")
    pins = []
    for k, row in enumerate(_list(data.get("pins", []), "pins", MAX_ITEMS)):
        if not isinstance(row, list) or len(row) not in (4, 5):
            raise CorrectionsError(f"pins[{k}] is not [xr, yr, xd, yd] or [xr, yr, xd, yd, key]")
        xr, yr, xd, yd = (_number(x, f"pins[{k}]") for x in row[:4])
        key = row[4] if len(row) == 5 else 1
        if not isinstance(key, int) or isinstance(key, bool) or not 1 <= key <= MAX_KEY:
            raise CorrectionsError(f"pins[{k}]: key {key!r} is not a key number 1 … {MAX_KEY}")
        pins.append(Pin((xr, yr), (xd, yd), key))
    locks = []
    for k, entry in enumerate(_list(data.get("lock", []), "lock", MAX_ITEMS)):
        where = f"lock[{k}]"
        if not isinstance(entry, dict):
            raise CorrectionsError(f"{where} is not an object with \"curves\"")
        curves = _list(entry.get("curves"), f"{where}.curves", MAX_GROUP)
        if not curves:
            raise CorrectionsError(f"{where}.curves is empty")
        matrix = entry.get("matrix")
        mat = None
        if matrix is not None:
            if not (isinstance(matrix, list) and len(matrix) == 2
                    and all(isinstance(r, list) and len(r) == 3 for r in matrix)):
                raise CorrectionsError(f"{where}.matrix is not [[a, b, tx], [c, d, ty]]")
            r0, r1 = ([_number(x, f"{where}.matrix") for x in r] for r in matrix)
            det = r0[0] * r1[1] - r0[1] * r1[0]
            if abs(abs(det) - 1.0) > 1e-3:
                raise CorrectionsError(f"{where}.matrix is not a rigid motion (det {det:.3g})")
            mat = ((r0[0], r0[1], r0[2]), (r1[0], r1[1], r1[2]))
        locks.append(Lock(tuple(_curve(c, f"{where}.curves[{i}]")
                                for i, c in enumerate(curves)), mat))
    parent = tuple((_key_curve(c), _curve(p, f"parent[{c!r}]"))
                   for c, p in _mapping(data.get("parent", {}), "parent").items())
    names = []
    for c, name in _mapping(data.get("names", {}), "names").items():
        if not isinstance(name, str) or len(name) > MAX_NAME or not name.isprintable():
            # (no line breaks, NULs or terminal escapes: names are printed and exported)
            raise CorrectionsError(f"names[{c!r}] is not a one-line name of at most "
                                   f"{MAX_NAME} characters")
        names.append((_key_curve(c), name))
    return Corrections(tuple(pins), _groups(data, "together", 1), _groups(data, "apart", 2),
                       tuple(locks), parent, tuple(names))


def load_corrections(path: str | os.PathLike[str]) -> Corrections:
    """Read a stand-alone corrections JSON file.

    Raises
    ------
    CorrectionsError
        ``"<path>: <problem>"`` if unreadable, too large, not JSON or malformed.
    """
    from .safepaths import read_regular

    path = Path(path)
    # untrusted: a regular file within the limit only (a FIFO would block, /dev/zero not end)
    raw = read_regular(path, MAX_FILE_BYTES, CorrectionsError, "corrections file")
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):  # ValueError: JSON's errors and
        raise CorrectionsError(f"{path}: not a JSON corrections file") from None  # 4,300+ digits
    try:
        return corrections_from_dict(data)
    except CorrectionsError as exc:
        raise CorrectionsError(f"{path}: {exc}") from None


def save_corrections(corrections: Corrections, path: str | os.PathLike[str]) -> Path:
    """Write the stand-alone JSON file atomically."""
    from .atomic import atomic_write_text

    return atomic_write_text(Path(path), json.dumps(corrections.to_dict(), indent=1) + "\n")


# --- curves by name -----------------------------------------------------------------------------
def resolve_curve(ref: CurveRef, drawing: Drawing) -> NDArray[np.int64]:
    """Indices of the curves ``ref`` names in ``drawing`` (one, or every segment of an id).

    Raises
    ------
    CorrectionsError
        If the drawing has no such curve.
    """
    n = drawing.n_curves
    if isinstance(ref, int) or (isinstance(ref, str) and ref.lstrip("#").isdigit()
                                and (ref.startswith("#") or not _has_id(drawing, ref))):
        index = ref if isinstance(ref, int) else int(ref.lstrip("#"))
        if not 0 <= index < n:
            raise CorrectionsError(f"{drawing.name} has no curve {index} (it has {n})")
        return np.array([index], dtype=np.int64)
    ident, sep, seg = ref.rpartition(":")
    if sep and seg.isdigit() and _has_id(drawing, ident):
        hits = _id_curves(drawing, ident)
        hits = hits[drawing.curve_segment[hits] == int(seg)]
        if hits.size == 0:
            raise CorrectionsError(f"{drawing.name}: element {ident!r} has no segment {seg}")
        return hits
    if _has_id(drawing, ref):
        return _id_curves(drawing, ref)
    raise CorrectionsError(f"{drawing.name} has no element with id {ref!r} (a curve is "
                           "\"ID:SEG\", \"ID\" or a curve index)")


def _has_id(drawing: Drawing, ident: str) -> bool:
    return any(e.id == ident for e in drawing.elements)


def _id_curves(drawing: Drawing, ident: str) -> NDArray[np.int64]:
    elements = [k for k, e in enumerate(drawing.elements) if e.id == ident]
    return np.flatnonzero(np.isin(drawing.curve_element, elements)).astype(np.int64)


def resolve_curves(refs: Sequence[CurveRef], drawing: Drawing) -> NDArray[np.int64]:
    """The union of the curves ``refs`` name, in order of first mention."""
    seen: dict[int, None] = {}
    for ref in refs:
        for c in resolve_curve(ref, drawing).tolist():
            seen[c] = None
    return np.fromiter(seen, dtype=np.int64, count=len(seen))


def curve_name(drawing: Drawing, curve: int) -> CurveRef:
    """The stable name of curve ``curve``: ``"ID:SEG"`` if its element has a unique id,
    else its index."""
    element = drawing.elements[int(drawing.curve_element[curve])]
    if element.id and sum(e.id == element.id for e in drawing.elements) == 1 \
            and ":" not in element.id and not element.id.lstrip("#").isdigit():
        return f"{element.id}:{int(drawing.curve_segment[curve])}"
    return int(curve)


def check_keys(corrections: Corrections, n_keys: int) -> None:
    """Raise :class:`CorrectionsError` if a pin names a key the rig does not have
    (``n_keys`` counts the reference)."""
    for k, pin in enumerate(corrections.pins):
        if not 1 <= pin.key < n_keys:
            raise CorrectionsError(f"pins[{k}] names key {pin.key}, but there are only keys "
                                   f"1 … {n_keys - 1} besides the reference")


def check_curves(corrections: Corrections, drawing: Drawing) -> None:
    """Raise :class:`CorrectionsError` if any correction names a curve ``drawing`` lacks."""
    refs: list[CurveRef] = [c for g in corrections.together + corrections.apart for c in g]
    refs += [c for k in corrections.lock for c in k.curves]
    refs += [c for pc in corrections.parent for c in pc]
    refs += [c for c, _ in corrections.names]
    for ref in refs:
        resolve_curve(ref, drawing)


def handle_of_curves(curves: NDArray[np.int64], curve_handle: NDArray[np.int64]) -> int:
    """The handle most of ``curves`` belong to (``curve_handle`` ``(n_curves,)``)."""
    return int(np.bincount(curve_handle[curves]).argmax())


def handle_names(corrections: Corrections, drawing: Drawing,
                 curve_handle: NDArray[np.int64], n_handles: int) -> list[str | None]:
    """The part name of each handle (``None``: unnamed); the first name given to a handle wins.

    Curves the drawing lacks are skipped (the solver reports them).
    """
    out: list[str | None] = [None] * n_handles
    for ref, name in corrections.names:
        try:
            curves = resolve_curve(ref, drawing)
        except CorrectionsError:
            continue
        h = handle_of_curves(curves, curve_handle)
        if 0 <= h < n_handles and out[h] is None:
            out[h] = name
    return out


def fill_locks(corrections: Corrections, drawing: Drawing, curve_handle: NDArray[np.int64],
               handles: np.ndarray) -> Corrections:
    """Give every lock without a matrix the transform its handle has in a previous rig.

    Parameters
    ----------
    curve_handle : (n_curves,) int64
        Handle of each reference curve in the previous rig.
    handles : (H, 2, 3) float64
        The previous rig's transforms (root user space).
    """
    locks = []
    for lock in corrections.lock:
        if lock.matrix is None:
            h = handle_of_curves(resolve_curves(lock.curves, drawing), curve_handle)
            m = np.asarray(handles[h], dtype=np.float64)
            lock = Lock(lock.curves, (tuple(m[0].tolist()), tuple(m[1].tolist())))  # type: ignore[arg-type]
        locks.append(lock)
    return replace(corrections, lock=tuple(locks))


def describe_curves(refs: Sequence[CurveRef], limit: int = 3) -> str:
    """``"arm:0, arm:1, …"`` for messages."""
    shown = ", ".join(str(r) for r in refs[:limit])
    return shown + (", …" if len(refs) > limit else "")
