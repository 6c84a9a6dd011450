"""`toonrig.core` never loads Qt, and the installed names are the namespaced ones."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import toonrig.core


def test_core_imports_no_qt() -> None:
    modules = [m.name for m in pkgutil.walk_packages(toonrig.core.__path__, "toonrig.core.")]
    assert modules, "no core modules found"
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}:\n"
        "    importlib.import_module(name)\n"
        "qt = ('PySide6', 'shiboken6', 'PyQt5', 'PyQt6')\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in qt)\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_bare_names_are_not_importable() -> None:
    code = ("import importlib.util as u; "
            "assert u.find_spec('core') is None and u.find_spec('app') is None")
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")


def test_every_parameter_is_documented() -> None:
    from dataclasses import fields
    from pathlib import Path

    from toonrig.core.config import Config

    doc = (Path(__file__).resolve().parents[1] / "docs" / "parameters.md").read_text()
    for f in fields(Config):
        row = next((line for line in doc.splitlines() if line.startswith(f"| `{f.name}` |")), "")
        assert row and not row.rstrip().endswith("|  |"), f"{f.name}: not in docs/parameters.md"
