"""The solver in a child process, so the GUI's event loop never waits on the solver's GIL.

Threads alone are not enough: the solver's C extensions (gco, parts of numpy) hold Python's
GIL for tens of milliseconds at a time, which a thread-based solve shows as a stuttering window
(see ``benchmarks/app_latency.py``). The child runs :func:`child_main`, which iterates the
generator and sends every message down a pipe; nothing here imports Qt.

Messages (tuples) from the child: ``("snapshot", Snapshot)``, ``("progress", Progress)`` (from
inside a stage, at most 5 a second), ``("kept", Kept)`` (what the next solve of the same
drawings reuses, :mod:`toonrig.core.solver.reuse`; just before the result),
``("result", SolveResult|None)``,
``("error", is_user_error, one_line_message, traceback)``.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import sys
import traceback
from dataclasses import replace
from multiprocessing.connection import Connection
from typing import Any

from toonrig.core.config import Config
from toonrig.core.corrections import Corrections
from toonrig.core.drawing import Drawing, DrawnElement
from toonrig.core.errors import ToonrigError
from toonrig.core.solver.progress import Progress
from toonrig.core.solver.reuse import Kept

#: Start method: a fork server forks clean children from a process that has already imported
#: the solver (fast starts, and no fork of the multi-threaded GUI process).
START_METHOD = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
PRELOAD = ["toonrig.app.solve_process", "toonrig.core.solver"]
#: The solver runs at a lower scheduling priority, so the window (and the X server) get the CPU
#: first on a busy machine.
CHILD_NICENESS = 10

_context: Any = None
#: Set to "1" by the frozen bundle's entry point (``packaging/launcher.py``) once it has called
#: ``multiprocessing.freeze_support()``, which turns the fork server and its children (the
#: bundle's own executable started again) into solver processes instead of a second app.
FROZEN_CHILDREN_ENV = "TOONRIG_FROZEN_CHILDREN"


def _frozen_reason() -> str | None:
    """Why a frozen application cannot start children (``None`` if not frozen, or it can)."""
    if not getattr(sys, "frozen", False) or os.environ.get(FROZEN_CHILDREN_ENV) == "1":
        return None
    return "frozen application without multiprocessing.freeze_support()"


#: Why child processes cannot be used (``None`` while they can).
unavailable_reason: str | None = _frozen_reason()


def available() -> bool:
    """Whether solves can run in a child process (not after a failure; see ``_frozen_reason``)."""
    return unavailable_reason is None


def mark_unavailable(reason: str) -> None:
    """Remember that starting a child failed; later solves run in a thread."""
    global unavailable_reason
    unavailable_reason = reason


def context() -> Any:
    """The multiprocessing context used for solves (created once, with the solver preloaded)."""
    global _context
    if _context is None:
        _context = mp.get_context(START_METHOD)
        if START_METHOD == "forkserver":
            _context.set_forkserver_preload(PRELOAD)
    return _context


def warm_up() -> None:
    """Start the fork server now, so the first solve does not pay for importing the solver."""
    if START_METHOD == "forkserver" and available():
        from multiprocessing import forkserver

        try:
            context()
            forkserver.ensure_running()
        except (OSError, RuntimeError, ValueError) as error:
            mark_unavailable(f"{type(error).__name__}: {error}")


def portable(drawing: Drawing) -> Drawing:
    """A picklable copy of a drawing with what the solver reads (no document, no locators)."""
    elements = tuple(DrawnElement(e.tag, e.id, e.ctm, dict(e.style), None)
                     for e in drawing.elements)
    return replace(drawing, elements=elements, document=b"", warnings=())


def _send(conn: Connection, message: tuple[Any, ...]) -> bool:
    """Send to the parent; ``False`` once the parent has stopped listening (a cancel)."""
    try:
        conn.send(message)
        return True
    except (BrokenPipeError, EOFError, OSError):
        return False


def child_main(conn: Connection, cancel: Any, reference: Drawing, deformed: Drawing,
               config: Config, corrections: Corrections | None = None,
               kept: Kept | None = None, more_keys: tuple[Drawing, ...] = (),
               known: Any = None) -> None:
    """Body of the child process: iterate the solver and report through ``conn``.

    ``kept`` is what the parent's previous solve of these drawings left (a
    :class:`~toonrig.core.solver.reuse.Kept`); the new one is sent back before the result.
    ``more_keys`` (keys 2 ... N-1) make it a solve over many keys (issue 14), reusing the
    pairwise solves ``known`` instead."""
    try:
        with contextlib.suppress(OSError, AttributeError):
            os.nice(CHILD_NICENESS)
        from toonrig.core.solver import iter_solve
        from toonrig.core.solver.reuse import Reuse

        def progress(event: Progress) -> None:
            _send(conn, ("progress", event))

        reuse = Reuse(kept)
        if more_keys:  # one rig over many keys (issue 14), reusing earlier pairwise solves
            from toonrig.core.solver.keys import iter_solve_keys

            gen = iter_solve_keys(reference, (deformed, *more_keys), config, cancel,
                                  corrections, progress, known=known or ())
        else:
            gen = iter_solve(reference, deformed, config, cancel, corrections,
                             progress=progress, reuse=reuse)
        while True:
            try:
                snap = next(gen)
            except StopIteration as stop:
                if stop.value is not None and reuse.kept is not None and reuse.kept is not kept:
                    _send(conn, ("kept", reuse.kept))
                _send(conn, ("result", stop.value))
                break
            if not _send(conn, ("snapshot", snap)) or cancel.is_set():
                gen.close()
                _send(conn, ("result", None))
                break
    except ToonrigError as error:
        _send(conn, ("error", True, str(error), ""))
    except BaseException as error:  # noqa: BLE001 (report everything, the parent decides)
        message = f"{type(error).__name__}: {error}".splitlines()[0]
        _send(conn, ("error", False, message, traceback.format_exc()))
    finally:
        conn.close()
