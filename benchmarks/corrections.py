"""Corrections benchmark: 3 pins per wrongly matched part, taken from the ground truth.

Run from a checkout (after ``pip install -e '.[test,bench]'``)::

    python benchmarks/corrections.py --cases 24

For each case (``toonrig.core.testing.groundtruth.cases``) it solves without corrections and scores
every true motion group (parts that move identically merged, as in ``quality.py``): the share
of its reference samples that their handle places within 2 % of the diagonal of the truth. A
group under ``--wrong`` (default 0.8) is *wrongly matched*. For each such group three pins are
taken from the truth — three of its samples far apart, away from the soft joints (where the
truth is exactly the part's rigid motion), each pinned to its true deformed position — and the
case is solved again with those pins only (no setting changed). It prints the share within
2 % over all samples and over the wrong groups, before and after, and the seconds of each
solve (the second reuses the first: ``core/solver/reuse.py``; shared 2-core machine: compare
the two columns, not absolute numbers). ``--resolve-sizes 26 250 --kenney`` instead times the
re-solve after one pin from scratch and reusing.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from toonrig.core.config import Config, parse_setting
from toonrig.core.corrections import Corrections, Pin
from toonrig.core.geometry import apply, diagonal
from toonrig.core.solver import solve
from toonrig.core.testing.groundtruth import cases


def motion_groups(case) -> np.ndarray:
    """True part -> motion group (parts that move identically share one)."""
    key = np.round(case.part_transforms.reshape(case.n_parts, -1), 6)
    _, group = np.unique(key, axis=0, return_inverse=True)
    return group.ravel()


def within(result, case) -> np.ndarray:
    """``(n,)`` bool: the sample's handle puts it within 2 % of the diagonal of the truth."""
    s = result.ref_samples
    h = result.handles[result.ref_labels]
    moved = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
    true = case.true_positions(s.xy, s.curve)
    return np.linalg.norm(moved - true, axis=1) < 0.02 * diagonal(case.reference.curves)


def truth_pins(case, result, samples: np.ndarray, count: int = 3) -> list[Pin]:
    """``count`` pins on ``samples`` (far apart, where the truth is the part's rigid motion)."""
    s = result.ref_samples
    xy, true = s.xy[samples], case.true_positions(s.xy[samples], s.curve[samples])
    part = case.true_parts(s.curve[samples])
    rigid = np.array([apply(case.part_transforms[k], x) for k, x in zip(part, xy, strict=True)])
    tol = 1e-6 * diagonal(case.reference.curves)
    ok = np.flatnonzero(np.linalg.norm(rigid - true, axis=1) < tol)
    if ok.size == 0:
        ok = np.arange(samples.size)
    chosen = [int(ok[0])]
    while len(chosen) < min(count, ok.size):
        d = np.min(np.linalg.norm(xy[ok][:, None] - xy[chosen][None], axis=2), axis=1)
        chosen.append(int(ok[int(np.argmax(d))]))
    return [Pin(tuple(xy[k].tolist()), tuple(true[k].tolist())) for k in chosen]  # type: ignore[arg-type]


def run_case(case, config: Config, wrong: float) -> dict[str, object] | None:
    from toonrig.core.solver.reuse import Reuse

    box = Reuse()  # the re-solve with pins reuses the first solve, as the app's Re-solve does
    start = time.perf_counter()
    before = solve(case.reference, case.deformed, config, reuse=box)
    t_before = time.perf_counter() - start
    assert before is not None
    ok = within(before, case)
    groups = motion_groups(case)[case.true_parts(before.ref_samples.curve)]
    bad = [g for g in np.unique(groups) if (groups == g).sum() >= 6
           and ok[groups == g].mean() < wrong]
    if not bad:
        return None
    pins: list[Pin] = []
    for g in bad:
        pins += truth_pins(case, before, np.flatnonzero(groups == g))
    start = time.perf_counter()
    after = solve(case.reference, case.deformed, config, corrections=Corrections(pins=tuple(pins)),
                  reuse=box)
    t_after = time.perf_counter() - start
    assert after is not None
    ok2 = within(after, case)
    # the same samples (same config, same drawings): compare sample by sample
    mask = np.isin(groups, bad)
    return {"case": case.name, "wrong_parts": len(bad), "pins": len(pins),
            "all_before": float(ok.mean()), "all_after": float(ok2.mean()),
            "wrong_before": float(ok[mask].mean()), "wrong_after": float(ok2[mask].mean()),
            "parts_fixed": int(sum(ok2[groups == g].mean() >= wrong for g in bad)),
            "seconds_before": t_before, "seconds_after": t_after,
            "unsatisfied": len(after.unsatisfied)}


def resolve_times(sizes: list[int], config: Config, kenney: bool = False) -> int:
    """Seconds of a solve and of the re-solve after one pin (a reference sample pinned 3 units
    off where its handle put it), from scratch, reusing the first solve exactly
    (``resolve_iterations=0``) and warm (``core/solver/reuse.py``), same process, same load;
    whether the exact re-solve equals the one from scratch, and the share of reference samples
    the warm one places within 2 % of the diagonal of where the one from scratch does."""
    import sys as _sys
    from pathlib import Path

    from toonrig.core.solver.reuse import Reuse

    _sys.path.insert(0, str(Path(__file__).parent))
    from speed import synthetic_pair

    pairs = [(f"synthetic {n}", *synthetic_pair(n)) for n in sizes]
    if kenney:
        from toonrig.core.svg import read_svg

        here = Path(__file__).resolve().parent
        folder = next((up / "shared" / "data" / "kenney_platformer_characters"
                       for up in (here.parent.parent, here.parent.parent.parent)
                       if (up / "shared" / "data").is_dir()), here)
        if folder.is_dir():
            pairs.append(("Kenney idle -> cheer", read_svg(folder / "player_r0c0.svg", config),
                          read_svg(folder / "player_r0c7.svg", config)))
    import pickle

    print("| pair | curves | samples | solve s | re-solve after 1 pin: from scratch s | "
          "reusing, exact s | warm s | exact equal | warm within 2 % of exact | handles "
          "exact / warm | unsatisfied exact / warm |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")

    def timed(*args, **kwargs):
        wall, cpu = time.perf_counter(), time.process_time()
        result = solve(*args, **kwargs)
        assert result is not None
        return result, f"{time.process_time() - cpu:.2f} ({time.perf_counter() - wall:.2f})"

    for name, ref, dfm in pairs:
        box = Reuse()
        first, t0 = timed(ref, dfm, config, reuse=box)
        k = len(first.ref_samples) // 3
        x = first.ref_samples.xy[k]
        y = apply(first.handles[first.ref_labels[k]], x) + 3.0
        pins = Corrections(pins=(Pin(tuple(x.tolist()), tuple(y.tolist())),))  # type: ignore[arg-type]
        full, t1 = timed(ref, dfm, config, corrections=pins)
        exact_box, warm_box = (Reuse(pickle.loads(pickle.dumps(box.kept))) for _ in range(2))
        exact, t2 = timed(ref, dfm, config.replace(resolve_iterations=0), corrections=pins,
                          reuse=exact_box)
        warm, t3 = timed(ref, dfm, config, corrections=pins, reuse=warm_box)
        equal = all(np.array_equal(getattr(full, f), getattr(exact, f))
                    for f in ("handles", "ref_labels", "def_labels", "correspondence"))
        xy = full.ref_samples.xy
        here = [np.einsum("nij,nj->ni", r.handles[r.ref_labels][:, :, :2], xy)
                + r.handles[r.ref_labels][:, :, 2] for r in (full, warm)]
        close = float(np.mean(np.linalg.norm(here[0] - here[1], axis=1)
                              < 0.02 * diagonal(ref.curves)))
        print(f"| {name} | {ref.n_curves} | {len(first.ref_samples)} | {t0} | {t1} | {t2} | "
              f"{t3} | {equal} | {close:.3f} | {len(full.handles)} / {len(warm.handles)} | "
              f"{len(full.unsatisfied)} / {len(warm.unsatisfied)} |", flush=True)
    print("(CPU s, wall s in brackets; warm: Config.resolve_iterations last iterations from "
          "the first solve's end)")
    return 0


def make_cases(n: int, seed: int, config: Config, max_angle: float | None) -> list:
    """``groundtruth.cases``, or harder ones (3 parts moved by up to ``max_angle``)."""
    from toonrig.core.svg import read_svg
    from toonrig.core.testing.groundtruth import make_case, skeleton_from_groups
    from toonrig.resources import example_pairs

    refs = [read_svg(ref, config) for ref, _ in example_pairs().values()]
    if max_angle is None:
        return cases(n, seed=seed, config=config, references=refs)
    return [make_case(refs[i % len(refs)], seed=seed + i, max_angle_deg=max_angle, n_moving=3,
                      skeleton=skeleton_from_groups(refs[i % len(refs)]), config=config,
                      name=f"{refs[i % len(refs)].name}#{seed + i}") for i in range(n)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=24)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--wrong", type=float, default=0.8,
                        help="a part with fewer of its samples within 2 %% is wrong")
    parser.add_argument("--max-angle", type=float, default=None,
                        help="harder cases: every case moves 3 parts by up to this many degrees")
    parser.add_argument("--resolve-sizes", type=int, nargs="*", default=None, metavar="N",
                        help="instead: time a solve and the re-solve after one pin on "
                             "benchmarks/speed.py's synthetic N-curve pairs")
    parser.add_argument("--kenney", action="store_true",
                        help="with --resolve-sizes: also Kenney's idle -> cheer (../shared/data)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a setting, e.g. resolve_iterations=0 (the exact re-solve)")
    parser.add_argument("--json", help="also write the rows to this JSON file")
    args = parser.parse_args(argv)
    config = Config()
    for item in args.set:
        config = config.replace(**parse_setting(item))
    if args.resolve_sizes:
        return resolve_times(args.resolve_sizes, config, args.kenney)
    rows = []
    keys = ["wrong_parts", "pins", "parts_fixed", "all_before", "all_after", "wrong_before",
            "wrong_after", "seconds_before", "seconds_after", "unsatisfied"]
    print("| case | " + " | ".join(keys) + " |")
    print("|---" * (1 + len(keys)) + "|")
    scanned = 0
    for case in make_cases(args.cases, args.seed, config, args.max_angle):
        scanned += 1
        row = run_case(case, config, args.wrong)
        if row is None:
            print(f"| {case.name} | (every part right) |", flush=True)
            continue
        rows.append(row)
        print(f"| {row['case']} | " + " | ".join(
            f"{row[k]:.3f}" if isinstance(row[k], float) else str(row[k]) for k in keys) + " |",
            flush=True)
    if rows:
        mean = {k: float(np.mean([r[k] for r in rows])) for k in keys}  # type: ignore[misc]
        print("| **mean over cases with a wrong part** | " + " | ".join(
            f"**{mean[k]:.3f}**" for k in keys) + " |")
        print(f"{len(rows)} of {scanned} cases had a wrong part; "
              f"{sum(int(r['parts_fixed']) for r in rows)} of "  # type: ignore[call-overload]
              f"{sum(int(r['wrong_parts']) for r in rows)} wrong parts fixed by 3 pins each")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(rows, handle, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
