"""Scale benchmark (issue 16): per-stage CPU and wall time, peak RSS and growth, before/after.

Run::

    python benchmarks/scale.py                       # every case, 3 runs each, this checkout
    python benchmarks/scale.py --cases 26 kenney --runs 3 --before PYTHONPATH_OF_OLD_CHECKOUT
    python benchmarks/scale.py --cases 2000 5000 10000 20000 --plot docs/images/growth.png

Cases: ``26`` (the synthetic 26-curve character of ``speed.py`` written to SVG, at 8 samples
per curve), ``kenney`` (the 247-curve sprite, idle -> cheer), ``boy`` (the 720-curve
``boy.svg`` of ``../shared/data/pose_animator`` against itself, full sampling) and a number
(``2000``...: that many samples per frame of ``limits.py``'s strokes, half of them rotated).

Each run is a fresh process, measured as a user waits for it: ``toonrig rig`` start-up,
imports, reading, solve, weights and writing the rig. Its CPU seconds and peak RSS come from
``os.wait4`` on that child alone. Stage times come from timers wrapped around the solver's
stage functions in the child (the same wrappers for the old and the new code, so the
"before" column is comparable). ``--before PATH`` runs the same cases with ``PYTHONPATH=PATH``
first (a folder whose ``sitecustomize.py`` routes ``toonrig`` to an older checkout), so
before and after are measured in the same session under the same load. Medians of
``--runs`` runs are printed. The machine is shared: CPU seconds are the steadier measure;
wall seconds and the load average are printed beside them.

``--set`` applies to every case (the strokes' own settings first). With ``parallel_cuts`` on
(the default since Round 8) a big drawing's reverse cut runs in the solver's helper process:
its CPU seconds are in the total once the CLI has reaped it but not in a stage column (they
land in "other"), the "reverse cut" column is the wait for it beyond the forward cut, and the
peak MB is the largest sum of the CLI's and the helper's resident memory seen.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from kenney_cells import find_data  # noqa: E402

DATA = find_data("")  # ../shared/data

#: Stage name -> the functions (``module:attribute`` of ``toonrig.core.solver``) timed for it.
STAGE_HOOKS = {
    "sampling": ["loop:sample_within_budget", "state:sample_within_budget",
                 "loop:neighbor_edges", "state:neighbor_edges", "loop:strokes", "state:strokes",
                 "loop:context_strokes", "state:context_strokes", "loop:contact_pairs",
                 "state:contact_pairs"],
    "distance fields": ["loop:build_field", "state:build_field"],
    "candidates": ["candidates:candidate_pairs", "candidates:pair_transforms",
                   "candidates:deduplicate", "candidates:prune"],
    "data costs": ["candidates:cost_matrix"],
    # every cut is graphcut.expand (through CutProblem.solve): forward, reverse (or the wait
    # for the helper process, oneway.reverse_result: what the user waits for beyond the
    # forward cut), bidirectional; loop/stages:expand time older checkouts (--before)
    "graph cuts": ["loop:expand", "stages:expand", "graphcut:expand", "oneway:reverse_result"],
    "repair": ["loop:repair_joints", "stages:repair_joints", "loop:follow_repair",
               "stages:follow_repair"],
    "refit": ["loop:refit_handle", "stages:refit_handle"],
    "alternatives": ["loop:tree", "stages:tree", "loop:flipped", "stages:flipped",
                     "loop:kinematic", "stages:kinematic", "loop:upright_roots",
                     "stages:upright_roots"],
    "handle tree": ["loop:handle_tree", "stages:handle_tree"],
}
CUTS = ("forward cut", "reverse cut", "bidirectional cut")
COLUMNS = ["sampling", "distance fields", "candidates", "data costs", *CUTS, "repair", "refit",
           "alternatives", "weights", "start-up", "other"]

CHILD = r'''
import json, os, resource, sys, time
t_start = time.perf_counter(); c_start = time.process_time()
sys.argv = ["toonrig"] + json.loads(os.environ["SCALE_ARGV"])
spec = json.loads(os.environ["SCALE_SPEC"])
hooks = json.loads(os.environ["SCALE_HOOKS"])
import importlib
stage_cpu, stage_wall, depth = {}, {}, [0]
cut_calls = [0]
def wrap(stage, fn):
    def inner(*a, **k):
        if depth[0]:  # inside a timed stage (a cut inside reverse_result's fallback)
            return fn(*a, **k)
        name = stage
        if stage == "graph cuts":
            name = ("forward cut", "reverse cut", "bidirectional cut")[cut_calls[0] % 3]
            cut_calls[0] += 1
        depth[0] += 1
        c0, w0 = time.process_time(), time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            depth[0] -= 1
            stage_cpu[name] = stage_cpu.get(name, 0.0) + time.process_time() - c0
            stage_wall[name] = stage_wall.get(name, 0.0) + time.perf_counter() - w0
    return inner
from toonrig.core import cli
import toonrig.core.rig as rig_mod
import toonrig.core.solver.loop as loop
import toonrig.core.solver.candidates as candidates
mods = {"loop": loop, "candidates": candidates}
for extra in ("stages", "state", "oneway", "graphcut"):
    try:
        mods[extra] = importlib.import_module("toonrig.core.solver." + extra)
    except ImportError:
        pass
for stage, names in hooks.items():
    for name in names:
        mod, attr = name.split(":")
        if mod in mods and hasattr(mods[mod], attr):
            setattr(mods[mod], attr, wrap(stage, getattr(mods[mod], attr)))
rig_mod.solve_weights = wrap("weights", rig_mod.solve_weights)
# Gaps between cancel checks / progress events (every check goes through Watch._stopped).
checks = []
try:
    import toonrig.core.solver.progress as progress_mod
    _stopped = progress_mod.Watch._stopped
    def _record(self):
        checks.append((time.perf_counter(), time.process_time(), self._stage))
        return _stopped(self)
    progress_mod.Watch._stopped = _record
except (ImportError, AttributeError):
    pass
boot_cpu, boot_wall = time.process_time() - c_start, time.perf_counter() - t_start
if spec.get("strokes"):
    sys.path.insert(0, spec["here"])
    import numpy as np
    from limits import strokes
    from toonrig.core.config import Config
    from toonrig.core.drawing import drawing_from_curves
    from toonrig.core.geometry import apply, rigid
    from toonrig.core.rig import build_rig
    n = spec["strokes"]
    from quality import parse_sets
    config = Config(**{"samples_per_curve": 8, "adaptive_samples": False,
                       "max_samples": 10**9, **parse_sets(spec.get("sets", []))})
    ref = strokes(n // 8)
    de = ref.copy()
    left = ref[..., 0].mean(1) < 0.5 * (ref[..., 0].min() + ref[..., 0].max())
    de[left] = apply(rigid(0.3, np.array([5.0, -3.0])), ref[left])
    R, D = drawing_from_curves(ref), drawing_from_curves(de)
    result = loop.solve(R, D, config)
    build_rig(R, D, result, config)
    samples = len(result.ref_samples)
    status = 0
else:
    status = cli.main(sys.argv[1:])
    samples = -1
total_cpu, total_wall = time.process_time() - c_start, time.perf_counter() - t_start
gaps = {}  # stage where a gap ended -> longest (wall, CPU) seconds since the previous check
for (w0, c0, _), (w1, c1, stage) in zip(checks, checks[1:]):
    old_gap = gaps.get(stage, (0.0, 0.0))
    gaps[stage] = (max(old_gap[0], w1 - w0), max(old_gap[1], c1 - c0))
print("SCALE " + json.dumps(dict(status=status, cpu=stage_cpu, wall=stage_wall,
      boot_cpu=boot_cpu, boot_wall=boot_wall, total_cpu=total_cpu, total_wall=total_wall,
      samples=samples, gaps=gaps, n_checks=len(checks))))
'''


def synthetic_svgs(folder: Path, n_curves: int) -> tuple[Path, Path]:
    """The 26-curve (or any size) synthetic pair of ``speed.py`` as two SVG files."""
    sys.path.insert(0, str(HERE))
    from speed import synthetic_pair

    ref, dfm = synthetic_pair(n_curves)
    paths = []
    for name, drawing in (("ref", ref), ("def", dfm)):
        body = "".join(
            '<path d="M {:.4f} {:.4f} C {:.4f} {:.4f} {:.4f} {:.4f} {:.4f} {:.4f}" '
            'fill="none" stroke="black"/>'.format(*c.ravel()) for c in drawing.curves)
        path = folder / f"synthetic{n_curves}_{name}.svg"
        path.write_text(f'<svg xmlns="http://www.w3.org/2000/svg">{body}</svg>')
        paths.append(path)
    return paths[0], paths[1]


def case_spec(case: str, folder: Path) -> tuple[list[str], dict]:
    """The ``toonrig`` arguments (or a strokes spec) of one case."""
    out = str(folder / f"{case}.rig.json")
    if case.isdigit() and int(case) >= 1000:
        return [], {"strokes": int(case), "here": str(HERE)}
    if case.isdigit():
        ref, dfm = synthetic_svgs(folder, int(case))
        return ["rig", str(ref), str(dfm), "-o", out, "-q"], {}
    if case == "kenney":
        k = DATA / "kenney_platformer_characters"
        return ["rig", str(k / "player_r0c0.svg"), str(k / "player_r0c7.svg"), "-o", out,
                "-q"], {}
    if case == "boy":
        boy = DATA / "pose_animator" / "boy.svg"
        return ["rig", str(boy), str(boy), "-o", out, "-q", "--allow-same", "--set",
                "max_samples=20000"], {}
    raise SystemExit(f"unknown case {case!r}")


def run_once(argv: list[str], spec: dict, pythonpath: str | None, timeout: float) -> dict:
    """One fresh child: its own CPU seconds, wall seconds, peak RSS and stage times."""
    env = dict(os.environ, SCALE_ARGV=json.dumps(argv), SCALE_SPEC=json.dumps(spec),
               SCALE_HOOKS=json.dumps(STAGE_HOOKS), OMP_NUM_THREADS="1")
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    else:
        env.pop("PYTHONPATH", None)
    start = time.perf_counter()
    load = os.getloadavg()[0]
    with tempfile.TemporaryFile("w+") as out:
        child = subprocess.Popen([sys.executable, "-c", CHILD], stdout=out,
                                 stderr=subprocess.STDOUT, env=env)
        deadline = start + timeout
        peak_sum = 0.0
        while True:
            pid, status, usage = os.wait4(child.pid, os.WNOHANG)
            if pid:
                break
            peak_sum = max(peak_sum, tree_rss_mb(child.pid))
            if time.perf_counter() > deadline:
                child.kill()
                _, status, usage = os.wait4(child.pid, 0)
                return {"timeout": True}
            time.sleep(0.02)
        wall = time.perf_counter() - start
        out.seek(0)
        text = out.read()
    lines = [x for x in text.splitlines() if x.startswith("SCALE ")]
    if not lines or json.loads(lines[-1][6:])["status"] != 0:
        raise RuntimeError(f"child failed:\n{text[-2000:]}")
    got = json.loads(lines[-1][6:])
    got.update(process_wall=wall, process_cpu=usage.ru_utime + usage.ru_stime,
               peak_mb=max(usage.ru_maxrss / 1024, peak_sum), load=load)
    return got


def tree_rss_mb(pid: int) -> float:
    """Resident MB of a process and its children now (the solver's helper process beside
    the CLI): ``wait4``'s peak RSS is the largest single process, not their sum."""
    total = 0.0
    try:
        with open(f"/proc/{pid}/status") as f:
            total += next((int(x.split()[1]) for x in f if x.startswith("VmRSS:")), 0) / 1024
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            kids = [int(x) for x in f.read().split()]
    except (OSError, ValueError):
        return total
    return total + sum(tree_rss_mb(kid) for kid in kids)


def summarise(runs: list[dict]) -> dict:
    """Medians over runs; stage CPU seconds with the cuts split and 'other' the rest."""
    def med(values: list[float]) -> float:
        return float(statistics.median(values))

    out: dict = {"runs": len(runs)}
    for key in ("process_wall", "process_cpu", "peak_mb", "load", "boot_cpu"):
        out[key] = med([r[key] for r in runs])
    stages = {}
    for col in COLUMNS:
        if col == "start-up":
            stages[col] = med([r["boot_cpu"] for r in runs])
        elif col == "other":
            stages[col] = med([r["process_cpu"] - r["boot_cpu"] - sum(r["cpu"].values())
                               for r in runs])
        else:
            stages[col] = med([r["cpu"].get(col, 0.0) for r in runs])
    out["stages"] = stages
    out["samples"] = runs[0].get("samples", -1)
    gaps: dict = {}
    for r in runs:
        for stage, (w, c) in r.get("gaps", {}).items():
            old = gaps.get(stage, (0.0, 0.0))
            gaps[stage] = (max(old[0], w), max(old[1], c))
    out["gaps"] = gaps
    return out


def print_table(title: str, rows: dict[str, dict]) -> None:
    print(f"\n{title}\n")
    print("| case | " + " | ".join(COLUMNS) + " | CPU s | wall s | peak MB | load |")
    print("|---" * (len(COLUMNS) + 5) + "|")
    for case, row in rows.items():
        if row.get("timeout"):
            print(f"| {case} | " + " | ".join("-" for _ in COLUMNS) + " | timeout | | | |")
            continue
        cells = " | ".join(f"{row['stages'][c]:.2f}" if c in row.get("stages", {}) else ""
                           for c in COLUMNS)
        print(f"| {case} | {cells} | {row['process_cpu']:.2f} | {row['process_wall']:.2f} | "
              f"{row['peak_mb']:.0f} | {row['load']:.1f} |", flush=True)


def growth(rows: dict[str, dict]) -> dict[str, float]:
    """Growth exponent (log-log slope) of every stage and the total over the sample cases."""
    import numpy as np

    sized = {int(k): v for k, v in rows.items() if k.isdigit() and int(k) >= 1000
             and not v.get("timeout")}
    if len(sized) < 2:
        return {}
    n = np.array(sorted(sized), float)
    out = {}
    for col in [*COLUMNS, "total"]:
        if col != "total" and any(col not in sized[int(k)].get("stages", {}) for k in n):
            continue  # a row with the total only (an older run)
        t = np.array([sized[int(k)]["process_cpu"] if col == "total"
                      else sized[int(k)]["stages"][col] for k in n])
        if np.all(t > 1e-3):
            out[col] = float(np.polyfit(np.log(n), np.log(t), 1)[0])
    return out


def plot(path: Path, series: dict[str, dict[str, dict]]) -> None:
    """Log-log plot of CPU seconds against samples per frame (Pillow only)."""
    import math

    from PIL import Image, ImageDraw

    w, h, pad = 900, 600, 80
    img = Image.new("RGB", (w, h), "white")
    d = ImageDraw.Draw(img)
    pts = {name: sorted((int(k), v["process_cpu"]) for k, v in rows.items()
                        if k.isdigit() and int(k) >= 1000 and not v.get("timeout"))
           for name, rows in series.items()}
    xs = [x for p in pts.values() for x, _ in p] or [1000, 20000]
    ys = [y for p in pts.values() for _, y in p] or [1, 100]
    x0, x1 = math.log10(min(xs) / 1.2), math.log10(max(xs) * 1.2)
    y0, y1 = math.log10(min(ys) / 2), math.log10(max(ys) * 2)

    def to_px(x: float, y: float) -> tuple[float, float]:
        return (pad + (math.log10(x) - x0) / (x1 - x0) * (w - 2 * pad),
                h - pad - (math.log10(y) - y0) / (y1 - y0) * (h - 2 * pad))

    d.rectangle([pad, pad, w - pad, h - pad], outline="black")
    for e in range(int(math.floor(y0)), int(math.ceil(y1)) + 1):
        for m in (1, 2, 5):
            y = m * 10.0**e
            if y0 <= math.log10(y) <= y1:
                _, py = to_px(10**x0, y)
                d.line([pad, py, w - pad, py], fill=(225, 225, 225))
                d.text((pad - 45, py - 6), f"{y:g} s", fill="black")
    for x in sorted(set(xs)):
        px, _ = to_px(x, 10**y0)
        d.line([px, pad, px, h - pad], fill=(225, 225, 225))
        d.text((px - 18, h - pad + 8), f"{x}", fill="black")
    colours = [(200, 40, 40), (30, 90, 200), (40, 150, 60)]
    for k, (name, p) in enumerate(pts.items()):
        colour = colours[k % len(colours)]
        line = [to_px(x, y) for x, y in p]
        if len(line) >= 2:
            d.line(line, fill=colour, width=3)
        for px, py in line:
            d.ellipse([px - 5, py - 5, px + 5, py + 5], fill=colour)
        slope = growth(series[name]).get("total")
        label = name + (f" (slope {slope:.2f})" if slope is not None else "")
        d.text((pad + 12, pad + 12 + 18 * k), label, fill=colour)
    d.text((w / 2 - 150, h - pad + 30), "samples per frame (log)", fill="black")
    d.text((10, pad - 30), "CPU seconds of the whole run: solve + weights + start-up (log)",
           fill="black")
    path.parent.mkdir(parents=True, exist_ok=True)
    img.save(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="*", default=["26", "kenney", "boy", "2000", "5000",
                                                       "10000", "20000"])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--before", metavar="PYTHONPATH", help="also run an older checkout")
    parser.add_argument("--before-cases", nargs="*", help="cases for --before (default all)")
    parser.add_argument("--before-only", action="store_true", help="run only --before")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a setting for the toonrig cases (26, kenney, boy), e.g. "
                        "cut_shortlist=0")
    parser.add_argument("--timeout", type=float, default=1800.0)
    parser.add_argument("--plot", type=Path, help="write the growth plot PNG here")
    parser.add_argument("--json", type=Path, help="write all numbers here")
    parser.add_argument("--from-json", type=Path, nargs="*", default=[], metavar="PATH",
                        help="print tables and plot from the --json of earlier runs (merged) "
                        "instead of running anything")
    args = parser.parse_args(argv)
    series: dict[str, dict[str, dict]] = {}
    for path in args.from_json:
        for name, rows in json.loads(path.read_text()).items():
            series.setdefault(name, {}).update(rows)
    if args.from_json:
        args.cases = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sets = [] if args.before_only else [("after", None, args.cases)]
        if args.before:
            sets.insert(0, ("before", args.before, args.before_cases or args.cases))
        for case in args.cases:
            for name, path, cases in sets:
                if case not in cases:
                    continue
                argv_, spec = case_spec(case, folder)
                if argv_:
                    argv_ = argv_ + [a for item in args.set for a in ("--set", item)]
                else:  # the strokes script takes the settings too
                    spec = {**spec, "sets": list(args.set)}
                runs = []
                for _ in range(args.runs):
                    got = run_once(argv_, spec, path, args.timeout)
                    if got.get("timeout"):
                        runs = []
                        break
                    runs.append(got)
                row = summarise(runs) if runs else {"timeout": True}
                series.setdefault(name, {})[case] = row
                if args.json:  # after every case: a later failure keeps what was measured
                    args.json.write_text(json.dumps(series, indent=1))
                if not row.get("timeout"):
                    print(f"{name:6s} {case:>6s}: CPU {row['process_cpu']:.2f} s, wall "
                          f"{row['process_wall']:.2f} s, peak {row['peak_mb']:.0f} MB, "
                          f"load {row['load']:.1f}", flush=True)
                else:
                    print(f"{name:6s} {case:>6s}: timeout", flush=True)
    for name, rows in series.items():
        runs = sorted({row.get("runs", 0) for row in rows.values()})
        print_table(f"{name}: median of {'/'.join(map(str, runs))} run(s), CPU seconds per "
                    "stage", rows)
        g = growth(rows)
        if g:
            print("\ngrowth exponents (CPU, over the sample cases): "
                  + ", ".join(f"{k} {v:.2f}" for k, v in g.items()))
    for name, rows in series.items():
        print(f"\n{name}: longest gap between cancel checks / progress events, wall (CPU) s, "
              "by the stage the gap ended in")
        for case, row in rows.items():
            gaps = row.get("gaps") or {}
            if gaps:
                worst = sorted(gaps.items(), key=lambda kv: -kv[1][1])[:4]
                print(f"  {case}: " + ", ".join(f"{s} {w:.2f} ({c:.2f})" for s, (w, c) in worst))
    if "before" in series:
        print("\nratios before/after (CPU of the whole run):")
        for case, row in series.get("after", {}).items():
            old = series["before"].get(case)
            if old and not old.get("timeout") and not row.get("timeout"):
                print(f"  {case}: {old['process_cpu'] / row['process_cpu']:.2f}x CPU, "
                      f"{old['process_wall'] / row['process_wall']:.2f}x wall, peak "
                      f"{old['peak_mb']:.0f} -> {row['peak_mb']:.0f} MB")
    if args.plot:
        plot(args.plot, series)
    if args.json:
        args.json.write_text(json.dumps(series, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
