"""Speed of the rig stages after the solver: weights QP, control weights, re-skinning, export.

Synthetic chains of ``n`` straight cubic curves (8 samples each) cut into ``H`` rigid parts,
plus every bundled example (solved once). Reports milliseconds per stage; re-skinning is the
per-mouse-move cost of posing (target: far under 16 ms, so the app can redraw at 60 fps).

    python benchmarks/skinning.py [--repeat 200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def chain(n_curves: int, n_handles: int, rng: np.random.Generator):
    """A random-walk polyline of ``n_curves`` cubics, ``n_handles`` parts, exact matches."""
    from toonrig.core.geometry import apply, bezier_derivative, bezier_points, rigid
    from toonrig.core.sampling import Samples
    from toonrig.core.solver.result import SolveResult

    pts = np.cumsum(rng.normal(size=(n_curves + 1, 2)) * 5, 0)
    a, b = pts[:-1], pts[1:]
    curves = np.stack([a, a + (b - a) / 3, a + 2 * (b - a) / 3, b], 1)
    t = np.tile(np.linspace(0, 1, 8), (n_curves, 1))
    xy = bezier_points(curves, t).reshape(-1, 2)
    d = bezier_derivative(curves, t).reshape(-1, 2)
    s = Samples(xy, d / np.linalg.norm(d, axis=1, keepdims=True),
                np.repeat(np.arange(n_curves), 8), t.ravel())
    labels = (np.arange(n_curves) * n_handles // n_curves)[s.curve]
    handles = rigid(rng.normal(size=n_handles) * 0.3, rng.normal(size=(n_handles, 2)) * 5)
    q = apply(handles[labels], xy)
    pivots = np.stack([xy[labels == h].mean(0) for h in range(n_handles)])
    res = SolveResult(s, Samples(q, s.tangent, s.curve, s.t), handles, pivots, labels, labels,
                      np.arange(len(s)), (0.0,), {})
    return curves, res


def clock(fn, *args, repeat: int = 1) -> tuple[float, object]:
    """Mean milliseconds per call of ``fn(*args)``, and its last result."""
    start = time.perf_counter()
    for _ in range(repeat):
        out = fn(*args)
    return (time.perf_counter() - start) / repeat * 1000.0, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=200)
    args = parser.parse_args()
    import cvxpy  # noqa: F401  (import cost is not part of the solve)

    from toonrig.core.config import Config
    from toonrig.core.geometry import rigid
    from toonrig.core.pose import Skinner
    from toonrig.core.weights import control_weights, solve_weights

    config = Config()
    rng = np.random.default_rng(0)
    print(f"{'case':24s} {'samples':>8s} {'H':>3s} {'QP ms':>8s} {'ctrl ms':>8s} {'skin ms':>8s}")
    for n_curves, n_handles in ((26, 5), (250, 10), (700, 15)):
        curves, res = chain(n_curves, n_handles, rng)
        t_qp, w = clock(solve_weights, res, curves, config)
        t_cw, cw = clock(control_weights, res.ref_samples, w, curves, config, repeat=5)
        pose = rigid(rng.normal(size=n_handles), rng.normal(size=(n_handles, 2)))
        t_skin, _ = clock(Skinner(curves, cw).skin, pose, repeat=args.repeat)
        print(f"{f'chain {n_curves} curves':24s} {len(res.ref_samples):8d} {n_handles:3d} "
              f"{t_qp:8.1f} {t_cw:8.2f} {t_skin:8.3f}")

    from toonrig.core.rig import build_rig
    from toonrig.core.solver import solve
    from toonrig.core.svg import read_svg, svg_bytes
    from toonrig.resources import example_pairs

    print(f"\n{'example':24s} {'samples':>8s} {'H':>3s} {'rig ms':>8s} {'svg ms':>8s} "
          f"{'skin ms':>8s}")
    for name, (ref_path, def_path) in example_pairs().items():
        ref, de = read_svg(ref_path), read_svg(def_path)
        res = solve(ref, de, config)
        t_build, rig = clock(build_rig, ref, de, res, config)
        pose = rig.solved_pose.at(0.5, rig.pivots)
        t_skin, _ = clock(rig.skinner.skin, pose.transforms, repeat=args.repeat)
        t_svg, _ = clock(svg_bytes, ref, rig.frame(0.5), config, repeat=5)
        print(f"{name:24s} {len(res.ref_samples):8d} {rig.n_handles:3d} {t_build:8.1f} "
              f"{t_svg:8.2f} {t_skin:8.3f}")


if __name__ == "__main__":
    main()
