"""A helper process for the reverse graph cut, so both one-way cuts run at once (issue 16).

Each iteration labels the reference samples (forward) and the deformed samples (reverse) with
the same pool (thesis eqs. 4.1-4.5 in each direction); the two cuts are independent, and gco
holds Python's lock through every expansion move, so threads cannot overlap them. On a machine
with two cores or more, with ``Config.parallel_cuts`` on (off by default: on this project's
2-core machine it did not pay for the whole command, docs/solver.md "Round 7"), a big drawing's
reverse cut therefore goes to one helper process while this one cuts forward. The helper is
``python -m toonrig.core.solver.helper`` talking over two pipes
(:class:`multiprocessing.connection.Connection`): no fork of a process that runs threads, and,
unlike ``multiprocessing``'s "spawn", no second run of the app's main script. The helper runs
the very same :func:`.graphcut.expand` on the very same arrays, so the labellings are those of
the serial solve, bit for bit (tested).

The helper starts on the first big cut and then serves every later solve of this process. A
cancel stops the helper at once (it is terminated; the next big cut starts a new one), so
cancelling stays as quick as between two moves of a serial cut. Whatever goes wrong with the
helper (it cannot start or import toonrig, dies, or this is a frozen bundle, which has no
``python -m``) the cut runs here instead: slower, never different.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from ..config import Config
from .graphcut import CutProblem, Labelling

#: Seconds between two looks at the cancel event (and progress heartbeats) while waiting.
POLL_SECONDS = 0.05


def cores() -> int:
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def wanted(entries: int, config: Config) -> bool:
    """Whether a cut of ``entries`` data-cost entries (sites x labels) goes to the helper."""
    return (config.parallel_cuts and entries >= config.parallel_min_entries and cores() >= 2
            and not getattr(sys, "frozen", False) and _HELPER.usable)


def _serve(inbox: Connection, outbox: Connection) -> None:  # pragma: no cover - the helper
    """The helper's loop: one :class:`.graphcut.CutProblem` solved per message until the pipe
    closes."""
    while True:
        try:
            problem = inbox.recv()
        except (EOFError, OSError):
            return
        if problem is None:
            return
        try:
            answer: tuple[str, Any] = ("ok", problem.solve())
        except Exception as exc:  # noqa: BLE001 - reported to the caller, which cuts itself
            answer = ("error", f"{type(exc).__name__}: {exc}")
        try:
            outbox.send(answer)
        except (BrokenPipeError, OSError):
            return


@dataclass
class Pending:
    """A cut sent to the helper: :meth:`result` waits for it."""

    helper: Helper
    problem: CutProblem

    def result(self, cancel: Any = None) -> Labelling:
        """The labelling (``cancelled`` set when ``cancel`` stopped the wait).

        ``cancel`` is a ``threading.Event`` or a :class:`~.progress.Watch`; it is checked (a
        watch also reports progress) every :data:`POLL_SECONDS`.
        """
        answer = self.helper.wait(cancel)
        if answer is None:  # cancelled: the helper was stopped mid-cut
            sites = self.problem.data.shape[0]
            return Labelling(np.zeros(sites, np.int64), float("inf"), cancelled=True)
        if isinstance(answer, Labelling):
            return answer
        return self.problem.solve(cancel)  # the helper failed: the same cut here


class Helper:
    """The one helper process of this process (:data:`_HELPER`); thread-safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._busy = threading.Lock()
        self._process: subprocess.Popen | None = None
        self._send: Connection | None = None  # to the helper
        self._conn: Connection | None = None  # from the helper
        self.usable = True  # False once it could not start: cut here from then on
        self.started = 0  # processes started (tests)

    def _start(self) -> bool:
        if self._process is not None and self._process.poll() is None:
            return True
        self._stop()
        try:
            down_read, down_write = os.pipe()  # this process -> the helper
            up_read, up_write = os.pipe()  # the helper -> this process
        except OSError:
            self.usable = False
            return False
        try:
            process = subprocess.Popen(
                [sys.executable, "-m", "toonrig.core.solver.helper", str(down_read),
                 str(up_write)],
                pass_fds=(down_read, up_write), stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        except Exception:  # noqa: BLE001 - no helper on this machine: cut here
            for fd in (down_write, up_read):
                os.close(fd)
            self.usable = False
            return False
        finally:  # the helper's ends are the helper's
            os.close(down_read)
            os.close(up_write)
        self._process = process
        self._send = Connection(down_write, readable=False)
        self._conn = Connection(up_read, writable=False)
        self.started += 1
        return True

    def _stop(self) -> None:
        process, self._process = self._process, None
        for conn in (self._send, self._conn):
            if conn is not None:
                with contextlib.suppress(OSError):
                    conn.close()
        self._send = self._conn = None
        if process is not None:
            if process.poll() is None:
                process.terminate()
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:  # pragma: no cover - a stuck helper
                process.kill()
                process.wait()

    def submit(self, problem: CutProblem) -> Pending | None:
        """Send ``problem`` to the helper; ``None`` when it is busy (another solve's cut) or
        cannot start, and the caller cuts itself."""
        if not self._busy.acquire(blocking=False):
            return None
        with self._lock:
            try:
                if not self._start():
                    raise OSError("no helper")
                assert self._send is not None
                self._send.send(problem)
            except Exception:  # noqa: BLE001 - a helper that died or cannot take it
                self._stop()
                self._busy.release()
                return None
        return Pending(self, problem)

    def wait(self, cancel: Any) -> Labelling | str | None:
        """The helper's answer to the last :meth:`submit`; ``None`` when cancelled (the helper
        is stopped), a message when it failed (the caller cuts itself)."""
        try:
            while True:
                if _cancelled(cancel):
                    with self._lock:
                        self._stop()
                    return None
                try:
                    assert self._conn is not None
                    if self._conn.poll(POLL_SECONDS):
                        status, value = self._conn.recv()
                        return value if status == "ok" else str(value)
                except (EOFError, OSError) as exc:  # it died: a new one next time
                    with self._lock:
                        self._stop()
                    return f"helper lost: {exc}"
        finally:
            self._busy.release()

    def close(self) -> None:
        """Stop the helper (at exit; a later big cut starts a new one)."""
        with self._lock:
            if self._send is not None:
                with contextlib.suppress(OSError):
                    self._send.send(None)
            self._stop()


def _cancelled(cancel: Any) -> bool:
    # a progress Watch is an Event whose ``is_set`` also sends a heartbeat
    return cancel is not None and bool(cancel.is_set())


_HELPER = Helper()
atexit.register(_HELPER.close)


def submit(problem: CutProblem) -> Pending | None:
    """:meth:`Helper.submit` on this process's helper."""
    return _HELPER.submit(problem)


__all__ = ["Helper", "Pending", "cores", "submit", "wanted"]

if __name__ == "__main__":  # pragma: no cover - the helper process
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the solve that started it decides
    from toonrig.core.solver.helper import _serve as serve

    serve(Connection(int(sys.argv[1]), writable=False),
          Connection(int(sys.argv[2]), readable=False))
