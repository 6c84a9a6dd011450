"""Frame-½ ground truth for symmetric parts under small turns (issue 12, item 5).

A capsule limb, an oval head, a sword or a ground-shadow ellipse fits its target turned half a
circle about its centre as well as the right way round (end for end). Both cover the target at
t = 1, but the half-turned one puts every point on the wrong end and swings the part through a
half circle in the in-betweens. These cases are cut-out figures made only of such symmetric
parts (each part one closed path), moved by *small* joint turns, so the true in-between is
known: every part turns by half its joint angle at t = ½ (:meth:`GroundTruthCase.transforms_at`).

:func:`symmetric_figure` draws the figure (math coordinates, y up, read back as an SVG):

* a torso capsule (the root), an oval head on it;
* each arm an upper-arm capsule and a forearm capsule (a chain), the right hand holding a sword
  (a long thin symmetric blade);
* each leg a thigh and a shin capsule;
* a ground-shadow ellipse under the feet, its own root (it slides and tilts a little).

:func:`turn_cases` makes seeded cases: every joint turns by ``±[min, max]`` degrees (default
8-30), the figure takes a global turn of up to ±10° and a shift, the shadow a tilt of up to ±6°
and a slide; then the deformed key is scrambled as every ground-truth case
(:func:`toonrig.core.testing.groundtruth.make_case`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..config import DEFAULT_CONFIG, Config
from ..drawing import Drawing
from ..geometry import Array, rigid
from .drawings import SILHOUETTE_STYLE, _catmull_rom, _document
from .groundtruth import GroundTruthCase, Skeleton, make_case

#: Parts of :func:`symmetric_figure`: name, parent (-1: root), joint (math coordinates, y up).
PARTS: tuple[tuple[str, int, tuple[float, float]], ...] = (
    ("torso", -1, (0.0, 40.0)),
    ("head", 0, (0.0, 70.0)),
    ("upper-arm-l", 0, (-12.0, 64.0)),
    ("forearm-l", 2, (-28.0, 44.0)),
    ("upper-arm-r", 0, (12.0, 64.0)),
    ("forearm-r", 4, (28.0, 44.0)),
    ("sword", 5, (40.0, 26.0)),
    ("thigh-l", 0, (-7.0, 16.0)),
    ("shin-l", 7, (-9.0, -8.0)),
    ("thigh-r", 0, (7.0, 16.0)),
    ("shin-r", 9, (9.0, -8.0)),
    ("shadow", -1, (0.0, -36.0)),
)


def capsule(a: ArrayLike, b: ArrayLike, radius: float, n_side: int = 3, n_cap: int = 4) -> Array:
    """Outline points ``(k, 2)`` of a capsule (a stadium) from ``a`` to ``b``: symmetric end to
    end and side to side."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    axis = b - a
    length = float(np.linalg.norm(axis))
    u = axis / length
    v = np.array([-u[1], u[0]])
    pts = []
    for s in np.linspace(0.0, 1.0, n_side + 2)[1:-1]:
        pts.append(a + s * axis - radius * v)
    for k in range(n_cap + 1):
        phi = -0.5 * np.pi + np.pi * k / n_cap
        pts.append(b + radius * (np.cos(phi) * u + np.sin(phi) * v))
    for s in np.linspace(1.0, 0.0, n_side + 2)[1:-1]:
        pts.append(a + s * axis + radius * v)
    for k in range(n_cap + 1):
        phi = 0.5 * np.pi + np.pi * k / n_cap
        pts.append(a + radius * (np.cos(phi) * u + np.sin(phi) * v))
    return np.asarray(pts)


def ellipse(centre: ArrayLike, rx: float, ry: float, angle_deg: float = 0.0, n: int = 12) -> Array:
    """Outline points ``(n, 2)`` of an ellipse turned by ``angle_deg``."""
    phi = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    pts = np.stack([rx * np.cos(phi), ry * np.sin(phi)], 1)
    a = np.radians(angle_deg)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return pts @ rot.T + np.asarray(centre, dtype=np.float64)


def blade(hilt: ArrayLike, tip: ArrayLike, width: float) -> Array:
    """Outline points of a sword: a long thin diamond-ended blade, symmetric end to end."""
    hilt, tip = np.asarray(hilt, dtype=np.float64), np.asarray(tip, dtype=np.float64)
    axis = tip - hilt
    u = axis / np.linalg.norm(axis)
    v = np.array([-u[1], u[0]])
    h = 0.5 * width
    return np.array([hilt - 2 * h * u, hilt + 0.1 * axis - h * v, hilt + 0.5 * axis - h * v,
                     hilt + 0.9 * axis - h * v, tip + 2 * h * u, hilt + 0.9 * axis + h * v,
                     hilt + 0.5 * axis + h * v, hilt + 0.1 * axis + h * v])


def _outlines() -> list[Array]:
    """One closed outline per part of :data:`PARTS`, in that order."""
    return [
        capsule((0.0, 16.0), (0.0, 64.0), 9.0),             # torso
        ellipse((0.0, 80.0), 9.0, 11.0),                    # head
        capsule((-12.0, 64.0), (-28.0, 44.0), 3.5),         # upper arm l
        capsule((-28.0, 44.0), (-34.0, 22.0), 3.0),         # forearm l
        capsule((12.0, 64.0), (28.0, 44.0), 3.5),           # upper arm r
        capsule((28.0, 44.0), (40.0, 26.0), 3.0),           # forearm r
        blade((40.0, 26.0), (74.0, 58.0), 2.4),             # sword
        capsule((-7.0, 16.0), (-9.0, -8.0), 4.0),           # thigh l
        capsule((-9.0, -8.0), (-10.0, -32.0), 3.5),         # shin l
        capsule((7.0, 16.0), (9.0, -8.0), 4.0),             # thigh r
        capsule((9.0, -8.0), (10.0, -32.0), 3.5),           # shin r
        ellipse((0.0, -38.0), 26.0, 4.0),                   # ground shadow
    ]


def symmetric_figure(config: Config = DEFAULT_CONFIG) -> tuple[Drawing, Skeleton]:
    """The figure and its true skeleton (see the module docstring).

    Returns
    -------
    drawing : Drawing
        One closed path per part, in :data:`PARTS` order.
    skeleton : Skeleton
        Part of each curve, parents and joints (SVG user space: y down).
    """
    paths = [(_catmull_rom(pts, True), True, SILHOUETTE_STYLE) for pts in _outlines()]
    drawing = _document(paths, "symmetric", config)
    parts = np.asarray(drawing.curve_element, dtype=np.int64)
    # the reader's user space is the document's: y flipped as _document writes it
    joints = np.array([[x, -y] for _, _, (x, y) in PARTS])
    skeleton = Skeleton(parts=parts, parent=np.array([p for _, p, _ in PARTS], np.int64),
                        joint=joints, names=tuple(name for name, _, _ in PARTS))
    return drawing, skeleton


def turn_case(seed: int, *, min_deg: float = 8.0, max_deg: float = 30.0,
              config: Config = DEFAULT_CONFIG) -> GroundTruthCase:
    """One seeded case of :func:`symmetric_figure` under small turns (module docstring)."""
    drawing, skeleton = symmetric_figure(config)
    rng = np.random.default_rng(seed)
    n = skeleton.parent.shape[0]
    angles = rng.uniform(min_deg, max_deg, n) * rng.choice([-1.0, 1.0], n)
    shadow = n - 1
    angles[skeleton.parent < 0] = 0.0
    angles[shadow] = rng.uniform(-6.0, 6.0)
    # the shadow is a root: its own small tilt about its centre (its joint), then the global
    # motion; the global turn stays small so the shadow does not stand up
    theta = np.radians(rng.uniform(-10.0, 10.0))
    shift = rng.uniform(-8.0, 8.0, 2)
    pivot = 0.5 * (drawing.bbox()[:2] + drawing.bbox()[2:])
    return make_case(drawing, seed=seed, skeleton=skeleton, angles_deg=angles,
                     global_motion=rigid(theta, shift, pivot=pivot), skin_radius=0.0,
                     config=config, name=f"symmetric#{seed}")


def turn_cases(seeds: tuple[int, ...] = (0, 1, 2, 3), config: Config = DEFAULT_CONFIG
               ) -> list[GroundTruthCase]:
    """:func:`turn_case` for each seed."""
    return [turn_case(seed, config=config) for seed in seeds]


def _polygon(points: Array) -> Array:
    """Straight cubics ``(k, 4, 2)`` round a closed polygon ``(k, 2)``."""
    pts = np.asarray(points, dtype=np.float64)
    nxt = np.roll(pts, -1, 0)
    return np.stack([pts, pts + (nxt - pts) / 3.0, pts + 2.0 * (nxt - pts) / 3.0, nxt], 1)


def _bar(a: tuple[float, float], b: tuple[float, float], width: float) -> Array:
    """A rectangle of ``width`` from ``a`` to ``b`` (a lamp's post or arm)."""
    pa, pb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    u = (pb - pa) / np.linalg.norm(pb - pa)
    v = np.array([-u[1], u[0]]) * 0.5 * width
    return _polygon(np.array([pa - v, pb - v, pb + v, pa + v]))


def lamp_case(angles_deg: tuple[float, ...] = (0.0, 12.0, -30.0, 35.0, -25.0),
              config: Config = DEFAULT_CONFIG) -> GroundTruthCase:
    """A desk lamp as a chain of rigid cut-out parts (base, post, lower arm, upper arm, shade),
    each part one closed path touching the next; every joint turns by ``angles_deg`` and the
    lamp slides sideways. The parts are rigid in both keys (no blending in the truth), so every
    in-between's parts must be rigid too."""
    outlines = [_polygon(np.array([(-20, 0), (20, 0), (14, 6), (-14, 6)], dtype=np.float64)),
                _bar((0, 4), (0, 40), 4.0), _bar((0, 38), (26, 60), 3.5),
                _bar((25, 60), (50, 46), 3.0),
                _polygon(np.array([(48, 48), (62, 44), (58, 30), (44, 36)], dtype=np.float64))]
    drawing = _document([(c, True, SILHOUETTE_STYLE) for c in outlines], "lamp", config)
    joints = np.array([[0, 2], [0, 5], [0, 39], [25, 60], [49, 47]], dtype=np.float64) * [1, -1]
    skeleton = Skeleton(parts=np.asarray(drawing.curve_element, dtype=np.int64),
                        parent=np.array([-1, 0, 1, 2, 3], np.int64), joint=joints,
                        names=("base", "post", "lower-arm", "upper-arm", "shade"))
    return make_case(drawing, seed=0, skeleton=skeleton, angles_deg=np.asarray(angles_deg),
                     global_motion=rigid(0.0, np.array([6.0, 0.0])), skin_radius=0.0,
                     config=config, name="lamp")


def rigidity_error(curves: Array, posed: Array, element: NDArray[np.int64]) -> Array:
    """Per element, the largest change of a distance between two of its control points
    ``(E,)``: 0 for an element moved rigidly."""
    element = np.asarray(element, dtype=np.int64)
    out = np.zeros(int(element.max()) + 1 if element.size else 0)
    for e in np.unique(element).tolist():
        a = np.asarray(curves)[element == e].reshape(-1, 2)
        b = np.asarray(posed)[element == e].reshape(-1, 2)
        da = np.linalg.norm(a[:, None] - a[None], axis=-1)
        db = np.linalg.norm(b[:, None] - b[None], axis=-1)
        out[e] = float(np.abs(da - db).max())
    return out
