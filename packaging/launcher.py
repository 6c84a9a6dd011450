"""Entry script of the frozen toonrig bundle: the ``toonrig`` console script, frozen.

Same behaviour as ``toonrig = toonrig.core.cli:main``: no arguments (or two SVG files) open
the app; ``rig``, ``export``, ``pose`` are the command line.

``multiprocessing.freeze_support()`` comes first: the app solves in a child process started by a
fork server (``toonrig.app.solve_process``), and in a frozen bundle the fork server and its
children are this same executable, started with multiprocessing's own arguments.
``freeze_support`` recognises those arguments, runs the fork server / child and exits, so they
never reach the command-line parser. Only then may the app use child processes when frozen
(``TOONRIG_FROZEN_CHILDREN``, read by ``toonrig.app.solve_process``).
"""

import multiprocessing
import os
import sys

if __name__ == "__main__":
    multiprocessing.freeze_support()
    # Tell toonrig.app.solve_process that child processes are safe in this bundle (set it to 0
    # to make the app solve in a thread instead).
    os.environ.setdefault("TOONRIG_FROZEN_CHILDREN", "1")
    from toonrig.core.cli import main

    sys.exit(main())
