"""In-betweens that turn the right way: symmetric parts under small turns (issue 12, item 5).

Run from a checkout (after ``pip install -e '.[test,bench]'``)::

    python benchmarks/turns.py                          # tuning AND held-out seeds
    python benchmarks/turns.py --split held-out --set child_flip_tolerance=-1

Cases come from :func:`toonrig.core.testing.turns.turn_case`: a cut-out figure made only of
symmetric parts (capsule limbs, an oval head, a sword, a ground-shadow ellipse), every joint
turned by 8-30°. Such parts fit end for end as well as the right way round, so t = 1 alone
cannot tell a good rig from one that swings the sword through horizontal; this benchmark
measures the **in-between**. Per case, over the reference samples of the drawn frames
(``rig.frame(t)``, handle tree included): ``t1@2%`` and ``half@2%`` — share within 2 % of the
diagonal of the true position at t = 1 and t = ½; ``t1`` and ``half`` — mean distance, % of the
diagonal; ``wrong`` — parts whose majority handle turns more than 90° away from the part's true
turn (end for end). Seeds 0-3 are the tuning set, 100-103 held out.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from toonrig.core.config import Config
from toonrig.core.geometry import bezier_points, diagonal, rotation_angle
from toonrig.core.rig import build_rig
from toonrig.core.solver import solve
from toonrig.core.testing.groundtruth import GroundTruthCase
from toonrig.core.testing.turns import turn_case

sys.path.insert(0, str(Path(__file__).resolve().parent))
from quality import parse_sets  # noqa: E402

SEEDS = {"tuning": (0, 1, 2, 3), "held-out": (100, 101, 102, 103)}
KEYS = ("t1@2%", "half@2%", "t1", "half", "wrong", "seconds")


def evaluate(case: GroundTruthCase, config: Config) -> dict[str, float | str]:
    """The metrics of one case (module docstring)."""
    start = time.process_time()
    result = solve(case.reference, case.deformed, config)
    assert result is not None
    rig = build_rig(case.reference, case.deformed, result, config)
    seconds = time.process_time() - start
    s = result.ref_samples
    diag = diagonal(case.reference.curves)
    row: dict[str, float | str] = {"case": case.name, "handles": float(result.n_handles),
                                   "seconds": seconds}
    for t, key in ((1.0, "t1"), (0.5, "half")):
        true = case.true_positions(s.xy, s.curve, t)
        drawn = bezier_points(rig.frame(t)[s.curve], s.t[:, None])[:, 0]
        d = np.linalg.norm(drawn - true, axis=1)
        row[f"{key}@2%"] = float(np.mean(d < 0.02 * diag))
        row[key] = 100.0 * float(d.mean() / diag)
    parts = case.true_parts(s.curve)
    truth = rotation_angle(case.transforms_at(1.0))
    solved = rotation_angle(result.handles)
    wrong = 0
    for part in range(case.n_parts):
        mine = result.ref_labels[parts == part]
        if mine.size == 0:
            continue
        h = int(np.bincount(mine).argmax())
        if abs(np.angle(np.exp(1j * (solved[h] - truth[part])))) > 0.5 * np.pi:
            wrong += 1
    row["wrong"] = float(wrong)
    return row


def run(split: str, config: Config, verbose: bool) -> dict[str, float]:
    """Mean metrics over one set's cases."""
    rows = []
    for seed in SEEDS[split]:
        row = evaluate(turn_case(seed, config=config), config)
        rows.append(row)
        if verbose:
            print(f"| {split} | {row['case']} | {row['handles']:.0f} | "
                  + " | ".join(f"{row[k]:.3f}" for k in KEYS) + " |", flush=True)
    return {k: float(np.mean([r[k] for r in rows])) for k in KEYS}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", choices=("tuning", "held-out", "both"), default="both")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--quiet", action="store_true", help="means only")
    args = parser.parse_args(argv)
    config = Config(**parse_sets(args.set))
    splits = ("held-out", "tuning") if args.split == "both" else (args.split,)
    if not args.quiet:
        print("| set | case | handles | " + " | ".join(KEYS) + " |")
        print("|---" * (3 + len(KEYS)) + "|")
    means = {split: run(split, config, not args.quiet) for split in splits}
    print("\nmean over cases (seconds: CPU, inflated under load)")
    print("| set | " + " | ".join(KEYS) + " |")
    print("|---" * (1 + len(KEYS)) + "|")
    for split, mean in means.items():
        print(f"| {split} | " + " | ".join(f"{mean[k]:.3f}" for k in KEYS) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
