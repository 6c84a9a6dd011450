"""Type-check with ``toonrig.*`` imports resolved (``python tools/mypy_resolved.py``).

The ``mypy`` configured in ``pyproject.toml`` checks ``core/`` and ``app/`` as top-level
packages, so every ``from toonrig.core... import X`` is unresolved there and ``X`` is ``Any``
(``ignore_missing_imports``): the app's types of core objects (``Rig``, ``SolveResult``,
``Snapshot``) are not checked across modules. This script lays the folders out as the
installed package (``toonrig/core``, ``toonrig/app``, ``toonrig/resources`` as symlinks in a
temporary folder) and runs mypy on it with the same options, so those types are checked.
Exit status is mypy's.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("core", "app", "resources")


def main(argv: list[str]) -> int:
    with tempfile.TemporaryDirectory(prefix="toonrig-mypy-") as tmp:
        pkg = Path(tmp) / "toonrig"
        pkg.mkdir()
        for name in PACKAGES:
            os.symlink(ROOT / name, pkg / name, target_is_directory=True)
        cmd = [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"),
               "--namespace-packages", "--explicit-package-bases",
               "-p", "toonrig.core", "-p", "toonrig.app", *argv]
        return subprocess.call(cmd, cwd=tmp)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
