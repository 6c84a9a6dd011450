"""Where the soft cases lose (issue 12): one line per case, the loss split by cause.

Run from a checkout::

    python benchmarks/soft_diagnose.py --split held-out [--set NAME=VALUE] [--cases mitten#100]
    python benchmarks/soft_diagnose.py --split held-out --oracle-candidates

Per case, over the reference samples (all shares are of samples within 2 % of the diagonal
of their true t = 1 position):

* ``oracle`` — each sample placed by the best rigid fit (Kabsch on the exact answer) of its
  TRUE part: what one rigid handle per true part can reach;
* ``fitlab`` — the same with the SOLVER's labels: what its clustering could reach if every
  handle's transform were the best one for its samples (a handle spanning two true parts, or a
  boundary in the wrong place, lose here);
* ``corr`` — the matched deformed sample within 2 % of the true position (correspondence);
* ``handle`` / ``skin`` — the sample's own handle / the drawn (skinned) rig;
* ``purity`` — share of samples whose handle's majority true part is their own;
* ``split`` — true parts covered by more than one handle (over 10 % of the part each);
* ``half`` — t = ½ distance (% diag) and ``worst`` — the handle contributing most to it;
* ``ctx`` — the data term's shape contexts at the truth: mean L1 (0..2) between each
  reference sample's context and the deformed key's context at the sample's exact true t = 1
  position and tangent (a pure rigid motion scores about 0.05; ``descriptor_weight`` times
  this is what the true motion pays per sample);
* ``pool`` — share of samples whose cheapest initial candidate (Algorithm 3's pool, data
  cost eq. 4.3) places them within 2 %: what a labelling by data costs alone would reach;
* ``elastic`` / ``cover`` — share of the samples with an elastic target
  (``core/solver/elastic.py``, from the solved handles) whose target is within 2 %, and the
  share of samples that have one; ``handle`` on the same samples is ``hcover``.

``--oracle-candidates`` adds every true part's t = 1 motion to the initial pool: if the
scores barely move, the pool is not what loses (docs/solver.md, "The data term under
articulation").

``--energy`` prints, instead, whether the first forward graph cut (eqs. 4.1-4.5: the initial
pool, the true motions added) could pick the true parts: the energy of the labelling it finds,
the energy of the true parts labelled with their true motions, and the best cut with only the
true motions as labels. A cut below the truth says the energy, not the optimiser, prefers
another labelling (docs/solver.md, "Session 17").
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

import numpy as np

from toonrig.core.config import Config
from toonrig.core.geometry import bezier_points, diagonal
from toonrig.core.rig import build_rig
from toonrig.core.solver import candidates as cand
from toonrig.core.solver import elastic, solve, stages
from toonrig.core.solver.distance import build_field
from toonrig.core.solver.graphcut import CutProblem, Labelling, energy
from toonrig.core.solver.neighbors import context_strokes
from toonrig.core.solver.state import Setup, prepare

sys.path.insert(0, str(Path(__file__).resolve().parent))
from quality import adjusted_rand_index, parse_sets  # noqa: E402
from soft import soft_cases  # noqa: E402


def kabsch(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Best rotation + translation ``(2, 3)`` taking ``src`` to ``dst`` (least squares)."""
    a, b = src.mean(0), dst.mean(0)
    u, _, vt = np.linalg.svd((src - a).T @ (dst - b))
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    r = (u @ np.diag([1.0, d]) @ vt).T
    return np.hstack([r, (b - r @ a)[:, None]])


def fit_share(labels: np.ndarray, src: np.ndarray, dst: np.ndarray, tol: float) -> float:
    """Share of points within ``tol`` when every label group gets its own best rigid fit."""
    ok = np.zeros(len(src), bool)
    for lab in np.unique(labels):
        m = labels == lab
        tf = kabsch(src[m], dst[m]) if m.sum() >= 2 else np.hstack([np.eye(2),
                                                                   (dst[m] - src[m]).T])
        moved = src[m] @ tf[:, :2].T + tf[:, 2]
        ok[m] = np.linalg.norm(moved - dst[m], axis=1) < tol
    return float(ok.mean())


def true_motions(case, setup: Setup) -> cand.Candidates:
    """Each true part's t = 1 motion in solver units, as a candidate pool."""
    norm, out = setup.norm, []
    for m in case.transforms_at(1.0):
        a, b = m[:, :2], m[:, 2]
        out.append(np.hstack([a, (norm.scale * (a @ norm.origin + b - norm.origin))[:, None]]))
    return cand.from_matrices(np.stack(out))


@contextlib.contextmanager
def oracle_pool(case):
    """While active, the solver's initial pool also holds ``case``'s true part motions."""
    original = stages.initial_pool

    def with_truth(setup, config, rng, cancel):
        pool = original(setup, config, rng, cancel)
        return None if pool is None else cand.concat([pool, true_motions(case, setup)])

    stages.initial_pool = with_truth
    try:
        yield
    finally:
        stages.initial_pool = original


def truth_contexts(case, setup: Setup, config: Config) -> float:
    """Mean L1 between each reference sample's shape context and the deformed key's context at
    the sample's exact true t = 1 position and tangent (the ``ctx`` column)."""
    s, norm = setup.ref_samples, setup.norm
    eps = 1e-4
    where = norm.to_units(case.points_at(s.curve, s.t, 1.0))
    ahead = (case.points_at(s.curve, np.clip(s.t + eps, 0.0, 1.0), 1.0)
             - case.points_at(s.curve, np.clip(s.t - eps, 0.0, 1.0), 1.0))
    tangent = ahead / np.maximum(np.linalg.norm(ahead, axis=1, keepdims=True), 1e-12)
    deformed = case.deformed
    curves = norm.to_units(deformed.curves.reshape(-1, 2)).reshape(deformed.curves.shape)
    strokes = (context_strokes(curves, deformed.subpath_start,
                               deformed.subpath_closed & config.outline_contexts,
                               config.endpoint_tolerance) if config.stroke_contexts else None)
    near = np.argmin(((where[:, None, :] - setup.q[None]) ** 2).sum(-1), axis=1)
    xy, tangents = np.vstack([setup.q, where]), np.vstack([setup.u, tangent])
    sample_curve = np.concatenate([setup.def_samples.curve, setup.def_samples.curve[near]])
    field = build_field(curves, xy, tangents, config, strokes, sample_curve)
    m, total = setup.q.shape[0], xy.shape[0]
    own = setup.p_desc
    straight = np.abs(own - field.descriptors[m:total]).sum(1)
    reverse = np.abs(own - field.descriptors[total + m:]).sum(1)
    return float(np.minimum(straight, reverse).mean())


def pool_share(case, setup: Setup, config: Config, tol_units: float) -> float:
    """Share of reference samples whose cheapest initial candidate places them within
    ``tol_units`` of their true t = 1 position (the ``pool`` column)."""
    pool = stages.initial_pool(setup, config, np.random.default_rng(config.seed), None)
    costs = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config, None, setup.p_desc)
    best = pool.matrices()[np.argmin(costs, axis=1)]
    moved = np.einsum("nij,nj->ni", best[:, :, :2], setup.p) + best[:, :, 2]
    s = setup.ref_samples
    true1 = setup.norm.to_units(case.points_at(s.curve, s.t, 1.0))
    return float(np.mean(np.linalg.norm(moved - true1, axis=1) < tol_units))


def elastic_share(case, setup: Setup, config: Config, handles: np.ndarray,
                  labels: np.ndarray, tol_units: float) -> tuple[float, float, float]:
    """The ``elastic``, ``cover`` and ``hcover`` columns (module docstring)."""
    s = setup.ref_samples
    h = handles[labels]
    moved = setup.norm.to_units(np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2])
    ref, deformed, shortest, _ = stages.elastic_strokes(setup, config)
    goal = elastic.targets(setup.p, setup.q, ref, deformed, moved, config, shortest)
    true1 = setup.norm.to_units(case.points_at(s.curve, s.t, 1.0))
    have = ~np.isnan(goal[:, 0])
    if not have.any():
        return float("nan"), 0.0, float("nan")
    ok = np.linalg.norm(goal[have] - true1[have], axis=1) < tol_units
    by_handle = np.linalg.norm(moved[have] - true1[have], axis=1) < tol_units
    return float(ok.mean()), float(have.mean()), float(by_handle.mean())


def diagnose(case, config: Config, oracle: bool = False) -> dict:
    with oracle_pool(case) if oracle else contextlib.nullcontext():
        result = solve(case.reference, case.deformed, config)
        setup = prepare(case.reference, case.deformed, config)
        pool = pool_share(case, setup, config,
                          0.02 * diagonal(case.reference.curves) * setup.norm.scale)
    rig = build_rig(case.reference, case.deformed, result, config)
    s = result.ref_samples
    diag = diagonal(case.reference.curves)
    tol = 0.02 * diag
    true1 = case.points_at(s.curve, s.t, 1.0)
    half_true = case.points_at(s.curve, s.t, 0.5)
    parts = case.parts_of(s.xy)
    labels = result.ref_labels
    matched = result.def_samples.xy[result.correspondence]
    h = result.handles[labels]
    by_handle = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]

    def drawn(t: float) -> np.ndarray:
        return bezier_points(rig.frame(t)[s.curve], s.t[:, None])[:, 0]

    half_err = np.linalg.norm(drawn(0.5) - half_true, axis=1)
    purity = np.zeros(len(s), bool)
    for lab in np.unique(labels):
        m = labels == lab
        purity[m] = parts[m] == np.bincount(parts[m]).argmax()
    split = 0
    for p in np.unique(parts):
        m = parts == p
        counts = np.bincount(labels[m])
        split += int((counts > 0.1 * m.sum()).sum() > 1)
    contrib = {int(lab): float(half_err[labels == lab].sum()) for lab in np.unique(labels)}
    worst = max(contrib, key=lambda k: contrib[k])
    return {
        "case": case.name, "parts": case.n_parts, "handles": result.n_handles,
        "oracle": fit_share(parts, s.xy, true1, tol),
        "fitlab": fit_share(labels, s.xy, true1, tol),
        "corr": float(np.mean(np.linalg.norm(matched - true1, axis=1) < tol)),
        "handle": float(np.mean(np.linalg.norm(by_handle - true1, axis=1) < tol)),
        "skin": float(np.mean(np.linalg.norm(drawn(1.0) - true1, axis=1) < tol)),
        "ARI": adjusted_rand_index(labels, parts),
        "purity": float(purity.mean()), "split": split,
        "half": 100 * float(half_err.mean() / diag),
        "worst": f"h{worst}:{100 * contrib[worst] / diag / len(s):.1f}",
        "mirror": int(sum(np.linalg.det(m[:, :2]) < 0 for m in result.handles)),
        "ctx": truth_contexts(case, setup, config), "pool": pool,
        **dict(zip(("elastic", "cover", "hcover"), elastic_share(
            case, setup, config, result.handles, labels,
            0.02 * diag * setup.norm.scale), strict=True)),
    }


def first_cut_energy(case, config: Config) -> dict:
    """The ``--energy`` row of ``case`` (module docstring)."""
    setup = prepare(case.reference, case.deformed, config)
    pool = stages.initial_pool(setup, config, np.random.default_rng(config.seed), None)
    first_true = len(pool)
    pool = cand.concat([pool, true_motions(case, setup)])
    costs = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config, None,
                             setup.p_desc)
    weights = np.full(len(setup.ref_edges), config.smooth_weight)

    def cut(data: np.ndarray) -> Labelling:
        return CutProblem(data, setup.ref_edges, weights, config.label_cost,
                          config.gco_max_cycles, config.graphcut_backend, config.cut_shortlist,
                          config.cut_skip).solve()

    found, only_true = cut(costs), cut(costs[:, first_true:])
    labels = first_true + case.parts_of(setup.ref_samples.xy)
    n = len(labels)
    return {"case": case.name, "parts": case.n_parts, "labels": len(pool),
            "cut": found.energy,
            "truth": energy(costs, setup.ref_edges, weights, config.label_cost, labels),
            "true only": only_true.energy, "cut labels": int(np.unique(found.labels).size),
            "data cut": float(costs[np.arange(n), found.labels].mean()),
            "data truth": float(costs[np.arange(n), labels].mean())}


ENERGY_COLS = ("parts", "labels", "cut", "truth", "true only", "cut labels", "data cut",
               "data truth")


COLS = ("parts", "handles", "mirror", "oracle", "fitlab", "corr", "handle", "skin", "ARI",
        "purity", "split", "half", "worst", "ctx", "pool", "elastic", "cover", "hcover")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", choices=("tuning", "held-out"), default="tuning")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--cases", default="", help="comma-separated case names (default all)")
    parser.add_argument("--oracle-candidates", action="store_true",
                        help="add each true part's t = 1 motion to the initial candidate pool")
    parser.add_argument("--energy", action="store_true",
                        help="the first forward cut's energy against the true parts' instead")
    args = parser.parse_args(argv)
    config = Config(**parse_sets(args.set))
    wanted = {c for c in args.cases.split(",") if c}
    cols = ENERGY_COLS if args.energy else COLS
    print("| case | " + " | ".join(cols) + " |")
    print("|---" * (1 + len(cols)) + "|")
    rows = []
    for case in soft_cases(args.split, config):
        if wanted and case.name not in wanted:
            continue
        row = (first_cut_energy(case, config) if args.energy
               else diagnose(case, config, args.oracle_candidates))
        rows.append(row)
        cells = " | ".join(f"{row[k]:.3f}" if isinstance(row[k], float) else str(row[k])
                           for k in cols)
        print(f"| {row['case']} | {cells} |", flush=True)
    if rows:
        keys = [k for k in cols if isinstance(rows[0][k], float)]
        print("| mean | " + " | ".join(
            f"{np.nanmean([r[k] for r in rows]):.3f}" if k in keys else "" for k in cols) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
