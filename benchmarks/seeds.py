"""How much the rig depends on the solver's seed: the spread over seeds on every benchmark set.

Run::

    python benchmarks/seeds.py [--seeds 0-7] [--sets examples,kenney,quality,soft]
                               [--set NAME=VALUE] [--json FILE]

Each case (a key-frame pair with its true motion) is solved once per seed (``Config.seed``),
everything else equal. Per case the table gives the handle counts over the seeds, the share of
reference samples their handle places within 2 % of the diagonal of their true position (min /
median / max over the seeds) and the largest distance between the rigs' control points of two
seeds, at t = 1 and at the t = ½ in-between, in % of the reference diagonal (0: every seed
gives the same drawing). The sets: ``examples`` (the bundled pairs), ``kenney`` (idle → cheer,
walk, zombie of ``../shared/data``, skipped when absent), ``quality`` (the 24 cut-out cases of
``quality.py``) and ``soft`` (``soft.py``'s held-out cases).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from toonrig.core.config import Config
from toonrig.core.drawing import Drawing
from toonrig.core.geometry import apply, compose, diagonal, invert
from toonrig.core.rig import build_rig
from toonrig.core.solver import solve
from toonrig.core.svg import read_svg

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

#: Kenney pairs: idle -> cheer, walk (two walk cells), zombie idle -> cheer.
KENNEY_PAIRS = (("player_r0c0", "player_r0c7"), ("player_r1c0", "player_r1c1"),
                ("zombie_r0c0", "zombie_r0c7"))


@dataclass(frozen=True)
class Case:
    """A pair and ``truth(result) -> (n, 2)`` true t = 1 positions of its reference samples."""

    name: str
    reference: Drawing
    deformed: Drawing
    truth: Callable


def examples(config: Config) -> Iterator[Case]:
    from examples import generator, part_motions

    from toonrig.core.testing.groundtruth import skeleton_from_groups
    from toonrig.resources import example_pairs

    gen = generator()
    for name, (ref_path, def_path) in example_pairs().items():
        ref = read_svg(ref_path, config)
        skeleton = skeleton_from_groups(ref)
        labels = [n.removeprefix("part-") for n in skeleton.names]
        full = part_motions(gen, name, 1.0)

        def truth(result, skeleton=skeleton, labels=labels, full=full):
            s = result.ref_samples
            part = skeleton.parts[s.curve]
            out = np.empty_like(s.xy)
            for k, label in enumerate(labels):
                out[part == k] = apply(full[label], s.xy[part == k])
            return out

        yield Case(name, ref, read_svg(def_path, config), truth)


def kenney(config: Config, data: Path) -> Iterator[Case]:
    from kenney import matrices, part_of_elements

    for a, b in KENNEY_PAIRS:
        character = a.split("_")[0]
        gt_file = data / f"{character}_parts_gt.json"
        if not (gt_file.is_file() and (data / f"{a}.svg").is_file()):
            continue
        gt = json.loads(gt_file.read_text())
        ref = read_svg(data / f"{a}.svg", config)
        ma, mb = matrices(gt[f"{a}.svg"]), matrices(gt[f"{b}.svg"])
        names = np.array(part_of_elements(ref))

        def truth(result, ref=ref, ma=ma, mb=mb, names=names):
            s = result.ref_samples
            parts = names[ref.curve_element[s.curve]]
            out = np.empty_like(s.xy)
            for part in np.unique(parts):
                m = parts == part
                out[m] = apply(compose(mb[part], invert(ma[part])), s.xy[m])
            return out

        yield Case(f"{a}->{b}", ref, read_svg(data / f"{b}.svg", config), truth)


def quality(config: Config) -> Iterator[Case]:
    from toonrig.core.testing.groundtruth import cases
    from toonrig.resources import example_pairs

    refs = [read_svg(ref, config) for ref, _ in example_pairs().values()]
    for case in cases(24, seed=0, config=config, references=refs):
        yield Case(case.name, case.reference, case.deformed,
                   lambda r, c=case: c.true_positions(r.ref_samples.xy, r.ref_samples.curve))


def soft(config: Config, data: Path) -> Iterator[Case]:
    from soft import soft_cases

    for case in soft_cases("held-out", config, data):
        yield Case(case.name, case.reference, case.deformed,
                   lambda r, c=case: c.points_at(r.ref_samples.curve, r.ref_samples.t, 1.0))


def one_seed(case: Case, config: Config) -> dict:
    """Handles, within 2 % by handle, control points at t = 1 and ½, CPU seconds."""
    start = time.process_time()
    result = solve(case.reference, case.deformed, config)
    assert result is not None
    rig = build_rig(case.reference, case.deformed, result, config)
    cpu = time.process_time() - start
    s = result.ref_samples
    h = result.handles[result.ref_labels]
    by_handle = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
    tol = 0.02 * diagonal(case.reference.curves)
    within = float(np.mean(np.linalg.norm(by_handle - case.truth(result), axis=1) < tol))
    return {"handles": result.n_handles, "within": within, "cpu": cpu,
            "t1": rig.frame(1.0), "half": rig.frame(0.5)}


def spread(case: Case, config: Config, seeds: list[int]) -> dict:
    """One row of the table: the case over every seed."""
    runs = [one_seed(case, config.replace(seed=s)) for s in seeds]
    diag = diagonal(case.reference.curves)

    def apart(key: str) -> float:
        stack = np.stack([r[key].reshape(-1, 2) for r in runs])  # (seeds, points, 2)
        lo, hi = stack.min(0), stack.max(0)  # per point: the box of its seeds' positions
        return 100 * float(np.max(np.linalg.norm(hi - lo, axis=1))) / diag

    within = [r["within"] for r in runs]
    return {"case": case.name, "handles": sorted({r["handles"] for r in runs}),
            "within_min": min(within), "within_median": float(np.median(within)),
            "within_max": max(within), "apart_t1": apart("t1"), "apart_half": apart("half"),
            "identical": all(np.array_equal(runs[0]["t1"], r["t1"]) for r in runs),
            "cpu": float(np.mean([r["cpu"] for r in runs]))}


def seed_list(text: str) -> list[int]:
    """``"0-7"`` or ``"0,2,5"``."""
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(x) for x in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-7", help="e.g. 0-7 or 0,3")
    parser.add_argument("--sets", default="examples,kenney,quality,soft")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--data", type=Path,
                        default=HERE.parent.parent / "shared" / "data"
                        / "kenney_platformer_characters")
    parser.add_argument("--json", help="also write the rows to this JSON file")
    args = parser.parse_args(argv)
    from quality import parse_sets

    config = Config(**parse_sets(args.set))
    seeds = seed_list(args.seeds)
    makers = {"examples": lambda: examples(config), "kenney": lambda: kenney(config, args.data),
              "quality": lambda: quality(config), "soft": lambda: soft(config, args.data)}
    print(f"seeds {args.seeds}; within 2 % by handle; apart = largest control-point distance "
          "between two seeds, % of the diagonal")
    print("| set | case | handles | within min / median / max | apart t=1 | apart t=½ | "
          "CPU s/seed |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for name in args.sets.split(","):
        for case in makers[name]():
            row = {"set": name, **spread(case, config, seeds)}
            rows.append(row)
            handles = "–".join(str(h) for h in (row["handles"][0], row["handles"][-1]))
            if len(row["handles"]) == 1:
                handles = str(row["handles"][0])
            print(f"| {name} | {row['case']} | {handles} | {row['within_min']:.3f} / "
                  f"{row['within_median']:.3f} / {row['within_max']:.3f} | "
                  f"{row['apart_t1']:.1f} | {row['apart_half']:.1f} | {row['cpu']:.1f} |",
                  flush=True)
    for name in args.sets.split(","):
        mine = [r for r in rows if r["set"] == name]
        if mine:
            print(f"| **{name}** | {len(mine)} cases, {sum(r['identical'] for r in mine)} "
                  f"identical over seeds | | {min(r['within_min'] for r in mine):.3f} / "
                  f"{np.median([r['within_median'] for r in mine]):.3f} / "
                  f"{max(r['within_max'] for r in mine):.3f} | "
                  f"{max(r['apart_t1'] for r in mine):.1f} | "
                  f"{max(r['apart_half'] for r in mine):.1f} | "
                  f"{np.mean([r['cpu'] for r in mine]):.1f} |")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"seeds": seeds, "config": config.to_dict(), "rows": rows}, handle,
                      indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
