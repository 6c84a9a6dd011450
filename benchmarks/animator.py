"""Issue 13's "measure and report": an animator's fixes with corrections only, counted.

Run from a checkout (``pip install -e '.[test,bench]'``; Kenney needs ../shared/data)::

    python benchmarks/animator.py [--only walk|kenney|legs]

Three cases, each solved once with default settings, then fixed with corrections only (no
setting changed), gesture by gesture as in the app's Corrections mode (Edit ▸ Corrections
Mode), each gesture counted as clicks (a click, a key press or a drag is one):

* **walk** (``benchmarks/walk.py``, drawn for this: the thesis's walk figure is not in the
  project) — the back arm, drawn behind the torso and hanging onto it at t = 1. Route A:
  select the back upper arm's disc, Tab through *Next alternative* to "other place 1" (a
  lock, previewed at once), then Re-solve. Route B: three pins from the truth on it
  (two clicks each), then Re-solve.
* **kenney** — Kenney's player idle → cheer: the right upper arm hangs from the head; one
  drag of its disc onto the torso's (a *parent* correction, previewed at once), then
  Re-solve.
* **legs** (the case of our choice) — the walk pair's legs, which the solver crosses over:
  three pins from the truth on each wrong leg part, one Re-solve.

Quality: share of reference samples within 2 % of the diagonal of the truth, by their
handle and skinned (the rig's pose at t = 1), and *fit*: the mean distance between the
skinned reference samples and the deformed key's samples (both ways), in % of the diagonal.
Seconds: each re-solve, reusing the previous solve (``core/solver/reuse.py``), beside the
same solve from scratch (same process, same load; the machine is shared, so compare the two).
Gesture time is not timed (no human here): count the clicks.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from toonrig.core.config import Config
from toonrig.core.corrections import Corrections, Pin, curve_name
from toonrig.core.geometry import apply, compose, diagonal, invert
from toonrig.core.interpolate import skin
from toonrig.core.rig import build_rig
from toonrig.core.solver import solve
from toonrig.core.solver.reuse import Reuse
from toonrig.core.svg import read_svg

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
#: ../shared/data beside the checkout (or beside its parent: a git worktree in a subfolder)
KENNEY = next((up / "shared" / "data" / "kenney_platformer_characters"
               for up in (HERE.parent.parent, HERE.parent.parent.parent)
               if (up / "shared" / "data").is_dir()), HERE.parent.parent / "shared" / "data")


def quality(rig, true: np.ndarray) -> dict[str, float]:
    """Within 2 % by handle and skinned, and the fit (% of the diagonal)."""
    res = rig.result
    s = res.ref_samples
    diag = diagonal(rig.reference.curves)
    h = res.handles[res.ref_labels]
    by_handle = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
    skinned = skin(s.xy, rig.weights, res.handles)
    q = res.def_samples.xy
    fit = 0.5 * (cKDTree(q).query(skinned)[0].mean() + cKDTree(skinned).query(q)[0].mean())
    return {"handle": float(np.mean(np.linalg.norm(by_handle - true, axis=1) < 0.02 * diag)),
            "skinned": float(np.mean(np.linalg.norm(skinned - true, axis=1) < 0.02 * diag)),
            "fit_pct": float(100.0 * fit / diag)}


def pins_from_truth(xy: np.ndarray, true: np.ndarray, count: int = 3) -> list[Pin]:
    """``count`` pins far apart on points ``xy`` to their true places."""
    chosen = [0]
    while len(chosen) < min(count, len(xy)):
        d = np.min(np.linalg.norm(xy[:, None] - xy[chosen][None], axis=2), axis=1)
        chosen.append(int(np.argmax(d)))
    return [Pin(tuple(xy[k].tolist()), tuple(true[k].tolist())) for k in chosen]  # type: ignore[arg-type]


def resolve(ref, dfm, config, corrections, box) -> tuple[object, float, float, bool]:
    """The re-solve reusing ``box``, and from scratch: result, both seconds, equal?"""
    start = time.perf_counter()
    fast = solve(ref, dfm, config, corrections=corrections, reuse=box)
    t_fast = time.perf_counter() - start
    start = time.perf_counter()
    full = solve(ref, dfm, config, corrections=corrections)
    t_full = time.perf_counter() - start
    assert fast is not None and full is not None
    equal = all(np.array_equal(getattr(fast, f), getattr(full, f))
                for f in ("handles", "ref_labels", "def_labels"))
    return fast, t_fast, t_full, equal


def row(case: str, route: str, clicks: int, before, after, seconds: str, extra: str = "") -> None:
    print(f"| {case} | {route} | {clicks} | {before['handle']:.3f} / {before['skinned']:.3f} / "
          f"{before['fit_pct']:.2f} | {after['handle']:.3f} / {after['skinned']:.3f} / "
          f"{after['fit_pct']:.2f} | {seconds} | {extra} |", flush=True)


def part_quality(rig, true, mask) -> float:
    res = rig.result
    s = res.ref_samples
    h = res.handles[res.ref_labels]
    moved = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
    ok = np.linalg.norm(moved - true, axis=1) < 0.02 * diagonal(rig.reference.curves)
    return float(ok[mask].mean())


def walk_case(config: Config, only: str | None) -> None:
    import walk

    from toonrig.app.alternatives import alternatives
    from toonrig.app.corrections_model import preview_rig

    ref_path, def_path = walk.pair()
    ref, dfm = read_svg(ref_path, config), read_svg(def_path, config)
    box = Reuse()
    start = time.perf_counter()
    first = solve(ref, dfm, config, reuse=box)
    t0 = time.perf_counter() - start
    assert first is not None
    base = build_rig(ref, dfm, first, config)
    s = first.ref_samples
    true = walk.truth(ref, s.xy, s.curve)
    before = quality(base, true)
    parts = np.array(walk.part_of_curves(ref))
    names = parts[s.curve]
    print(f"walk: {ref.n_curves} curves, solve {t0:.2f} s; within 2 % per part: " + ", ".join(
        f"{p} {part_quality(base, true, names == p):.2f}" for p in np.unique(parts)))
    if only in (None, "walk"):
        arm = np.flatnonzero(parts == "upper-arm-back")
        arm_rows = np.isin(s.curve, arm)
        h = int(np.bincount(base.curve_handles()[arm]).argmax())
        options = alternatives(base, h, box)
        errors = [float(np.linalg.norm(apply(m, s.xy[arm_rows]) - true[arm_rows], axis=1).mean())
                  for _, m in options]
        k = int(np.argmin(errors))  # the animator Tabs until it looks right
        from toonrig.core.corrections import Lock

        curves = tuple(curve_name(ref, int(c)) for c in np.flatnonzero(base.curve_handles() == h))
        chosen = Corrections(lock=(Lock(curves, tuple(map(tuple, options[k][1].tolist()))),))
        preview = preview_rig(base, chosen)
        row("walk back arm", f"A: select + {k} Tab ({options[k][0]}), preview", 1 + k, before,
            quality(preview, true), "0 (no solve)",
            f"back upper arm {part_quality(base, true, arm_rows):.2f} -> "
            f"{part_quality(preview, true, arm_rows):.2f}")
        fast, t_fast, t_full, equal = resolve(ref, dfm, config, chosen, box)
        after = build_rig(ref, dfm, fast, config)
        row("walk back arm", "A then Re-solve", 2 + k, before, quality(after, true),
            f"{t_fast:.2f} (full {t_full:.2f})",
            f"back upper arm {part_quality(after, true, arm_rows):.2f}; equal {equal}; "
            f"unsatisfied {len(fast.unsatisfied)}")
        pins = pins_from_truth(s.xy[arm_rows], true[arm_rows])
        fast, t_fast, t_full, equal = resolve(ref, dfm, config, Corrections(pins=tuple(pins)), box)
        after = build_rig(ref, dfm, fast, config)
        row("walk back arm", "B: 3 pins + Re-solve", 2 * len(pins) + 1, before,
            quality(after, true), f"{t_fast:.2f} (full {t_full:.2f})",
            f"back upper arm {part_quality(after, true, arm_rows):.2f}; equal {equal}; "
            f"unsatisfied {len(fast.unsatisfied)}")
    if only in (None, "legs"):
        pins: list[Pin] = []
        wrong = [p for p in np.unique(parts) if part_quality(base, true, names == p) < 0.8]
        for p in wrong:
            m = names == p
            pins += pins_from_truth(s.xy[m], true[m])
        fast, t_fast, t_full, equal = resolve(ref, dfm, config, Corrections(pins=tuple(pins)), box)
        after = build_rig(ref, dfm, fast, config)
        row("walk: every wrong part (" + ", ".join(wrong) + ")", f"3 pins each ({len(pins)}) + "
            "Re-solve", 2 * len(pins) + 1, before, quality(after, true),
            f"{t_fast:.2f} (full {t_full:.2f})", "parts: " + ", ".join(
                f"{p} {part_quality(after, true, names == p):.2f}" for p in wrong)
            + f"; equal {equal}; unsatisfied {len(fast.unsatisfied)}")


def kenney_case(config: Config) -> None:
    if not KENNEY.is_dir():
        print("kenney: ../shared/data not found; skipped")
        return
    from kenney import matrices, part_of_elements

    from toonrig.app.corrections_model import preview_rig

    gt = json.loads((KENNEY / "player_parts_gt.json").read_text())
    ref = read_svg(KENNEY / "player_r0c0.svg", config)
    dfm = read_svg(KENNEY / "player_r0c7.svg", config)
    ma, mb = matrices(gt["player_r0c0.svg"]), matrices(gt["player_r0c7.svg"])
    box = Reuse()
    start = time.perf_counter()
    first = solve(ref, dfm, config, reuse=box)
    t0 = time.perf_counter() - start
    assert first is not None
    base = build_rig(ref, dfm, first, config)
    s = first.ref_samples
    part_of_curve = np.array(part_of_elements(ref))[ref.curve_element]
    parts = part_of_curve[s.curve]
    true = np.empty_like(s.xy)
    for name in np.unique(parts):
        m = parts == name
        true[m] = apply(compose(mb[name], invert(ma[name])), s.xy[m])
    before = quality(base, true)
    ch = base.curve_handles()

    def handle_of(part: str) -> int:
        return int(np.bincount(ch[part_of_curve == part]).argmax())

    parents = base.parents
    assert parents is not None
    print(f"kenney: {ref.n_curves} curves, solve {t0:.2f} s; tree: " + ", ".join(
        f"{p}->{handle_of(p)} (parent {parents[handle_of(p)]})"
        for p in ("body", "head", "armLeft", "armRight")))
    head, body = handle_of("head"), handle_of("body")
    hanging = [p for p in ("armLeft", "armRight") if parents[handle_of(p)] == head]
    if not hanging:
        print("kenney: no arm hangs from the head in this solve; nothing to fix")
        return
    arm = hanging[0]
    child_curve = int(np.flatnonzero(part_of_curve == arm)[0])
    body_curve = int(np.flatnonzero(part_of_curve == "body")[0])
    fix = Corrections(parent=((curve_name(ref, child_curve), curve_name(ref, body_curve)),))
    preview = preview_rig(base, fix)
    assert preview.parents is not None
    row(f"kenney {arm} from head", "1 drag (disc onto torso), preview", 1, before,
        quality(preview, true), "0 (no solve)",
        f"parent {parents[handle_of(arm)]} -> {preview.parents[handle_of(arm)]} (torso {body})")
    fast, t_fast, t_full, equal = resolve(ref, dfm, config, fix, box)
    after = build_rig(ref, dfm, fast, config)
    print(f"  (re-solve reused {box.stats})")
    row(f"kenney {arm} from head", "1 drag + Re-solve", 2, before, quality(after, true),
        f"{t_fast:.2f} (full {t_full:.2f})", f"equal {equal}; unsatisfied {len(fast.unsatisfied)}")
    k = len(s) // 3
    x = s.xy[k]
    pin = Pin(tuple(x.tolist()), tuple((apply(first.handles[first.ref_labels[k]], x) + 3.0)  # type: ignore[arg-type]
                                       .tolist()))
    fast, t_fast, t_full, equal = resolve(ref, dfm, config, Corrections(pins=(pin,)), box)
    print(f"  one pin on Kenney ({ref.n_curves} curves): re-solve {t_fast:.2f} s reusing, "
          f"{t_full:.2f} s from scratch, equal {equal}; reused {box.stats}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=["walk", "kenney", "legs"])
    args = parser.parse_args(argv)
    config = Config()
    print("| case | route | clicks | before: by handle / skinned / fit % | after | re-solve s |"
          " notes |")
    print("|---|---|---|---|---|---|---|")
    if args.only in (None, "walk", "legs"):
        walk_case(config, args.only)
    if args.only in (None, "kenney"):
        kenney_case(config)
    return 0


if __name__ == "__main__":
    sys.exit(main())
