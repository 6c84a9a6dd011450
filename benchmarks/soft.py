"""Soft articulated benchmark: parts that cut across curves, bent at soft joints (issue 12).

Run from a checkout (after ``pip install -e '.[test,bench]'``)::

    python benchmarks/soft.py                      # tuning AND held-out sets, solver seed 0
    python benchmarks/soft.py --split held-out --solver-seeds 0-7
    python benchmarks/soft.py --set curve_level_clusters=1

Cases come from :func:`toonrig.core.testing.soft.make_soft_case` over drawings of three styles
(single-outline silhouettes, long-stroke line art, cut-out sprites). Two disjoint sets:

* **tuning** — the drawings and case seeds used to choose defaults;
* **held-out** — other drawings (other proportions, other shapes) and other case seeds, never
  looked at while tuning. Its numbers are the headline.

Per case, over the reference samples: ``skin@2%`` — share of the drawn posed curves
(``rig.frame(1)``, what the user sees) within 2 % of the diagonal of the exact deformed drawing
at the sample's ``(curve, t)``; ``handle@2%`` — the same for the sample's handle alone; ``ARI`` —
adjusted Rand index of the handle labels against the true parts; ``half`` — mean distance of
``rig.frame(0.5)`` (handle tree included) to the true half-way pose, % of the diagonal;
``qp_fail`` — 1 when the weights QP failed and fell back to one-hot weights. With several
``--solver-seeds`` the means are given with their spread (min-max over the seeds).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from toonrig.core.config import Config
from toonrig.core.drawing import Drawing
from toonrig.core.geometry import bezier_points, diagonal
from toonrig.core.rig import build_rig
from toonrig.core.solver import solve
from toonrig.core.testing import drawings as dr
from toonrig.core.testing.soft import SoftCase, make_soft_case

sys.path.insert(0, str(Path(__file__).resolve().parent))
from quality import adjusted_rand_index, parse_sets  # noqa: E402

#: Kenney's sprites (third-party, not shipped; see benchmarks/kenney.py): held-out cut-outs.
KENNEY = Path(__file__).resolve().parents[2] / "shared" / "data" / "kenney_platformer_characters"

#: Case seeds of each set (the solver's own seed is separate: --solver-seeds).
SEEDS = {"tuning": (0, 1, 2), "held-out": (100, 101, 102)}


def _bundled(name: str, config: Config):
    from toonrig.core.svg import read_svg
    from toonrig.resources import example_pairs

    return read_svg(example_pairs()[name][0], config)


def soft_drawings(split: str, config: Config) -> list[tuple[str, Drawing]]:
    """``(style, Drawing)`` of the generated (not cut-out) drawings of one set; the many-key
    benchmark (``keys.py``) poses the same ones."""
    if split == "tuning":
        return [("silhouette", dr.hand(config=config)),
                ("silhouette", dr.limb(config=config)),
                ("line art", dr.stick_figure(config=config))]
    return [("silhouette", dr.hand(fingers=3, palm=(34.0, 36.0), lengths=(24.0, 30.0, 27.0),
                                   spread=14.0, thumb=(20.0, 150.0), name="mitten",
                                   config=config)),
            ("silhouette", dr.limb(joints=((0, 0), (30, -8), (58, 4), (72, 0)),
                                   widths=(8.0, 6.0, 5.0, 7.0), name="arm", config=config)),
            ("line art", dr.plant(config=config)),
            ("line art", dr.stick_figure(torso=40.0, arm=(22.0, 20.0), leg=(26.0, 24.0),
                                         arm_angles=(-30.0, 10.0), leg_angles=(-110.0, -70.0),
                                         head=9.0, name="kid", config=config))]


def drawings(split: str, config: Config, kenney: Path = KENNEY) -> list[tuple[str, object]]:
    """``(style, Drawing)`` of one set."""
    if split == "tuning":
        return [*soft_drawings("tuning", config), ("cut-out", _bundled("person", config))]
    out = [*soft_drawings("held-out", config), ("cut-out", _bundled("fish", config))]
    zombie = kenney / "zombie_r0c0.svg"
    if zombie.is_file():
        from toonrig.core.svg import read_svg

        out.append(("cut-out", read_svg(zombie, config)))
    return out


def soft_cases(split: str, config: Config, kenney: Path = KENNEY) -> list[SoftCase]:
    """Every case of one set."""
    return [make_soft_case(drawing, seed, style=style, config=config)
            for style, drawing in drawings(split, config, kenney) for seed in SEEDS[split]]


def evaluate(case: SoftCase, config: Config) -> dict[str, float | str]:
    """All metrics of one case."""
    start = time.perf_counter()
    result = solve(case.reference, case.deformed, config)
    assert result is not None
    rig = build_rig(case.reference, case.deformed, result, config)
    seconds = time.perf_counter() - start
    s = result.ref_samples
    diag = diagonal(case.reference.curves)
    tol = 0.02 * diag
    true1 = case.points_at(s.curve, s.t, 1.0)
    true_half = case.points_at(s.curve, s.t, 0.5)

    def drawn(t: float):
        return bezier_points(rig.frame(t)[s.curve], s.t[:, None])[:, 0]

    h = result.handles[result.ref_labels]
    by_handle = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
    return {
        "case": case.name, "style": case.style, "parts": case.n_parts,
        "handles": result.n_handles, "samples": len(s), "seconds": seconds,
        "skin@2%": float(np.mean(np.linalg.norm(drawn(1.0) - true1, axis=1) < tol)),
        "handle@2%": float(np.mean(np.linalg.norm(by_handle - true1, axis=1) < tol)),
        "ARI": adjusted_rand_index(result.ref_labels, case.parts_of(s.xy)),
        "half": 100 * float(np.mean(np.linalg.norm(drawn(0.5) - true_half, axis=1)) / diag),
        "qp_fail": float(any("did not solve" in w for w in rig.warnings)),
    }


KEYS = ("skin@2%", "handle@2%", "ARI", "half", "qp_fail", "seconds")


def seed_list(text: str) -> list[int]:
    """``"0-7"`` or ``"0,2,5"``."""
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(x) for x in text.split(",")]


def run(split: str, config: Config, solver_seeds: list[int], verbose: bool,
        kenney: Path = KENNEY) -> dict:
    """Rows and means of one set, per solver seed; printed as a Markdown table."""
    per_seed = []
    rows_all = []
    cases = soft_cases(split, config, kenney)
    for solver_seed in solver_seeds:
        cfg = config.replace(seed=solver_seed)
        rows = []
        for case in cases:
            row = evaluate(case, cfg)
            rows.append(row)
            row["solver_seed"] = solver_seed
            if verbose:
                cells = " | ".join(f"{row[k]:.3f}" for k in KEYS)
                print(f"| {split} | {row['case']} | {row['style']} | {row['parts']} | "
                      f"{row['handles']} | {solver_seed} | {cells} |", flush=True)
        rows_all += rows
        per_seed.append({k: float(np.mean([r[k] for r in rows])) for k in KEYS})
    mean = {k: float(np.mean([m[k] for m in per_seed])) for k in KEYS}
    spread = {k: (min(m[k] for m in per_seed), max(m[k] for m in per_seed)) for k in KEYS}
    styles = sorted({r["style"] for r in rows_all})
    by_style = {st: {k: float(np.mean([r[k] for r in rows_all if r["style"] == st]))
                     for k in KEYS} for st in styles}
    return {"split": split, "cases": len(cases), "mean": mean, "spread": spread,
            "by_style": by_style, "rows": rows_all}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", choices=("tuning", "held-out", "both"), default="both")
    parser.add_argument("--solver-seeds", default="0", help="e.g. 0-7 or 0,3")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--kenney", type=Path, default=KENNEY,
                        help="folder of Kenney's sprites (a held-out cut-out; skipped if absent)")
    parser.add_argument("--quiet", action="store_true", help="means only")
    parser.add_argument("--json", help="also write everything to this JSON file")
    args = parser.parse_args(argv)
    config = Config(**parse_sets(args.set))
    splits = ("tuning", "held-out") if args.split == "both" else (args.split,)
    seeds = seed_list(args.solver_seeds)
    if not args.quiet:
        print("| set | case | style | parts | handles | solver seed | " + " | ".join(KEYS)
              + " |")
        print("|---" * (6 + len(KEYS)) + "|")
    out = [run(split, config, seeds, not args.quiet, args.kenney) for split in splits]
    print(f"\nsolver seeds {seeds}; mean over cases (min-max of the per-seed means)")
    print("| set | cases | " + " | ".join(KEYS) + " |")
    print("|---" * (2 + len(KEYS)) + "|")
    for res in out:
        cells = " | ".join(f"{res['mean'][k]:.3f} ({res['spread'][k][0]:.3f}-"
                           f"{res['spread'][k][1]:.3f})" for k in KEYS)
        print(f"| {res['split']} | {res['cases']} | {cells} |")
        for st, m in res["by_style"].items():
            print(f"| {res['split']}: {st} | | " + " | ".join(f"{m[k]:.3f}" for k in KEYS)
                  + " |")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"config": config.to_dict(), "sets": out}, handle, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
