"""Run ``toonrig rig`` over the whole corpus; one short line per file.

Usage: ``/work/venv/bin/python tests/corpus/run_cli_over_corpus.py``. Every bad file is tried as
the reference (with a good deformed frame) and as the deformed frame (with a good reference);
every good file is rigged against itself, and the odd pairs as pairs. A line reads::

    OK   bad  empty.svg            ref 1 0.6s | def 1 0.6s | toonrig: error: ...: not a well-...

``OK`` means: bad files exit non-zero with exactly one stderr line ``toonrig: error: ...``
holding the expected fragment, using under ``CPU_LIMIT`` seconds of CPU, leaving the output
folder empty; good files exit 0 and leave exactly the rig file. The exit status is the number
of failures.

Runs are bounded by the CPU time they use (measured with ``os.wait4`` and enforced with
``RLIMIT_CPU``), not by wall-clock time, so a busy machine cannot fail them: on 2 cores shared
with other jobs a refusal that needs 2.3 s alone took 10.1 s of wall-clock time. A run that
sleeps or blocks is still killed after ``HANG_BOUND`` wall-clock seconds.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import make_corpus  # noqa: E402

#: CPU seconds each run may use (startup included); the kernel stops it beyond.
CPU_LIMIT = 10.0
#: Wall-clock seconds after which a run is killed as hung (generous: for a loaded machine).
HANG_BOUND = 300.0
#: A small good key frame used as the other frame of each bad file.
PARTNER = make_corpus.GOOD_DIR / "square_4_curves.svg"
TOONRIG = [sys.executable, "-m", "toonrig.core.cli"]


@dataclass(frozen=True)
class Run:
    """One finished ``toonrig`` run."""

    argv: tuple[str, ...]
    code: int | None  # None: hung (killed after HANG_BOUND)
    stdout: str
    stderr: str
    seconds: float  # wall-clock, for the report only
    leftovers: tuple[str, ...]  # files in the output folder afterwards
    cpu: float = 0.0  # CPU seconds the run used (user + system)

    @property
    def lines(self) -> list[str]:
        return self.stderr.splitlines()

    def refused(self, expect: str | None) -> str:
        """Why this is not a clean refusal ("" if it is)."""
        if self.code is None:
            return f"hung: killed after {self.seconds:.1f} s"
        if self.code == -getattr(__import__("signal"), "SIGXCPU", 24) or self.cpu >= CPU_LIMIT:
            return f"used {self.cpu:.1f} s of CPU (the limit is {CPU_LIMIT:g} s)"
        if self.code == 0:
            return "exit status 0"
        if "Traceback" in self.stderr:
            return "traceback on stderr"
        if len(self.lines) != 1 or not self.lines[0].startswith("toonrig: error: "):
            return f"stderr is not one 'toonrig: error:' line: {self.stderr[:200]!r}"
        if expect is not None and expect not in self.lines[0]:
            return f"message lacks {expect!r}"
        if self.leftovers:
            return f"left files behind: {self.leftovers}"
        return ""

    def worked(self, output: str) -> str:
        """Why this is not a clean success ("" if it is)."""
        if self.code != 0:
            return f"exit status {self.code}: {self.stderr.strip()[-300:]!r}"
        if self.leftovers != (output,):
            return f"output folder holds {self.leftovers}"
        if "Traceback" in self.stderr or "Warning" in self.stderr:
            return f"stderr has {self.stderr[:200]!r}"
        return ""


def run(args: list[str], out_dir: Path | None = None, cpu_limit: float = CPU_LIMIT) -> Run:
    """Run ``toonrig *args`` in a subprocess; lists ``out_dir`` afterwards.

    The child's CPU time comes from ``os.wait4``; ``RLIMIT_CPU`` (set with ``prlimit`` right
    after the start, so no ``preexec_fn`` in a threaded parent) stops a spinning child.
    """
    argv = tuple(TOONRIG + [str(a) for a in args])
    start = time.perf_counter()
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(argv, stdout=out, stderr=err, stdin=subprocess.DEVNULL)
        _limit_cpu(proc.pid, cpu_limit)
        hung = False
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - start > HANG_BOUND:
                proc.kill()
                pid, status, usage = os.wait4(proc.pid, 0)
                hung = True
                break
            time.sleep(0.02)
        code: int | None = None if hung else os.waitstatus_to_exitcode(status)
        proc.returncode = -9 if code is None else code  # reaped here, not by Popen
        out.seek(0)
        err.seek(0)
        stdout = out.read().decode("utf-8", "replace")
        stderr = err.read().decode("utf-8", "replace")
    seconds = time.perf_counter() - start
    left = tuple(sorted(p.name for p in out_dir.iterdir())) if out_dir and out_dir.is_dir() else ()
    return Run(argv, code, stdout, stderr, seconds, left, usage.ru_utime + usage.ru_stime)


def _limit_cpu(pid: int, seconds: float) -> None:
    try:
        import resource

        limit = int(seconds) + 1
        resource.prlimit(pid, resource.RLIMIT_CPU, (limit, limit + 5))
    except (ImportError, AttributeError, OSError, ValueError):  # not Linux, or already gone
        pass


def rig(reference: Path, deformed: Path, work: Path, tag: str,
        cpu_limit: float = CPU_LIMIT, settings: tuple[tuple[str, int], ...] = ()
        ) -> tuple[Run, str]:
    """``toonrig rig REF DEF -o <fresh folder>/out.rig.json -q``; returns the run and file name.

    A file rigged against itself gets ``--allow-same`` (which the CLI otherwise asks for);
    ``settings`` become ``--set NAME=VALUE``.
    """
    out_dir = work / tag
    out_dir.mkdir(parents=True)
    name = "out.rig.json"
    same = ["--allow-same"] if Path(reference) == Path(deformed) else []
    sets = [arg for key, value in settings for arg in ("--set", f"{key}={value}")]
    return run(["rig", reference, deformed, "-o", out_dir / name, "-q", *same, *sets], out_dir,
               cpu_limit), name


def all_cases(work: Path) -> list[make_corpus.Case]:
    """Committed bad files, generated ones (in ``work/generated``), and the good files."""
    gen = work / "generated"
    gen.mkdir(parents=True)
    return make_corpus.committed_bad() + make_corpus.write_generated(gen) \
        + make_corpus.committed_good()


def run_corpus(work: Path, workers: int = 3) -> list[tuple[make_corpus.Case, list[Run], str]]:
    """Run every case; returns ``(case, runs, problem)`` with ``problem == ""`` when all is well."""
    cases = all_cases(work)

    def one(index_case: tuple[int, make_corpus.Case]) -> tuple[make_corpus.Case, list[Run], str]:
        index, case = index_case
        if case.expect is None:
            r, name = rig(case.path, case.path, work, f"{index}-self")
            return case, [r], r.worked(name)
        as_ref, _ = rig(case.path, PARTNER, work, f"{index}-ref", settings=case.settings)
        as_def, _ = rig(PARTNER, case.path, work, f"{index}-def", settings=case.settings)
        problem = as_ref.refused(case.expect) or as_def.refused(case.expect)
        return case, [as_ref, as_def], problem

    with ThreadPoolExecutor(workers) as pool:
        results = list(pool.map(one, enumerate(cases)))
    for a, b in make_corpus.PAIRS:
        r, name = rig(make_corpus.GOOD_DIR / a, make_corpus.GOOD_DIR / b, work, f"pair-{a}-{b}")
        results.append((make_corpus.Case(f"{a} -> {b}", make_corpus.GOOD_DIR / a, None), [r],
                        r.worked(name)))
    return results


def line(case: make_corpus.Case, runs: list[Run], problem: str) -> str:
    """One short line about one case."""
    kind = "good" if case.expect is None else "bad "
    roles = ("self",) if len(runs) == 1 else ("ref", "def")
    times = " | ".join(f"{role} {r.code} {r.seconds:.1f}s/{r.cpu:.1f}cpu"
                       for role, r in zip(roles, runs, strict=True))
    said = runs[-1].lines[-1] if runs[-1].lines else "(no message)"
    if case.expect is None and not problem:
        said = "rigged"
    verdict = "OK  " if not problem else "FAIL"
    text = f"{verdict} {kind} {case.name:36s} {times} | {said}"
    if problem:
        text += f"  <-- {problem}"
    return text[:220]


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="toonrig-corpus-") as tmp:
        start = time.perf_counter()
        results = run_corpus(Path(tmp))
        for case, runs, problem in results:
            text = line(case, runs, problem).replace(tmp + "/", "")
            print(text.replace(str(make_corpus.HERE) + "/", ""), flush=True)
        failures = sum(1 for *_, p in results if p)
        print(f"{len(results) - failures} passed, {failures} failed "
              f"({time.perf_counter() - start:.0f} s)")
    return min(failures, 100)


if __name__ == "__main__":
    sys.exit(main())
