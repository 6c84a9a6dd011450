"""A helper process for the reverse graph cut, so both one-way cuts run at once (issue 16).

Each iteration labels the reference samples (forward) and the deformed samples (reverse) with
the same pool (thesis eqs. 4.1-4.5 in each direction); the two cuts are independent, and gco
holds Python's lock through every expansion move, so threads cannot overlap them. On a machine
with two cores or more, with ``Config.parallel_cuts`` on (the default), a big drawing's
reverse cut therefore goes to one helper process while this one computes the forward data
costs and cuts forward (docs/solver.md, "Round 8"). The helper is
``python -m toonrig.core.solver.helper`` talking over two pipes
(:class:`multiprocessing.connection.Connection`): no fork of a process that runs threads, and,
unlike ``multiprocessing``'s "spawn", no second run of the app's main script. The helper runs
the very same :func:`.graphcut.expand` on the very same arrays, so the labellings are those of
the serial solve, bit for bit (tested).

The helper starts as a solve that will have big cuts begins (:func:`prestart`: its start-up
then runs on the other core beside the sampling and the candidates) and serves every later
solve of this process. Tables of a megabyte or more go through a file in ``/dev/shm``
(:class:`SharedCut`) rather than the pipe. A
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
import tempfile
import threading
from dataclasses import dataclass, field, replace
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from ..config import Config
from .graphcut import CutProblem, Labelling
from .kernels import cores

#: Seconds between two looks at the cancel event (and progress heartbeats) while waiting.
POLL_SECONDS = 0.05
#: Where big tables go (:class:`SharedCut`); memory-backed on Linux. Elsewhere, the pipe.
SHARED_FOLDER = "/dev/shm"
#: Smallest table (bytes) sent by a file rather than through the pipe.
SHARED_MIN_BYTES = 1 << 20
#: Helpers in a row that may die before their first answer (a broken install, a module in
#: the way) before this process stops starting them and cuts everything here.
MAX_START_FAILURES = 2


def wanted(entries: int, config: Config, last: tuple[float, int] | None = None) -> bool:
    """Whether a cut of ``entries`` data-cost entries (sites x labels) goes to the helper:
    a solve's first cut when it has at least ``parallel_min_entries``; a later one when the
    solve's last forward cut, ``last`` = (seconds, entries), scaled to ``entries``, took at
    least ``parallel_min_seconds``: the two directions' cuts are about as big, and what a
    cut costs is known best by timing one (its sites, neighbours and moves count, not only
    its entries)."""
    big = entries >= config.parallel_min_entries if last is None else (
        last[0] * entries / max(1, last[1]) >= config.parallel_min_seconds)
    # POSIX with a shared-memory folder: elsewhere the tables would go through the pipe,
    # which measured slower than one process (docs/solver.md, "Round 7")
    return (config.parallel_cuts and big and cores() >= 2 and os.name == "posix"
            and os.path.isdir(SHARED_FOLDER) and not getattr(sys, "frozen", False)
            and _HELPER.usable)


class _ParentGone:
    """The helper's cancel: set once the process that started it is gone (killed), so an
    orphaned helper stops at its next expansion move instead of finishing the cut."""

    def __init__(self) -> None:
        self._parent = os.getppid()

    def is_set(self) -> bool:
        return os.getppid() != self._parent


def _serve(inbox: Connection, outbox: Connection) -> None:  # pragma: no cover - the helper
    """The helper's loop: one :class:`.graphcut.CutProblem` solved per message until the pipe
    closes (or the process that started it is gone)."""
    orphaned = _ParentGone()
    while True:
        try:
            message = inbox.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        try:
            answer: tuple[str, Any] = ("ok", unpack(message).solve(orphaned))
        except Exception as exc:  # noqa: BLE001 - reported to the caller, which cuts itself
            answer = ("error", f"{type(exc).__name__}: {exc}")
        del message  # the table's memory goes back while the helper waits for the next
        try:
            outbox.send(answer)
        except (BrokenPipeError, OSError):
            return


@dataclass(frozen=True)
class SharedCut:
    """A :class:`.graphcut.CutProblem` whose data-cost table travels in a file in shared
    memory (``/dev/shm``) rather than through the pipe: a 2,500 x 2,000 table is 40 MB,
    which a pipe moves at a few hundred MB/s while this process waits (docs/solver.md,
    "Round 8"). The helper reads the file and deletes it."""

    path: str
    shape: tuple[int, int]
    problem: CutProblem  # its ``data`` an empty placeholder


def pack(problem: CutProblem) -> CutProblem | SharedCut | None:
    """What :meth:`Helper.submit` sends: small tables as they are, big ones by a file in
    :data:`SHARED_FOLDER` (created private and new, never an existing path); ``None`` when
    a big table cannot be shared (the folder is missing or full), and the caller cuts it
    itself rather than push it through the pipe."""
    data = problem.data
    if data.nbytes < SHARED_MIN_BYTES:
        return problem
    if data.dtype != np.float64 or not os.path.isdir(SHARED_FOLDER):
        return None
    try:
        handle, path = tempfile.mkstemp(prefix="toonrig-cut-", suffix=".f64", dir=SHARED_FOLDER)
    except OSError:
        return None
    try:
        with os.fdopen(handle, "wb") as out:
            np.ascontiguousarray(data).tofile(out)
    except BaseException as exc:  # a full folder, or an interrupt: no file left behind
        with contextlib.suppress(OSError):
            os.unlink(path)
        if isinstance(exc, OSError):
            return None
        raise
    light = replace(problem, data=np.zeros((0, data.shape[1])))
    return SharedCut(path, (int(data.shape[0]), int(data.shape[1])), light)


def unpack(message: CutProblem | SharedCut) -> CutProblem:
    """The problem :func:`pack` sent, its table mapped from the file (no copy: the file's
    memory is the table's until the problem is dropped; copy-on-write, as gco takes only
    writeable arrays), the file's name deleted."""
    if not isinstance(message, SharedCut):
        return message
    try:
        data = np.memmap(message.path, dtype=np.float64, mode="c", shape=message.shape)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(message.path)
    return replace(message.problem, data=data)


def discard(message: CutProblem | SharedCut) -> None:
    """Delete the file of a message the helper will not read."""
    if isinstance(message, SharedCut):
        with contextlib.suppress(OSError):
            os.unlink(message.path)


@dataclass
class Pending:
    """A cut sent to the helper: :meth:`result` waits for it."""

    helper: Helper
    problem: CutProblem
    _done: bool = field(default=False, init=False)

    def result(self, cancel: Any = None) -> Labelling:
        """The labelling (``cancelled`` set when ``cancel`` stopped the wait).

        ``cancel`` is a ``threading.Event`` or a :class:`~.progress.Watch`; it is checked (a
        watch also reports progress) every :data:`POLL_SECONDS`. One wait per cut: a second
        call (after an error or an interrupt in the first) returns a cancelled labelling and
        leaves the helper, which may serve another solve by then, alone.
        """
        done, self._done = self._done, True  # set first: the wait may raise
        answer = None if done else self.helper.wait(cancel)
        if answer is None:  # cancelled (the helper was stopped mid-cut), or waited for already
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
        self._answered = False  # whether the running helper has answered a cut yet
        self._failures = 0  # helpers in a row that died before their first answer
        self._outstanding: CutProblem | SharedCut | None = None  # the message being cut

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
                # -P: the working folder is not put on the helper's path (a ``numpy.py``
                # there would break the helper alone; the caller, a console script, is immune)
                [sys.executable, "-P", "-m", "toonrig.core.solver.helper", str(down_read),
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
        self._answered = False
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
        cannot start, and the caller cuts itself. A table sent through shared memory is then
        the pending problem's too (``Pending.problem.data`` maps the same file, so the table
        is in memory once for both processes)."""
        if not self._busy.acquire(blocking=False):
            return None
        with self._lock:
            try:
                if not self._start():
                    raise OSError("no helper")
                assert self._send is not None
                message = pack(problem)
                if message is None:  # too big for the pipe and no shared memory: cut here
                    self._busy.release()
                    return None
                try:
                    if isinstance(message, SharedCut):  # this process reads the same memory
                        problem = replace(problem, data=np.memmap(
                            message.path, dtype=np.float64, mode="c", shape=message.shape))
                except BaseException:
                    discard(message)
                    raise
                self._outstanding = message
                # sent from a thread: a helper still importing (or a full pipe) must not
                # hold this solve, whose cancel is checked while it waits for the answer
                threading.Thread(target=_send_quietly,
                                 args=(self._send, message, self._process),
                                 name="toonrig-helper-send", daemon=True).start()
            except BaseException as exc:  # a helper that died or cannot take it, or an
                self._stop()  # interrupt while the table was written: free the helper
                self._discard_outstanding()
                self._busy.release()
                if not isinstance(exc, Exception):
                    raise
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
                conn = self._conn
                try:
                    if conn is None:  # closed meanwhile (at exit): cut here
                        return "helper closed"
                    if conn.poll(POLL_SECONDS):
                        status, value = conn.recv()
                        self._answered, self._failures = True, 0
                        return value if status == "ok" else str(value)
                except (EOFError, OSError, TypeError) as exc:  # it died: a new one next time
                    with self._lock:  # (TypeError: closed under this poll, at exit)
                        if not self._answered:
                            self._failures += 1
                            self.usable = self._failures < MAX_START_FAILURES
                        self._stop()
                    return f"helper lost: {exc}"
        except BaseException:  # an interrupt (or a progress callback's error) mid-wait:
            with self._lock:  # stop the helper, whose answer would be read as the next cut's
                self._stop()
            raise
        finally:
            self._discard_outstanding()
            self._busy.release()

    def _discard_outstanding(self) -> None:
        """Delete the file of the message last sent (gone already if the helper read it)."""
        outstanding, self._outstanding = self._outstanding, None
        if outstanding is not None:
            discard(outstanding)

    def prestart(self) -> None:
        """Start the helper now (it imports toonrig and gco, about half a second of the
        other core) so that it is ready by the first big cut; nothing if it runs or is busy."""
        if not self._busy.acquire(blocking=False):
            return
        try:
            with self._lock:
                self._start()
        finally:
            self._busy.release()

    def close(self) -> None:
        """Stop the helper (at exit; a later big cut starts a new one)."""
        with self._lock:
            # an idle helper is asked to leave; one that may be reading a table (a send thread
            # still writing) is only terminated: a second write could wait on a full pipe
            if self._send is not None and self._outstanding is None:
                with contextlib.suppress(OSError, ValueError, TypeError):
                    self._send.send(None)
            self._stop()
            self._discard_outstanding()


def _send_quietly(connection: Connection, message: Any,
                  process: subprocess.Popen | None) -> None:
    """Send ``message``; a helper that died or was stopped meanwhile is noticed by the wait
    (it finds the pipe closed) and the cut runs in this process. A stop that closes the
    connection while this thread writes makes ``multiprocessing`` raise ``TypeError`` (its
    handle is ``None``), which means the same. A message that cannot be sent at all (out of
    memory while pickling it) stops the helper, which would otherwise wait for it while
    this process waits for the answer: the wait then finds the pipe closed too."""
    try:
        connection.send(message)
    except (OSError, ValueError, TypeError):
        pass
    except Exception:  # noqa: BLE001 - never answered: make the wait see it
        if process is not None:
            with contextlib.suppress(OSError):
                process.terminate()


def _cancelled(cancel: Any) -> bool:
    # a progress Watch is an Event whose ``is_set`` also sends a heartbeat
    return cancel is not None and bool(cancel.is_set())


_HELPER = Helper()
atexit.register(_HELPER.close)


def prestart(entries: int, config: Config) -> None:
    """Start this process's helper ahead of time if cuts of ``entries`` sites x labels
    will go to it (:func:`wanted`): its start-up then overlaps the sampling and the
    candidates instead of delaying the first cut."""
    if wanted(entries, config):
        _HELPER.prestart()


def disable() -> None:
    """No helper in this process from now on: every cut runs here. A batch job calls it
    (docs/batch.md): jobs already run side by side on the cores, and a job's memory limit
    (``RLIMIT_AS``, which a helper would inherit as a limit of its own) must bound the
    whole job."""
    _HELPER.usable = False


def submit(problem: CutProblem) -> Pending | None:
    """:meth:`Helper.submit` on this process's helper."""
    return _HELPER.submit(problem)


__all__ = ["Helper", "Pending", "SharedCut", "cores", "disable", "pack", "prestart", "submit",
           "unpack", "wanted"]

if __name__ == "__main__":  # pragma: no cover - the helper process
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the solve that started it decides
    from toonrig.core.solver.helper import _serve as serve

    with contextlib.suppress(ImportError):  # loaded now, while the caller samples
        import gco  # noqa: F401
    serve(Connection(int(sys.argv[1]), writable=False),
          Connection(int(sys.argv[2]), readable=False))
