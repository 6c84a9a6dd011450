"""``toonrig batch``: its options and the glue from a manifest to an engine to a report.

The engine is chosen here, at the edge: :class:`~.local.LocalEngine` by default,
:class:`~.dask_engine.DaskEngine` (imported only then) for ``--scheduler``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

#: Default per-job limits (docs/batch.md): wall seconds and address-space megabytes.
DEFAULT_TIME_LIMIT = 3600.0
DEFAULT_MEMORY_MB = 4096


def add_batch_parser(sub: Any) -> None:
    """Add the ``batch`` command to the ``toonrig`` sub-parsers (no heavy imports)."""
    batch = sub.add_parser(
        "batch", help="rig (and export) every key pair listed in a CSV or TOML manifest",
        description="Rig and export every job of a manifest, a process per job, locally or "
                    "on a Dask cluster; up-to-date jobs are skipped (see docs/batch.md).")
    batch.add_argument("manifest", metavar="MANIFEST",
                       help="a .csv (header reference,deformed,rig[,export,inbetweens,format,"
                            "set,...]) or .toml manifest")
    batch.add_argument("-j", "--jobs", type=int, metavar="N", default=None,
                       help="jobs at once on this machine (default: the cores)")
    batch.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run on this Dask scheduler (tcp://host:8786) instead; needs "
                            "pip install 'toonrig[dask]'")
    batch.add_argument("--time-limit", type=float, metavar="S", default=DEFAULT_TIME_LIMIT,
                       help=f"kill a job after S seconds (default {DEFAULT_TIME_LIMIT:g}; "
                            "0 = none)")
    batch.add_argument("--memory-limit", type=int, metavar="MB", default=DEFAULT_MEMORY_MB,
                       help=f"address space of a job's process (default {DEFAULT_MEMORY_MB}; "
                            "0 = none)")
    batch.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help="a solver parameter for every job (a row's set column wins); "
                            "repeatable")
    batch.add_argument("--report", metavar="REPORT.json", default=None,
                       help="JSON report to write (default: MANIFEST's name + .report.json "
                            "beside it)")
    batch.add_argument("--force", action="store_true",
                       help="run every job, even those whose output is up to date")
    batch.add_argument("--dry-run", action="store_true",
                       help="only say what each job would do")
    batch.add_argument("-q", "--quiet", action="store_true",
                       help="no progress or table on stderr (errors still print)")


def report_path(manifest: Path, given: str | None) -> Path:
    """``--report`` or ``MANIFEST.report.json`` beside the manifest."""
    if given:
        return Path(given)
    return manifest.with_name(manifest.stem + ".report.json")


def _engine(args: argparse.Namespace) -> Any:
    from ..cli import UsageError
    from .isolate import Limits

    if args.time_limit < 0 or args.time_limit != args.time_limit:
        raise UsageError("--time-limit must be >= 0 seconds")
    if args.memory_limit < 0:
        raise UsageError("--memory-limit must be >= 0 MB")
    limits = Limits(float(args.time_limit), int(args.memory_limit))
    if args.scheduler:
        if args.jobs is not None:
            raise UsageError("--jobs is for local runs; the Dask cluster's workers decide "
                             "how many jobs run at once")
        from .dask_engine import DaskEngine

        return DaskEngine(args.scheduler, limits)
    from .local import LocalEngine, default_jobs

    if args.jobs is not None and args.jobs < 1:
        raise UsageError("--jobs must be at least 1")
    return LocalEngine(args.jobs or default_jobs(), limits)


def run_batch_command(args: argparse.Namespace) -> int:
    """``toonrig batch``: 0 when every job is done or skipped, 1 if any failed, 130 after
    Ctrl-C (the report is written in every case)."""
    from ..cli import UsageError
    from ..config import parse_setting
    from .manifest import load_manifest
    from .report import Progress, table, write_report
    from .runner import plan, run_batch

    for item in args.set:
        try:
            parse_setting(item)
        except ValueError as exc:
            raise UsageError(f"--set {exc}") from None
    manifest_path = Path(args.manifest)
    out = report_path(manifest_path, args.report)
    from ..atomic import check_writable

    check_writable(out)
    engine = _engine(args)
    manifest = load_manifest(manifest_path, {"set": list(args.set)}, report=out)
    say = (lambda text: None) if args.quiet else (
        lambda text: print(f"toonrig: {text}", file=sys.stderr, flush=True))
    for warning in manifest.warnings:
        print(f"toonrig: warning: {warning}", file=sys.stderr)
    planned = plan(manifest, force=args.force)
    if args.dry_run:
        for item in planned:
            what = {"run": "solve and export", "export": "export only (rig up to date)",
                    "skip": "skip (up to date)", "fail": f"fail: {item.error}"}[item.action]
            print(f"{item.job.name}: {what}", file=sys.stderr)
        return 0
    to_run = sum(1 for p in planned if p.action in ("run", "export"))
    say(f"batch: {len(planned)} jobs ({to_run} to run, {len(planned) - to_run} up to date "
        f"or bad) on {engine.describe()}")
    progress = Progress(len(planned), sys.stderr, args.quiet)
    try:
        outcome = run_batch(planned, engine, on_result=progress.result, tick=progress.tick)
    finally:
        progress.close()
    write_report(outcome, manifest_path, out)
    if not args.quiet:
        print(table(outcome), file=sys.stderr)
        say(f"wrote {out}")
    if outcome.interrupted:
        print("toonrig: error: interrupted; run the same command again to resume",
              file=sys.stderr)
        return 130
    from .job import OK_STATUSES

    return 0 if all(r["status"] in OK_STATUSES for r in outcome.results) else 1
