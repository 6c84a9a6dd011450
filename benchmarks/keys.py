"""Many-key benchmark (issue 14): one rig over N keys against ground truth, real keys, time.

Run from a checkout (after ``pip install -e '.[test,bench]'``)::

    python benchmarks/keys.py                       # everything (a few minutes)
    python benchmarks/keys.py --part synthetic --keys 4 --split held-out
    python benchmarks/keys.py --part kenney         # cells cut from Kenney's sheet
    python benchmarks/keys.py --part speed          # 4 and 8 keys, 26 and ~250 curves

**synthetic** — :mod:`toonrig.core.testing.multikey` cases: one articulated rig posed at
``N - 1`` angle sets, every key scrambled on its own; cut-out keys (rigid parts from the
drawing's groups) and soft keys (a spatial partition bent at soft joints). Two disjoint sets,
as in ``benchmarks/soft.py``: **tuning** (drawings and case seeds any default may have been
chosen on) and **held-out** (other drawings, case seeds 100-101). Per key ``k = 1 … N-1``,
over the reference samples:

* ``skin@2%`` — share of the drawn frame ``rig.frame(k)`` at the sample's ``(curve, t)`` within
  2 % of the diagonal of the exact key ``k`` drawing (what the animator sees; the target);
* ``handle@2%`` — the same for the sample's handle transform in key ``k`` alone;
* ``agree`` — handle agreement: share of key ``k``'s OWN samples labelled with the handle that
  their true part has in the reference (majority of the part's reference samples); 1.0 means
  each true part is the same handle in key ``k`` as in the reference;
* ``same`` — 1 when every true part's majority handle in key ``k`` is its reference handle.

Per case: ``ARI`` of the reference labels against the true motion groups over ALL keys (parts
that move alike in every key merged) and the handle count beside the group count.

**kenney** — the sheet's cells (``benchmarks/kenney_cells.py``, to a cache folder): a
4-pose cycle of the player; per key the share of reference samples within 2 % of their exact
place (each part's symbol matrices give it), skinned and by handle, beside the best any rigid
motion per part could do (Kenney mirrors and shears parts), and frames of the cycle written as
PNG to look at (``--frames DIR``).

**speed** — seconds for 4 and 8 keys (``solve_keys`` + ``build_key_rig``) of the thesis-size
26-curve figure (``benchmarks/speed.py``'s synthetic character) and of a 247-curve sprite
(Kenney's player; the synthetic 250-curve character without the data), beside one pair in the
same run: the ratio to ``(N - 1)`` pairs is what to read on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from toonrig.core.config import Config
from toonrig.core.geometry import apply, bezier_points, compose, diagonal, invert, kabsch
from toonrig.core.rig import build_key_rig, build_rig
from toonrig.core.solver import solve
from toonrig.core.solver.keys import solve_keys
from toonrig.core.testing.groundtruth import skeleton_from_groups
from toonrig.core.testing.multikey import (
    MultiKeyCase,
    make_multikey_case,
    make_soft_multikey_case,
)

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from kenney_cells import DATA, SHEET, WALK_CELLS, cut_cells, default_cache  # noqa: E402
from quality import adjusted_rand_index, parse_sets  # noqa: E402
from soft import soft_drawings  # noqa: E402

#: Case seeds of each set.
SEEDS = {"tuning": (0, 1), "held-out": (100, 101)}
#: Targets of issue 14: share within 2 % at every key.
TARGET = {"cut-out": 0.97, "soft": 0.93}


def _bundled(name: str, config: Config):
    from toonrig.core.svg import read_svg
    from toonrig.resources import example_pairs

    return read_svg(example_pairs()[name][0], config)


def kenney_parts(drawing) -> np.ndarray:
    """Part index ``(n_curves,)`` of a Kenney pose file (its top-level group, by name)."""
    from kenney import part_of_elements

    names = [n.split("_FL")[0] for n in part_of_elements(drawing)]
    _, index = np.unique(np.array(names)[drawing.curve_element], return_inverse=True)
    return index.astype(np.int64)


def cases(split: str, n_keys: int, config: Config) -> list[MultiKeyCase]:
    """Every case of one set (cut-out and soft)."""
    seeds = SEEDS[split]
    out: list[MultiKeyCase] = []
    if split == "tuning":
        cut = [("person", _bundled("person", config)), ("simple", _bundled("simple", config))]
    else:
        cut = [("fish", _bundled("fish", config)), ("arm", _bundled("arm", config))]
    soft = soft_drawings(split, config)
    for seed in seeds:
        for name, drawing in cut:
            out.append(make_multikey_case(drawing, n_keys, seed,
                                          skeleton=skeleton_from_groups(drawing),
                                          config=config, name=name))
        if split == "held-out" and (DATA / "player_r0c0.svg").is_file():
            from toonrig.core.svg import read_svg

            player = read_svg(DATA / "player_r0c0.svg", config)
            out.append(make_multikey_case(player, n_keys, seed, parts=kenney_parts(player),
                                          config=config, name="kenney-player"))
        for style, drawing in soft:
            out.append(make_soft_multikey_case(drawing, n_keys, seed, style=style,
                                               config=config))
    return out


def solve_rig(drawings, config: Config):
    """``solve_keys`` + ``build_key_rig`` over ``drawings`` (the reference first)."""
    solved = solve_keys(drawings[0], drawings[1:], config)
    assert solved is not None
    return build_key_rig(drawings[0], drawings[1:], solved, config)


def true_groups(case: MultiKeyCase, xy: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """True motion group (over all keys) of reference points."""
    return case.motion_groups()[case.true_parts(xy, curve)]


def evaluate(case: MultiKeyCase, config: Config) -> dict:
    """All metrics of one case: a row per key plus the case's ARI and handle count."""
    start = time.perf_counter()
    rig = solve_rig(case.drawings, config)
    seconds = time.perf_counter() - start
    s = rig.result.ref_samples
    labels = rig.result.ref_labels
    tol = 0.02 * diagonal(case.reference.curves)
    groups = true_groups(case, s.xy, s.curve)
    ref_handle = {int(g): int(np.bincount(labels[groups == g]).argmax())
                  for g in np.unique(groups)}
    per_key = []
    for k in range(1, case.n_keys):
        truth = case.true_points_at(k, s.curve, s.t)
        drawn = bezier_points(rig.frame(float(k))[s.curve], s.t[:, None])[:, 0]
        h = rig.key_pose(k).transforms[labels]
        by_handle = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
        key = rig.keys[k - 1]
        key_groups = case.motion_groups()[case.key_parts(k, key.samples.curve, key.samples.t)]
        expect = np.array([ref_handle.get(int(g), -1) for g in key_groups])
        same = all(int(np.bincount(key.labels[key_groups == g]).argmax()) == ref_handle[int(g)]
                   for g in np.unique(key_groups) if int(g) in ref_handle)
        per_key.append({
            "key": k,
            "skin@2%": float(np.mean(np.linalg.norm(drawn - truth, axis=1) < tol)),
            "handle@2%": float(np.mean(np.linalg.norm(by_handle - truth, axis=1) < tol)),
            "agree": float(np.mean(key.labels == expect)),
            "same": float(same),
        })
    kind = "soft" if case.style.startswith("soft") else "cut-out"
    return {"case": case.name, "style": case.style, "kind": kind, "keys": case.n_keys,
            "groups": int(case.motion_groups().max() + 1), "handles": rig.n_handles,
            "samples": len(s), "seconds": seconds,
            "ARI": adjusted_rand_index(labels, groups), "per_key": per_key,
            "min_skin": min(r["skin@2%"] for r in per_key),
            "min_agree": min(r["agree"] for r in per_key),
            "all_same": float(all(r["same"] for r in per_key))}


def run_synthetic(splits: list[str], n_keys: int, config: Config, verbose: bool) -> dict:
    out = {}
    print("| set | case | style | keys | groups | handles | skin@2% per key | "
          "handle@2% per key | agree per key | same handles | ARI | s |")
    print("|---" * 12 + "|")
    for split in splits:
        rows = []
        for case in cases(split, n_keys, config):
            row = evaluate(case, config)
            rows.append(row)
            if verbose:
                def cells(name: str, r: dict = row) -> str:
                    return " ".join(f"{p[name]:.3f}" for p in r["per_key"])

                print(f"| {split} | {row['case']} | {row['style']} | {row['keys']} | "
                      f"{row['groups']} | {row['handles']} | {cells('skin@2%')} | "
                      f"{cells('handle@2%')} | {cells('agree')} | "
                      f"{'yes' if row['all_same'] else 'no'} | {row['ARI']:.3f} | "
                      f"{row['seconds']:.2f} |", flush=True)
        summary = {}
        for kind in ("cut-out", "soft"):
            mine = [r for r in rows if r["kind"] == kind]
            if not mine:
                continue
            keys = [p for r in mine for p in r["per_key"]]
            summary[kind] = {
                "cases": len(mine),
                "mean skin@2%": float(np.mean([p["skin@2%"] for p in keys])),
                "worst key skin@2%": float(min(p["skin@2%"] for p in keys)),
                "keys at target": float(np.mean([p["skin@2%"] >= TARGET[kind] for p in keys])),
                "mean handle@2%": float(np.mean([p["handle@2%"] for p in keys])),
                "mean agree": float(np.mean([p["agree"] for p in keys])),
                "cases same handles": float(np.mean([r["all_same"] for r in mine])),
                "mean ARI": float(np.mean([r["ARI"] for r in mine])),
            }
        out[split] = {"rows": rows, "summary": summary}
    print(f"\nmeans over every key of every case ({n_keys} keys; targets: cut-out "
          f"{TARGET['cut-out']}, soft {TARGET['soft']} at every key)")
    names = ["cases", "mean skin@2%", "worst key skin@2%", "keys at target", "mean handle@2%",
             "mean agree", "cases same handles", "mean ARI"]
    print("| set | kind | " + " | ".join(names) + " |")
    print("|---" * (2 + len(names)) + "|")
    for split in ("held-out", "tuning"):
        if split not in out:
            continue
        for kind, m in out[split]["summary"].items():
            print(f"| {split} | {kind} | " + " | ".join(
                f"{m[n]:.3f}" if n != "cases" else str(m[n]) for n in names) + " |")
    return out


# --- Kenney cells ------------------------------------------------------------------------------


def _gt_matrices(entries: list[dict]) -> dict[str, np.ndarray]:
    """Part -> 2x3 matrix (its first symbol's) of one cell's ground truth."""
    out: dict[str, np.ndarray] = {}
    for e in entries:
        if e["part"] not in out:
            a, b, c, d, ex, f = e["matrix_abcdef"]
            out[e["part"]] = np.array([[a, c, ex], [b, d, f]])
    return out


def run_kenney(cells: list[str], config: Config, frames: Path | None) -> dict:
    """Fit at every key of a cycle through Kenney cells; optionally write its frames."""
    from kenney_cells import element_parts

    from toonrig.core.svg import read_svg

    if not SHEET.is_file():
        print(f"kenney: {SHEET} not found; skipped")
        return {}
    out_dir = default_cache()
    paths = cut_cells(SHEET, cells, out_dir)
    gt = json.loads((out_dir / "player_cells_gt.json").read_text())
    drawings = [read_svg(paths[c], config) for c in cells]
    start = time.perf_counter()
    rig = solve_rig(drawings, config)
    seconds = time.perf_counter() - start
    s = rig.result.ref_samples
    ref = drawings[0]
    parts = np.array(element_parts(ref))[ref.curve_element[s.curve]]
    m0 = _gt_matrices(gt[paths[cells[0]].name])
    tol = 0.02 * diagonal(ref.curves)
    _, groups = np.unique(parts, return_inverse=True)
    rows = []
    print(f"\nKenney cycle {' -> '.join(cells)}: {ref.n_curves} curves, {len(s)} samples, "
          f"{len(np.unique(parts))} parts, {rig.n_handles} handles, {seconds:.2f} s, "
          f"ARI vs parts {adjusted_rand_index(rig.result.ref_labels, groups):.3f}")
    print("| key | cell | skinned @2% | by handle @2% | best rigid per part @2% |")
    print("|---|---|---|---|---|")
    for k in range(1, len(cells)):
        mk = _gt_matrices(gt[paths[cells[k]].name])
        true = np.empty_like(s.xy)
        best = np.empty_like(s.xy)
        for name in np.unique(parts):
            m = parts == name
            true[m] = apply(compose(mk[name], invert(m0[name])), s.xy[m])
            best[m] = apply(kabsch(s.xy[m], true[m]), s.xy[m])
        drawn = bezier_points(rig.frame(float(k))[s.curve], s.t[:, None])[:, 0]
        h = rig.key_pose(k).transforms[rig.result.ref_labels]
        by_handle = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
        row = {"key": k, "cell": cells[k],
               "skin": float(np.mean(np.linalg.norm(drawn - true, axis=1) < tol)),
               "handle": float(np.mean(np.linalg.norm(by_handle - true, axis=1) < tol)),
               "best_rigid": float(np.mean(np.linalg.norm(best - true, axis=1) < tol))}
        rows.append(row)
        print(f"| {k} | {cells[k]} | {row['skin']:.3f} | {row['handle']:.3f} | "
              f"{row['best_rigid']:.3f} |")
    if frames is not None:
        write_cycle(rig, frames)
    return {"cells": cells, "handles": rig.n_handles, "seconds": seconds, "rows": rows}


def write_cycle(rig, folder: Path, inbetweens: int = 3) -> None:
    """PNG frames of the cycle (every key and ``inbetweens`` per segment, looping back)."""
    from toonrig.app.render import png_bytes, render_svg
    from toonrig.core.export import frame_document

    folder.mkdir(parents=True, exist_ok=True)
    n = rig.n_keys
    times = [k + i / (inbetweens + 1) for k in range(n) for i in range(inbetweens + 1)]
    for i, t in enumerate(times):
        data = frame_document(rig, rig.frame(t, loop=True), t, loop=True)
        (folder / f"cycle_{i:03d}.png").write_bytes(png_bytes(render_svg(data, 220)))
    print(f"wrote {len(times)} frames to {folder}")


# --- speed -------------------------------------------------------------------------------------


def run_speed(counts: list[int], config: Config) -> dict:
    """Seconds for N keys beside one pair, for the 26-curve figure and the ~250-curve sprite."""
    from speed import synthetic_pair

    from toonrig.core.svg import read_svg

    figures = [("26-curve figure", synthetic_pair(26)[0], None)]
    if (DATA / "player_r0c0.svg").is_file():
        sprite = read_svg(DATA / "player_r0c0.svg", config)
        figures.append((f"{sprite.n_curves}-curve sprite (Kenney)", sprite, kenney_parts(sprite)))
    else:
        figures.append(("250-curve figure", synthetic_pair(250)[0], None))
    print("\n| drawing | keys | seconds | one pair (s) | ratio to (N-1) pairs | handles |")
    print("|---|---|---|---|---|---|")
    out = []
    for name, drawing, parts in figures:
        case = make_multikey_case(drawing, max(counts), 0, parts=parts, config=config)
        start = time.perf_counter()
        result = solve(case.drawings[0], case.drawings[1], config)
        assert result is not None
        build_rig(case.drawings[0], case.drawings[1], result, config)
        pair = time.perf_counter() - start
        for n in counts:
            start = time.perf_counter()
            rig = solve_rig(case.drawings[:n], config)
            seconds = time.perf_counter() - start
            ratio = seconds / ((n - 1) * pair)
            out.append({"drawing": name, "keys": n, "seconds": seconds, "pair": pair,
                        "ratio": ratio, "handles": rig.n_handles})
            print(f"| {name} | {n} | {seconds:.2f} | {pair:.2f} | {ratio:.2f} | "
                  f"{rig.n_handles} |", flush=True)
    return {"rows": out}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("all", "synthetic", "kenney", "speed"), default="all")
    parser.add_argument("--keys", type=int, default=4, help="N for the synthetic cases")
    parser.add_argument("--split", choices=("tuning", "held-out", "both"), default="both")
    parser.add_argument("--cells", nargs="+", default=list(WALK_CELLS))
    parser.add_argument("--frames", type=Path, help="write the Kenney cycle's frames (PNG)")
    parser.add_argument("--speed-keys", type=int, nargs="+", default=[4, 8])
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--quiet", action="store_true", help="means only")
    parser.add_argument("--json", help="also write everything to this JSON file")
    args = parser.parse_args(argv)
    config = Config(**parse_sets(args.set))
    report: dict[str, object] = {"config": config.to_dict()}
    if args.part in ("all", "synthetic"):
        splits = ["held-out", "tuning"] if args.split == "both" else [args.split]
        report["synthetic"] = run_synthetic(splits, args.keys, config, not args.quiet)
    if args.part in ("all", "kenney"):
        report["kenney"] = run_kenney(args.cells, config, args.frames)
    if args.part in ("all", "speed"):
        report["speed"] = run_speed(args.speed_keys, config)
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
