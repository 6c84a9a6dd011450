"""Remembering the main window between sessions: solver settings, geometry, dock layout."""

from __future__ import annotations

import contextlib
import json
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .window import MainWindow


def restore_window_settings(window: MainWindow) -> None:
    """Load the solver settings, step delay, window geometry and dock state."""
    settings = window.settings
    raw = settings.value("config", "")
    if isinstance(raw, str) and raw:
        with contextlib.suppress(ValueError):
            window.panel.set_values(json.loads(raw))
    delay = settings.value("step_delay_ms")
    if delay is not None:
        window.panel.step_delay.setValue(int(delay))
    geometry = settings.value("geometry")
    if geometry is not None:
        window.restoreGeometry(geometry)
    state = settings.value("window_state")
    if state is not None:
        window.restoreState(state)


def save_window_settings(window: MainWindow) -> None:
    """Remember the solver settings (only those changed), geometry and dock state."""
    settings = window.settings
    settings.setValue("config", json.dumps(window.panel.changed_values()))
    settings.setValue("step_delay_ms", window.panel.step_delay.value())
    settings.setValue("geometry", window.saveGeometry())
    settings.setValue("window_state", window.saveState())
    settings.sync()
