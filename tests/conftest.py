"""Test setup: headless Qt, shared fixtures and paths."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

# GUI tests run offscreen, with no display (set before anything imports Qt; an empty value
# counts as unset: Qt would abort looking for a display).
if not os.environ.get("QT_QPA_PLATFORM"):
    os.environ["QT_QPA_PLATFORM"] = "offscreen"
# ... and never read or write the user's own settings, autosave or cache: an autosave the
# app left in the real data folder would open its recovery question in a test and wait forever.
_HOME = tempfile.mkdtemp(prefix="toonrig-tests-")
for _name in ("XDG_DATA_HOME", "XDG_CONFIG_HOME", "XDG_CACHE_HOME"):
    os.environ[_name] = os.path.join(_HOME, _name.lower())

FIXTURES = Path(__file__).parent / "fixtures"


@pytest.fixture
def fixtures() -> Path:
    """Folder of hand-written test SVGs."""
    return FIXTURES


@pytest.fixture
def examples() -> Path:
    """Folder of the bundled example key frames (installed with the package)."""
    from toonrig.resources import examples_dir

    return examples_dir()


@pytest.fixture
def settings(tmp_path: Path):
    """Private QSettings for one app test (an INI file in the test's folder)."""
    from PySide6.QtCore import QSettings

    return QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)


@pytest.fixture
def errors(monkeypatch) -> list:
    """Dialogs the main window would show, recorded as ``(title, message)`` instead."""
    from toonrig.app.window import MainWindow

    seen: list = []
    monkeypatch.setattr(MainWindow, "show_error",
                        lambda self, title, message, details="": seen.append((title, message)))
    return seen
