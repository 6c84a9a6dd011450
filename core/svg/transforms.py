"""SVG ``transform`` lists, viewBox mapping and lengths with units, as ``(2, 3)`` affines."""

from __future__ import annotations

import math
import re

import numpy as np

from ..geometry import IDENTITY, Array, compose
from .paths import NUMBER

_FUNC_RE = re.compile(r"\s*,?\s*(matrix|translate|scale|rotate|skewX|skewY)\s*\(([^()]*)\)\s*")
_NUM_RE = re.compile(NUMBER)
_ARGS_OK = re.compile(r"\s*(?:" + NUMBER + r"\s*,?\s*)*")
_LENGTH_RE = re.compile(r"\s*(" + NUMBER + r")\s*(px|pt|pc|mm|cm|in|q|em|ex|%)?\s*", re.I)
#: CSS absolute units in px (96 px per inch); em/ex assume a 16 px font.
UNITS = {None: 1.0, "px": 1.0, "pt": 4.0 / 3.0, "pc": 16.0, "mm": 96.0 / 25.4,
         "cm": 96.0 / 2.54, "in": 96.0, "q": 96.0 / 101.6, "em": 16.0, "ex": 8.0}
_NARGS = {"matrix": (6,), "translate": (1, 2), "scale": (1, 2), "rotate": (1, 3),
          "skewX": (1,), "skewY": (1,)}


class TransformError(ValueError):
    """Malformed transform or length (the caller adds the file and element)."""


def _matrix(a: float, b: float, c: float, d: float, e: float, f: float) -> Array:
    """SVG ``matrix(a b c d e f)`` as ``[[a, c, e], [b, d, f]]``."""
    return np.array([[a, c, e], [b, d, f]], dtype=np.float64)


def parse_transform(text: str | None) -> Array:
    """Parse an SVG transform list (``matrix translate scale rotate skewX skewY``).

    Returns
    -------
    (2, 3) float64
        The product of the list, leftmost outermost.

    Raises
    ------
    TransformError
        Unknown function, wrong number of arguments, or trailing garbage.
    """
    if text is None or not text.strip():
        return IDENTITY.copy()
    result = IDENTITY.copy()
    pos = 0
    text = text.strip()
    while pos < len(text):
        match = _FUNC_RE.match(text, pos)
        if match is None:
            raise TransformError(f"bad transform {text[pos:pos + 30]!r}")
        pos = match.end()
        name, args = match.group(1), match.group(2)
        if not _ARGS_OK.fullmatch(args):
            raise TransformError(f"bad arguments in {name}({args.strip()[:30]})")
        v = [float(x) for x in _NUM_RE.findall(args)]
        if len(v) not in _NARGS[name]:
            raise TransformError(f"{name}() takes {' or '.join(map(str, _NARGS[name]))} "
                                 f"numbers, got {len(v)}")
        if name == "matrix":
            m = _matrix(*v)
        elif name == "translate":
            m = _matrix(1, 0, 0, 1, v[0], v[1] if len(v) > 1 else 0.0)
        elif name == "scale":
            m = _matrix(v[0], 0, 0, v[1] if len(v) > 1 else v[0], 0, 0)
        elif name == "rotate":
            a = math.radians(v[0])
            cos, sin = math.cos(a), math.sin(a)
            m = _matrix(cos, sin, -sin, cos, 0, 0)
            if len(v) == 3:
                m = compose(compose(_matrix(1, 0, 0, 1, v[1], v[2]), m),
                            _matrix(1, 0, 0, 1, -v[1], -v[2]))
        elif name == "skewX":
            m = _matrix(1, 0, math.tan(math.radians(v[0])), 1, 0, 0)
        else:
            m = _matrix(1, math.tan(math.radians(v[0])), 0, 1, 0, 0)
        result = compose(result, m)
    return result


def translation(x: float, y: float) -> Array:
    """The ``(2, 3)`` translation by ``(x, y)``."""
    return _matrix(1, 0, 0, 1, x, y)


def parse_length(text: str | None, reference: float, default: float | None = None) -> float:
    """A length in user units (px); ``%`` is relative to ``reference``.

    Returns ``default`` for a missing attribute; raises :class:`TransformError` if malformed
    (or missing with no default).
    """
    if text is None or not text.strip():
        if default is None:
            raise TransformError("missing length")
        return default
    match = _LENGTH_RE.fullmatch(text)
    if match is None:
        raise TransformError(f"bad length {text.strip()[:30]!r}")
    value = float(match.group(1))
    unit = match.group(2).lower() if match.group(2) else None
    if unit == "%":
        return value / 100.0 * reference
    return value * UNITS[unit]


def is_absolute_length(text: str | None) -> bool:
    """Whether ``text`` is a length that does not depend on a viewport (no ``%``)."""
    if text is None:
        return False
    match = _LENGTH_RE.fullmatch(text)
    return match is not None and (match.group(2) or "") != "%"


def parse_viewbox(text: str | None) -> Array | None:
    """``viewBox`` as ``(4,)`` float64 ``x, y, w, h``; ``None`` if absent or not positive."""
    if text is None:
        return None
    v = [float(x) for x in _NUM_RE.findall(text)]
    if len(v) != 4 or not (v[2] > 0 and v[3] > 0) or not all(map(math.isfinite, v)):
        return None
    return np.array(v, dtype=np.float64)


def viewbox_transform(viewbox: Array, x: float, y: float, width: float, height: float,
                      aspect: str | None) -> Array:
    """Map a viewBox onto the viewport ``x, y, width, height`` (SVG ``preserveAspectRatio``)."""
    vx, vy, vw, vh = (float(v) for v in viewbox)
    sx, sy = width / vw, height / vh
    words = (aspect or "xMidYMid meet").split()
    align = words[0] if words else "xMidYMid"
    if align == "defer" and len(words) > 1:
        words = words[1:]
        align = words[0]
    if align == "none":
        return _matrix(sx, 0, 0, sy, x - vx * sx, y - vy * sy)
    s = max(sx, sy) if len(words) > 1 and words[1] == "slice" else min(sx, sy)
    fx = {"xMin": 0.0, "xMid": 0.5, "xMax": 1.0}.get(align[:4], 0.5)
    fy = {"YMin": 0.0, "YMid": 0.5, "YMax": 1.0}.get(align[4:], 0.5)
    tx = x - vx * s + fx * (width - vw * s)
    ty = y - vy * s + fy * (height - vh * s)
    return _matrix(s, 0, 0, s, tx, ty)


def matrix_text(m: Array, digits: int = 17) -> str:
    """``matrix(a b c d e f)`` text of a ``(2, 3)`` transform, exact at 17 digits."""
    a, c, e = m[0]
    b, d, f = m[1]
    return "matrix(" + " ".join(f"{v:.{digits}g}" for v in (a, b, c, d, e, f)) + ")"
