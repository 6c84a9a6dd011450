"""Procedural reference drawings in three styles, for the soft articulated ground truth.

* **silhouettes** — one closed outline per shape (a hand with bent-able fingers, a leg, a tail),
  filled, so a part boundary always cuts across curves of the one outline;
* **line art** — long open strokes that run through the joints (a stick figure whose arm is one
  stroke from shoulder to fingertip, a branching plant);
* cut-out sprites come from real files (the bundled examples, Kenney) and are not made here.

Every drawing is SVG text read back with the project's reader, so it is exactly what a user's file
would give. Shapes are point lists smoothed into cubics by Catmull-Rom (``_catmull_rom``); the
parameters of each maker vary the proportions, so tuning and held-out drawings differ.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import DEFAULT_CONFIG, Config
from ..drawing import Drawing
from ..geometry import Array

#: Fill and stroke of the silhouettes and of the line art.
SILHOUETTE_STYLE = 'fill="#f2c6a0" stroke="#3a2a20" stroke-width="1.5"'
LINE_STYLE = 'fill="none" stroke="#202020" stroke-width="2.5" stroke-linecap="round"'


def grid_strokes(n_curves: int, seed: int = 1) -> Array:
    """``n_curves`` short bent strokes on a square grid, ``(n, 4, 2)`` control points, the same
    for the same ``seed`` (the scale benchmarks' and tests' drawing of any size)."""
    side = int(np.ceil(np.sqrt(n_curves)))
    idx = np.arange(n_curves)
    origin = np.stack([idx % side, idx // side], 1) * 10.0
    bend = np.random.default_rng(seed).uniform(-3, 3, (n_curves, 2))
    p3 = origin + np.array([6.0, 2.0])
    return np.stack([origin, origin + np.array([2.0, 0.0]) + bend,
                     p3 - np.array([2.0, 0.0]) + bend, p3], 1)


def _catmull_rom(points: Array, closed: bool) -> Array:
    """Cubics ``(k, 4, 2)`` through ``points`` ``(N, 2)`` (uniform Catmull-Rom)."""
    pts = np.asarray(points, dtype=np.float64)
    if closed:
        prev, nxt, nxt2 = np.roll(pts, 1, 0), np.roll(pts, -1, 0), np.roll(pts, -2, 0)
        a, b = pts, nxt
        c1 = a + (b - prev) / 6.0
        c2 = b - (nxt2 - a) / 6.0
    else:
        ext = np.concatenate([pts[:1], pts, pts[-1:]])
        a, b = ext[1:-2], ext[2:-1]
        c1 = a + (ext[2:-1] - ext[:-3]) / 6.0
        c2 = b - (ext[3:] - ext[1:-2]) / 6.0
    return np.stack([a, c1, c2, b], 1)


def _path_d(curves: Array, closed: bool) -> str:
    out = [f"M {curves[0, 0, 0]:.4f} {curves[0, 0, 1]:.4f}"]
    for c in curves:
        out.append("C " + " ".join(f"{v:.4f}" for v in c[1:].ravel()))
    if closed:
        out.append("Z")
    return " ".join(out)


def _document(paths: list[tuple[Array, bool, str]], name: str, config: Config) -> Drawing:
    """Read ``(curves, closed, style)`` paths (math coordinates, y up) back as a Drawing."""
    from ..svg import parse_svg

    flipped = [(c * [1.0, -1.0], closed, style) for c, closed, style in paths]
    pts = np.concatenate([c.reshape(-1, 2) for c, _, _ in flipped])
    lo, hi = pts.min(0), pts.max(0)
    pad = 0.1 * (hi - lo).max()
    lo, size = lo - pad, hi - lo + 2 * pad
    body = "\n".join(f'  <path id="{name}-{k}" {style} d="{_path_d(c, closed)}"/>'
                     for k, (c, closed, style) in enumerate(flipped))
    text = ('<svg xmlns="http://www.w3.org/2000/svg" '
            f'viewBox="{lo[0]:.3f} {lo[1]:.3f} {size[0]:.3f} {size[1]:.3f}">\n{body}\n</svg>\n')
    # a source path names the drawing in reports; nothing is read from it
    return parse_svg(text.encode("utf-8"), source=Path(f"{name}.svg"), config=config)


def _unit(angle_deg: float) -> Array:
    a = np.radians(angle_deg)
    return np.array([np.cos(a), np.sin(a)])


def _finger(base: Array, angle_deg: float, length: float, half_width: float,
            side_points: int = 2) -> list[Array]:
    """Outline points of one finger, from its right base round the tip to its left base."""
    d = _unit(angle_deg)
    n = np.array([-d[1], d[0]])  # left of the direction
    pts = []
    for s in np.linspace(0.0, 1.0, side_points + 1)[:-1]:
        pts.append(base - half_width * n + s * length * d)
    tip = base + length * d
    for a in np.linspace(-np.pi / 2, np.pi / 2, 5):
        pts.append(tip + half_width * (np.cos(a) * d + np.sin(a) * n))
    for s in np.linspace(1.0, 0.0, side_points + 1)[1:]:
        pts.append(base + half_width * n + s * length * d)
    return pts


def hand(*, fingers: int = 4, palm: tuple[float, float] = (40.0, 44.0),
         lengths: tuple[float, ...] = (30.0, 36.0, 33.0, 26.0), spread: float = 10.0,
         finger_width: float = 3.6, thumb: tuple[float, float] = (26.0, 135.0),
         name: str = "hand", config: Config = DEFAULT_CONFIG) -> Drawing:
    """A hand as ONE closed outline: palm, ``fingers`` fingers fanned by ``spread`` degrees and a
    thumb (length, direction in degrees) on its left side, plus a short wrist.

    Parameters
    ----------
    fingers : int
        Fingers on the palm's top edge (``lengths`` gives one length each, little finger first).
    palm : (2,) float
        Palm width and height.
    """
    w, h = palm
    out: list[Array] = [np.array([0.3 * w, -12.0]), np.array([0.45 * w, 0.0])]
    xs = np.linspace(0.4 * w, -0.4 * w, fingers)
    for k in range(fingers):
        angle = 90.0 - spread * (k - (fingers - 1) / 2)
        out.extend(_finger(np.array([xs[k], h]), angle, lengths[k % len(lengths)],
                           finger_width))
    out.append(np.array([-0.5 * w, 0.85 * h]))
    out.extend(_finger(np.array([-0.5 * w, 0.4 * h]), thumb[1], thumb[0], finger_width * 1.2))
    out += [np.array([-0.45 * w, 0.0]), np.array([-0.3 * w, -12.0])]
    curves = _catmull_rom(np.array(out), closed=True)
    return _document([(curves, True, SILHOUETTE_STYLE)], name, config)


def limb(*, joints: tuple[tuple[float, float], ...] = ((0, 0), (2, -45), (0, -88), (24, -94)),
         widths: tuple[float, ...] = (13.0, 9.0, 6.5, 4.5), per_segment: int = 3,
         name: str = "leg", config: Config = DEFAULT_CONFIG) -> Drawing:
    """A limb (leg, arm, tail) as ONE closed outline around a polyline of joints with widths."""
    j = np.asarray(joints, dtype=np.float64)
    wd = np.asarray(widths, dtype=np.float64)
    centre, width = [], []
    for k in range(len(j) - 1):
        for s in np.linspace(0.0, 1.0, per_segment + 1)[:-1]:
            centre.append(j[k] + s * (j[k + 1] - j[k]))
            width.append(wd[k] + s * (wd[k + 1] - wd[k]))
    centre.append(j[-1])
    width.append(wd[-1])
    c, wv = np.array(centre), np.array(width)
    tangent = np.gradient(c, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], 1)
    left, right = c + wv[:, None] * normal, c - wv[:, None] * normal
    d = tangent[-1]
    cap = [c[-1] + wv[-1] * (np.cos(a) * d + np.sin(a) * normal[-1])
           for a in np.linspace(-np.pi / 2, np.pi / 2, 5)[1:-1]]
    pts = np.concatenate([right, np.array(cap), left[::-1]])
    curves = _catmull_rom(pts, closed=True)
    return _document([(curves, True, SILHOUETTE_STYLE)], name, config)


def _circle(centre: Array, radius: float, n: int = 4) -> Array:
    a = np.linspace(0.0, 2 * np.pi, n * 3, endpoint=False)
    return _catmull_rom(centre + radius * np.stack([np.cos(a), np.sin(a)], 1), closed=True)


def stick_figure(*, torso: float = 50.0, arm: tuple[float, float] = (26.0, 24.0),
                 leg: tuple[float, float] = (30.0, 30.0), arm_angles: tuple[float, float] = (
                     -60.0, -20.0), leg_angles: tuple[float, float] = (-100.0, -80.0),
                 head: float = 11.0, name: str = "stick", config: Config = DEFAULT_CONFIG
                 ) -> Drawing:
    """Line art: a head circle, a spine stroke, and each arm and leg as ONE stroke through its
    elbow or knee (so a bend cuts one stroke), drawn with a round-capped pen."""
    neck, hip = np.array([0.0, torso]), np.array([0.0, 0.0])
    paths: list[tuple[Array, bool, str]] = [
        (_circle(neck + [0.0, head + 2.0], head), True, LINE_STYLE),
        (_catmull_rom(np.linspace(neck, hip, 4), closed=False), False, LINE_STYLE)]
    shoulder = neck - [0.0, 4.0]
    for side in (-1.0, 1.0):
        a0, a1 = arm_angles
        elbow = shoulder + arm[0] * _unit(180.0 - a0 if side < 0 else a0)
        wrist = elbow + arm[1] * _unit(180.0 - a1 if side < 0 else a1)
        stroke = np.concatenate([np.linspace(shoulder, elbow, 3)[:-1], np.linspace(
            elbow, wrist, 3)])
        paths.append((_catmull_rom(stroke, closed=False), False, LINE_STYLE))
        l0, l1 = leg_angles
        knee = hip + leg[0] * _unit(l0 + side * 12.0)
        ankle = knee + leg[1] * _unit(l1 + side * 6.0)
        toe = ankle + [side * 8.0, -1.0]
        stroke = np.concatenate([np.linspace(hip, knee, 3)[:-1],
                                 np.linspace(knee, ankle, 3)[:-1], [toe]])
        paths.append((_catmull_rom(stroke, closed=False), False, LINE_STYLE))
    return _document(paths, name, config)


def plant(*, stem: float = 80.0, branches: tuple[tuple[float, float, float], ...] = (
        (0.35, 40.0, 30.0), (0.6, -45.0, 26.0), (0.8, 35.0, 20.0)), bend: float = 6.0,
        name: str = "plant", config: Config = DEFAULT_CONFIG) -> Drawing:
    """Line art: one long curving stem stroke and branch strokes (each ending in a leaf loop)
    leaving it at fractions of its height (fraction, angle from vertical, length)."""
    ys = np.linspace(0.0, stem, 7)
    spine = np.stack([bend * np.sin(ys / stem * np.pi), ys], 1)
    paths: list[tuple[Array, bool, str]] = [(_catmull_rom(spine, closed=False), False,
                                             LINE_STYLE)]
    for frac, angle, length in branches:
        base = np.array([bend * np.sin(frac * np.pi), frac * stem])
        d = _unit(90.0 - angle)
        n = np.array([-d[1], d[0]])
        tip = base + length * d
        pts = [base, base + 0.5 * length * d + 1.5 * n, tip, tip - 0.3 * length * d + 4.0 * n,
               base + 0.55 * length * d + 2.5 * n]
        paths.append((_catmull_rom(np.array(pts), closed=False), False, LINE_STYLE))
    return _document(paths, name, config)
