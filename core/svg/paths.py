"""SVG path data: a hand-written tokenizer and the conversion of every command to cubics.

Every segment becomes a cubic Bézier ``(4, 2)``: lines and quadratics exactly (degree
elevation), elliptical arcs by the endpoint-to-centre conversion of SVG 1.1 appendix F.6.5 and
one cubic per at most ``max_angle`` radians of sweep. The inverse, :func:`path_data`, writes
cubics back as ``M``/``C``/``Z`` path data.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..geometry import Array

NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_NUMBER_RE = re.compile(NUMBER)
_COMMAND_RE = re.compile(r"([MmZzLlHhVvCcSsQqTtAa])([^MmZzLlHhVvCcSsQqTtAa]*)")
_TOKEN_RE = re.compile(NUMBER + r"|[^\s,]")
_SEP_RE = re.compile(r"[\s,]*")
_FLAG_RE = re.compile(r"[\s,]*([01])")
_NUM_AT_RE = re.compile(r"[\s,]*(" + NUMBER + ")")
_ARITY = {"m": 2, "l": 2, "h": 1, "v": 1, "c": 6, "s": 4, "q": 4, "t": 2, "a": 7, "z": 0}


class PathDataError(ValueError):
    """Malformed path data (the caller adds the file and element to the message)."""


@dataclass(frozen=True, eq=False)
class Subpaths:
    """Cubics of one element in its local coordinates.

    Attributes
    ----------
    curves : (m, 4, 2) float64
    start : (m,) bool
        The curve begins a subpath.
    closed : (m,) bool
        The curve is the last of a closed subpath.
    """

    curves: Array
    start: np.ndarray
    closed: np.ndarray


def _numbers(args: str, command: str) -> list[float]:
    tokens = _TOKEN_RE.findall(args)
    out = []
    for token in tokens:
        if not _NUMBER_RE.fullmatch(token):
            raise PathDataError(f"unexpected {token!r} after {command!r}")
        out.append(float(token))
    return out


def _arc_numbers(args: str) -> list[float]:
    """Arc arguments, where the two flags may be written without separators (``00``)."""
    out: list[float] = []
    pos, end = 0, len(args)
    while True:
        pos = _SEP_RE.match(args, pos).end()  # type: ignore[union-attr]
        if pos >= end:
            return out
        for slot in range(7):
            match = (_FLAG_RE if slot in (3, 4) else _NUM_AT_RE).match(args, pos)
            if match is None:
                raise PathDataError(f"bad arc arguments {args.strip()[:40]!r}")
            out.append(float(match.group(1)))
            pos = match.end()


def _tokenize(d: str) -> list[tuple[str, list[float]]]:
    d = d.strip()
    if not d:
        return []
    commands = []
    pos = 0
    for match in _COMMAND_RE.finditer(d):
        gap = d[pos:match.start()]
        if gap.strip(" \t\r\n,"):
            raise PathDataError(f"unexpected {gap.strip()[:20]!r}")
        pos = match.end()
        letter, args = match.group(1), match.group(2)
        nums = _arc_numbers(args) if letter in "Aa" else _numbers(args, letter)
        arity = _ARITY[letter.lower()]
        if arity == 0:
            if nums:
                raise PathDataError("numbers after 'Z'")
        elif not nums or len(nums) % arity:
            raise PathDataError(f"{letter!r} needs a multiple of {arity} numbers, got {len(nums)}")
        commands.append((letter, nums))
    if d[pos:].strip(" \t\r\n,"):
        raise PathDataError(f"unexpected {d[pos:].strip()[:20]!r}")
    if commands[0][0] not in "Mm":
        raise PathDataError("path data must begin with 'M' or 'm'")
    return commands


def arc_to_cubics(
    p0: tuple[float, float], rx: float, ry: float, phi_deg: float, large: bool, sweep: bool,
    p1: tuple[float, float], max_angle: float,
) -> list[list[float]]:
    """Cubics approximating an SVG elliptical arc (SVG 1.1 F.6.5-F.6.6 endpoint conversion).

    Returns
    -------
    list of 8-float lists ``[x0, y0, x1, y1, x2, y2, x3, y3]``; ``[]`` if the endpoints
    coincide (the spec omits such an arc); one line-cubic if a radius is zero.
    """
    x0, y0 = p0
    x1, y1 = p1
    if x0 == x1 and y0 == y1:
        return []
    rx, ry = abs(rx), abs(ry)
    if rx == 0.0 or ry == 0.0:
        return [_line(x0, y0, x1, y1)]
    phi = math.radians(phi_deg % 360.0)
    cos_p, sin_p = math.cos(phi), math.sin(phi)
    dx, dy = (x0 - x1) / 2.0, (y0 - y1) / 2.0
    xp = cos_p * dx + sin_p * dy  # F.6.5.1
    yp = -sin_p * dx + cos_p * dy
    lam = (xp / rx) ** 2 + (yp / ry) ** 2  # F.6.6.2 radii correction
    if lam > 1.0:
        s = math.sqrt(lam)
        rx, ry = rx * s, ry * s
    num = rx * rx * ry * ry - rx * rx * yp * yp - ry * ry * xp * xp
    den = rx * rx * yp * yp + ry * ry * xp * xp
    coef = math.sqrt(max(num, 0.0) / den) if den > 0 else 0.0
    if large == sweep:
        coef = -coef
    cxp, cyp = coef * rx * yp / ry, -coef * ry * xp / rx  # F.6.5.2
    cx = cos_p * cxp - sin_p * cyp + (x0 + x1) / 2.0  # F.6.5.3
    cy = sin_p * cxp + cos_p * cyp + (y0 + y1) / 2.0
    ux, uy = (xp - cxp) / rx, (yp - cyp) / ry
    vx, vy = (-xp - cxp) / rx, (-yp - cyp) / ry
    theta = math.atan2(uy, ux)  # F.6.5.5
    delta = math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)  # F.6.5.6
    if not sweep and delta > 0:
        delta -= 2 * math.pi
    elif sweep and delta < 0:
        delta += 2 * math.pi
    if not (math.isfinite(delta) and math.isfinite(theta) and math.isfinite(cx + cy)):
        # radii so far beyond (or below) the coordinates' scale that the conversion lost
        # its precision (1e308, 1e-320): the arc is indistinguishable from its chord
        return [_line(x0, y0, x1, y1)]
    n = max(1, math.ceil(abs(delta) / max_angle - 1e-9))
    step = delta / n
    k = 4.0 / 3.0 * math.tan(step / 4.0)
    out = []
    px, py = x0, y0
    for i in range(n):
        a0, a1 = theta + i * step, theta + (i + 1) * step
        c0, s0, c1, s1 = math.cos(a0), math.sin(a0), math.cos(a1), math.sin(a1)
        # derivative directions on the unit circle, mapped through the ellipse
        e1x, e1y = c0 - k * s0, s0 + k * c0
        e2x, e2y = c1 + k * s1, s1 - k * c1
        q1 = (cx + rx * cos_p * e1x - ry * sin_p * e1y, cy + rx * sin_p * e1x + ry * cos_p * e1y)
        q2 = (cx + rx * cos_p * e2x - ry * sin_p * e2y, cy + rx * sin_p * e2x + ry * cos_p * e2y)
        if i == n - 1:
            ex, ey = x1, y1
        else:
            ex = cx + rx * cos_p * c1 - ry * sin_p * s1
            ey = cy + rx * sin_p * c1 + ry * cos_p * s1
        out.append([px, py, q1[0], q1[1], q2[0], q2[1], ex, ey])
        px, py = ex, ey
    return out


def _line(x0: float, y0: float, x1: float, y1: float) -> list[float]:
    """A straight segment as an exact cubic (control points at thirds)."""
    dx, dy = (x1 - x0) / 3.0, (y1 - y0) / 3.0
    return [x0, y0, x0 + dx, y0 + dy, x1 - dx, y1 - dy, x1, y1]


def _quad(x0: float, y0: float, qx: float, qy: float, x1: float, y1: float) -> list[float]:
    """A quadratic Bézier elevated exactly to a cubic."""
    return [x0, y0, x0 + 2.0 / 3.0 * (qx - x0), y0 + 2.0 / 3.0 * (qy - y0),
            x1 + 2.0 / 3.0 * (qx - x1), y1 + 2.0 / 3.0 * (qy - y1), x1, y1]


def parse_path(d: str, max_angle: float = math.pi / 2, budget: int | None = None) -> Subpaths:
    """Parse SVG path data into cubics (every command, relative and absolute, implicit repeats).

    Parameters
    ----------
    d : str
        The ``d`` attribute.
    max_angle : float
        Largest sweep (radians) of an arc covered by one cubic.
    budget : int, optional
        Stop with :class:`OverflowError` once more curves than this are produced.

    Raises
    ------
    PathDataError
        Malformed data.
    """
    segs: list[list[float]] = []
    start: list[bool] = []
    closed: list[bool] = []
    cx = cy = sx = sy = 0.0
    last_c: tuple[float, float] | None = None  # second control point of the previous C/S
    last_q: tuple[float, float] | None = None  # control point of the previous Q/T
    new_sub = True
    limit = budget if budget is not None else -1

    def add(seg: list[float]) -> None:
        nonlocal new_sub
        segs.append(seg)
        start.append(new_sub)
        closed.append(False)
        new_sub = False
        if limit >= 0 and len(segs) > limit:
            raise OverflowError

    # a bound before tokenizing: every curve takes at most 7 numbers (movetos aside), so far
    # more numbers than the budget allows means the budget will be exceeded (hostile input)
    if (budget is not None and len(d) > 64 * (budget + 16)
            and len(_NUMBER_RE.findall(d)) > 8 * (budget + 16)):
        raise OverflowError
    for letter, nums in _tokenize(d):
        cmd = letter.lower()
        rel = letter != letter.upper()
        if cmd == "z":
            if not new_sub:
                if cx != sx or cy != sy:
                    add(_line(cx, cy, sx, sy))
                closed[-1] = True
            cx, cy = sx, sy
            new_sub = True
            last_c = last_q = None
            continue
        arity = _ARITY[cmd]
        for i in range(0, len(nums), arity):
            a = nums[i:i + arity]
            ox, oy = (cx, cy) if rel else (0.0, 0.0)
            if cmd == "m":
                if i == 0:
                    cx, cy = a[0] + ox, a[1] + oy
                    sx, sy = cx, cy
                    new_sub = True
                    last_c = last_q = None
                    continue
                cmd_eff = "l"
            else:
                cmd_eff = cmd
            if cmd_eff == "l":
                x, y = a[0] + ox, a[1] + oy
                add(_line(cx, cy, x, y))
                last_c = last_q = None
            elif cmd_eff == "h":
                x, y = a[0] + ox, cy
                add(_line(cx, cy, x, y))
                last_c = last_q = None
            elif cmd_eff == "v":
                x, y = cx, a[0] + (cy if rel else 0.0)
                add(_line(cx, cy, x, y))
                last_c = last_q = None
            elif cmd_eff in "cs":
                if cmd_eff == "c":
                    x1, y1 = a[0] + ox, a[1] + oy
                    rest = a[2:]
                else:
                    x1, y1 = (2 * cx - last_c[0], 2 * cy - last_c[1]) if last_c else (cx, cy)
                    rest = a
                x2, y2 = rest[0] + ox, rest[1] + oy
                x, y = rest[2] + ox, rest[3] + oy
                add([cx, cy, x1, y1, x2, y2, x, y])
                last_c, last_q = (x2, y2), None
            elif cmd_eff in "qt":
                if cmd_eff == "q":
                    qx, qy = a[0] + ox, a[1] + oy
                    x, y = a[2] + ox, a[3] + oy
                else:
                    qx, qy = (2 * cx - last_q[0], 2 * cy - last_q[1]) if last_q else (cx, cy)
                    x, y = a[0] + ox, a[1] + oy
                add(_quad(cx, cy, qx, qy, x, y))
                last_q, last_c = (qx, qy), None
            else:  # arc
                x, y = a[5] + ox, a[6] + oy
                for seg in arc_to_cubics((cx, cy), a[0], a[1], a[2], a[3] != 0.0, a[4] != 0.0,
                                         (x, y), max_angle):
                    add(seg)
                last_c = last_q = None
            cx, cy = x, y
    curves = np.array(segs, dtype=np.float64).reshape(-1, 4, 2)
    return Subpaths(curves, np.array(start, dtype=bool), np.array(closed, dtype=bool))


def fmt(value: float, digits: int) -> str:
    """Shortest decimal text of ``value`` with ``digits`` significant digits (no ``-0``)."""
    text = f"{value:.{digits}g}"
    if "e" in text:
        mantissa, exp = text.split("e")
        text = f"{mantissa}e{int(exp)}"
    return "0" if text in ("-0", "0") else text


def path_data(curves: Array, start: np.ndarray, closed: np.ndarray, digits: int,
              snap: float) -> str:
    """Path data ``M x,y C ... Z`` for cubics ``(m, 4, 2)`` with subpath flags.

    The joint between consecutive curves of a subpath is the midpoint of their shared ends
    (identical for unchanged or skinned curves). For a closed subpath whose last end lies within
    ``snap`` of its start, the start's text is repeated, so ``Z`` adds no segment on reading.
    """
    parts: list[str] = []
    m = curves.shape[0]
    sub_start_text = ""
    sub_start = np.zeros(2)
    for i in range(m):
        c = curves[i]
        if start[i] or i == 0:
            sub_start = c[0]
            sub_start_text = f"{fmt(c[0, 0], digits)},{fmt(c[0, 1], digits)}"
            parts.append(f"M{sub_start_text}")
        end = c[3]
        if i + 1 < m and not start[i + 1] and not closed[i]:
            end = (c[3] + curves[i + 1, 0]) / 2.0
        end_text = f"{fmt(end[0], digits)},{fmt(end[1], digits)}"
        if closed[i] and float(np.max(np.abs(end - sub_start))) <= snap:
            end_text = sub_start_text
        parts.append(
            f"C{fmt(c[1, 0], digits)},{fmt(c[1, 1], digits)} "
            f"{fmt(c[2, 0], digits)},{fmt(c[2, 1], digits)} {end_text}"
        )
        if closed[i]:
            parts.append("Z")
    return " ".join(parts)
