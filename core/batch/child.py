"""The process of one batch job (started by :mod:`toonrig.core.batch.isolate`).

:func:`run_request` is the first thing the job's process runs: it leaves the terminal's
process group (Ctrl-C is the batch's to handle), sends fd 1 and 2 to the job's stderr file,
caps its own address space (``RLIMIT_AS``), solves without the solver's helper process
(:func:`toonrig.core.solver.helper.disable`), runs :func:`toonrig.core.batch.job.run_job` and
writes the result as JSON to the job's result file. ``python -m toonrig.core.batch.child``
does the same with the request read from stdin.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
from typing import Any


def limit_memory(megabytes: int) -> bool:
    """Cap this process's address space at ``megabytes`` (``0``: no cap).

    Returns ``False`` where ``resource`` is missing (Windows): the job then runs uncapped.
    """
    if megabytes <= 0:
        return True
    try:
        import resource
    except ImportError:  # pragma: no cover - Windows
        return False
    limit = megabytes * 1024 * 1024
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    return True


def _detach(stderr_path: str) -> None:
    if hasattr(os, "setsid"):
        # (OSError: already a session leader, when started with start_new_session)
        with contextlib.suppress(OSError):
            os.setsid()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    fd = os.open(stderr_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o600)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(fd, 1)  # stray prints (libraries, warnings) too: the result has a file of its own
    os.dup2(fd, 2)
    os.close(fd)


def run_request(request: dict[str, Any]) -> None:
    """Run one job in this (its own) process; see the module docstring."""
    _detach(request["stderr_path"])
    # everything a job imports, loaded before the cap (a no-op in a process forked from the
    # pool's server, which loaded it once): a module compiled under the cap could fail as a
    # SyntaxError instead of the MemoryError that says what happened
    from ..solver import helper
    from . import warm  # noqa: F401
    from .job import job_from_dict, run_job
    from .stamp import Keys

    helper.disable()  # the cores run jobs side by side; the memory limit bounds the whole job
    limit_memory(int(request.get("memory_mb", 0)))

    result = run_job(job_from_dict(request["job"]), Keys(**request["keys"]),
                     solve=bool(request.get("solve", True)))
    with open(request["result_path"], "w", encoding="utf-8") as handle:
        json.dump(result, handle)


def main() -> int:
    """``python -m toonrig.core.batch.child``: the request as JSON on stdin."""
    run_request(json.loads(sys.stdin.read()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
