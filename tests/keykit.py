"""Test helpers for many-key rigs: a small articulated figure posed with known rigid part
motions per key, each key written as an independent SVG (path order shuffled, some paths
reversed, closed paths starting elsewhere).

Parts (each one ``<path>``): torso, head, two arms, two legs. ``pose(angles)`` gives every
part's rigid transform reference -> key (SVG y down), rotating each limb about its joint on the
torso and the whole figure by ``angles["body"]`` about the torso's centre plus ``shift``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

PARTS = ("torso", "head", "arm_l", "arm_r", "leg_l", "leg_r")
#: Joint of each limb on the torso (reference, root user space).
JOINTS = {"head": (0.0, -30.0), "arm_l": (-15.0, -25.0), "arm_r": (15.0, -25.0),
          "leg_l": (-8.0, 30.0), "leg_r": (8.0, 30.0)}
_KC = 0.5522847498


def _rect(a: np.ndarray, b: np.ndarray, width: float) -> np.ndarray:
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]]) * width / 2
    return np.array([a + n, b + n, b - n, a - n])


def _outline(part: str) -> np.ndarray:
    """Corner points of a closed polygon (or the circle's 4 cubics as (4, 4, 2))."""
    if part == "torso":
        return np.array([[-15, -30], [15, -30], [15, 30], [-15, 30]], float)
    tips = {"arm_l": (-55.0, -25.0), "arm_r": (55.0, -25.0), "leg_l": (-8.0, 90.0),
            "leg_r": (8.0, 90.0)}
    return _rect(np.array(JOINTS[part]), np.array(tips[part]), 8.0)


def _head() -> np.ndarray:
    c, r = np.array([0.0, -42.0]), 12.0
    pts = []
    for q in range(4):
        a0, a1 = q * math.pi / 2, (q + 1) * math.pi / 2
        p0 = c + r * np.array([math.cos(a0), math.sin(a0)])
        p3 = c + r * np.array([math.cos(a1), math.sin(a1)])
        t0 = np.array([-math.sin(a0), math.cos(a0)]) * r * _KC
        t1 = np.array([-math.sin(a1), math.cos(a1)]) * r * _KC
        pts.append([p0, p0 + t0, p3 - t1, p3])
    return np.array(pts)


def part_curves(part: str) -> np.ndarray:
    """The part's cubic curves ``(k, 4, 2)`` in the reference."""
    if part == "head":
        return _head()
    corners = _outline(part)
    nxt = np.roll(corners, -1, axis=0)
    return np.stack([corners, corners + (nxt - corners) / 3, corners + 2 * (nxt - corners) / 3,
                     nxt], 1)


def _rot(deg: float, about: tuple[float, float]) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    lin = np.array([[c, -s], [s, c]])
    p = np.asarray(about)
    return np.concatenate([lin, (p - lin @ p)[:, None]], 1)


def _compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.concatenate([a[:, :2] @ b[:, :2], (a[:, :2] @ b[:, 2] + a[:, 2])[:, None]], 1)


def pose(angles: dict[str, float] | None = None, shift: tuple[float, float] = (0.0, 0.0)
         ) -> dict[str, np.ndarray]:
    """Every part's ``(2, 3)`` transform reference -> key for limb ``angles`` (degrees)."""
    angles = angles or {}
    body = _rot(angles.get("body", 0.0), (0.0, 0.0))
    body[:, 2] += np.asarray(shift)
    out = {"torso": body}
    for part, joint in JOINTS.items():
        out[part] = _compose(body, _rot(angles.get(part, 0.0), joint))
    return out


def _d(curves: np.ndarray) -> str:
    out = [f"M{curves[0, 0, 0]:.6f} {curves[0, 0, 1]:.6f}"]
    for c in curves:
        out.append("C" + " ".join(f"{x:.6f} {y:.6f}" for x, y in c[1:]))
    return " ".join(out) + " Z"


def figure_svg(transforms: dict[str, np.ndarray] | None = None, seed: int | None = None) -> str:
    """The figure posed by ``transforms`` as SVG text; ``seed`` scrambles the drawing
    (path order, direction, start point), ``None`` keeps the reference's order."""
    rng = np.random.default_rng(seed)
    order = list(PARTS)
    if seed is not None:
        rng.shuffle(order)
    paths = []
    for part in order:
        curves = part_curves(part)
        if transforms is not None:
            m = transforms[part]
            curves = curves @ m[:, :2].T + m[:, 2]
        if seed is not None:
            curves = np.roll(curves, int(rng.integers(len(curves))), axis=0)
            if rng.random() < 0.5:
                curves = curves[::-1, ::-1]
        paths.append(f'<path id="{part}" d="{_d(curves)}"/>')
    return ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="-120 -120 240 240" '
            'width="240" height="240"><g fill="none" stroke="#000" stroke-width="2">'
            + "".join(paths) + "</g></svg>\n")


def write_keys(folder: Path, poses: list[dict[str, float]], shifts: list[tuple[float, float]]
               | None = None, seed: int = 1) -> list[Path]:
    """Write the reference (``key0.svg``) and one SVG per pose (``key1.svg`` …)."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / "key0.svg"]
    paths[0].write_text(figure_svg())
    shifts = shifts or [(0.0, 0.0)] * len(poses)
    for k, (angles, shift) in enumerate(zip(poses, shifts, strict=True), start=1):
        path = folder / f"key{k}.svg"
        path.write_text(figure_svg(pose(angles, shift), seed=seed + k))
        paths.append(path)
    return paths


#: A 4-key walk-ish cycle: key 1 swings the arms, key 2 moves the left leg only, key 3 both.
WALK = [{"arm_l": 30.0, "arm_r": -30.0},
        {"leg_l": 25.0},
        {"arm_l": -20.0, "arm_r": 20.0, "leg_l": -15.0, "leg_r": 20.0, "head": 10.0}]
