"""Ablations: each of toonrig's departures from the thesis turned off alone, on four benchmarks.

Run from a checkout (after ``pip install -e '.[test,bench]'``)::

    python benchmarks/ablation.py [--only NAME ...]

Prints one Markdown row per configuration (the table in docs/solver.md): the 24 synthetic
ground-truth cases (``quality.py``: share within 2 % of the diagonal / ARI), the bundled
``person`` (``examples.py``: within 2 % at t = 1 / at t = 0.5 with the default seed, and the
mean at t = 1 over seeds 0-3, as that pair is sensitive to the random labels), the bundled
``simple`` (within 2 % at t = 1) and, when the shared data folder is there, the Kenney idle ->
cheer and zombie pairs (``kenney.py``: within 2 % by handle).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: Configuration name -> ``--set`` overrides.
VARIANTS: dict[str, list[str]] = {
    "toonrig, all on": [],
    "no shape-context term": ["descriptor_weight=0"],
    "shape context over the whole neighbourhood, not the outline": ["stroke_contexts=false"],
    "re-fit from one direction chosen by coverage (thesis 4.7)": ["refit_mode=coverage"],
    "no joint repair (neither pass)": ["repair_sweeps=0"],
    "no tree pass in the joint repair": ["repair_tree_options=0"],
    "no mirrored candidates": ["mirror_candidates=false"],
    "no half-turn alternatives": ["flip_alternatives=false"],
    "one-way cross pairs (thesis 4.6)": ["mutual_pairs_only=false"],
    "no handle tree (every handle about its centroid, DESIGN 13)": ["handle_tree=false"],
    "thesis-like: all of the above off, every pair a candidate, 3,000 kept": [
        "descriptor_weight=0", "refit_mode=coverage", "repair_sweeps=0",
        "mirror_candidates=false", "flip_alternatives=false", "joint_angles=0",
        "mutual_pairs_only=false", "handle_tree=false", "pair_budget=100000000",
        "max_candidates=3000"],
}


def run(script: str, *args: str) -> str:
    """Standard output of one benchmark script run in a fresh interpreter."""
    done = subprocess.run([sys.executable, str(HERE / script), *args], capture_output=True,
                          text=True, check=True)
    return done.stdout


def sets(overrides: list[str]) -> list[str]:
    return [arg for item in overrides for arg in ("--set", item)]


def numbers(line: str) -> list[float]:
    return [float(x) for x in re.findall(r"\d+\.\d+", line)]


def row(name: str, overrides: list[str]) -> str:
    quality = run("quality.py", "--no-cpd", *sets(overrides)).strip().splitlines()[-1]
    within, _, ari = numbers(quality)[:3]
    person = []
    simple = 0.0
    for seed in range(4):
        out = run("examples.py", *sets(overrides + [f"seed={seed}"]))
        line = next(x for x in out.splitlines() if x.startswith("| person"))
        person.append(numbers(line)[:2])
        if seed == 0:
            simple = numbers(next(x for x in out.splitlines() if x.startswith("| simple")))[0]
    kenney = []
    for pair in (["player_r0c0", "player_r0c7"], ["zombie_r0c0", "zombie_r0c7"]):
        out = run("kenney.py", "--pair", *pair, *sets(overrides))
        hit = [x for x in out.splitlines() if "by handle" in x]
        kenney.append(f"{numbers(hit[0])[0]:.2f}" if hit else "–")
    mean = sum(p[0] for p in person) / len(person)
    return (f"| {name} | {within:.3f} / {ari:.3f} | {person[0][0]:.2f} / {person[0][1]:.2f} "
            f"(mean {mean:.2f}) | {simple:.2f} | {kenney[0]} | {kenney[1]} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", help="configuration names (default: all)")
    args = parser.parse_args(argv)
    print("| configuration | synthetic: within 2 % / ARI | `person`: t = 1 / t = 0.5 (mean t = 1, "
          "seeds 0-3) | `simple` | Kenney idle → cheer | Kenney zombie |")
    print("|---|---|---|---|---|---|")
    for name, overrides in VARIANTS.items():
        if args.only and name not in args.only:
            continue
        print(row(name, overrides), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
