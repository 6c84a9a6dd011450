"""Remembering the main window between sessions: solver settings, geometry, dock layout."""

from __future__ import annotations

import contextlib
import json

from PySide6.QtCore import QSettings
from PySide6.QtWidgets import QMainWindow

from .config_panel import ConfigPanel


def restore_window_settings(settings: QSettings, panel: ConfigPanel,
                            window: QMainWindow) -> None:
    """Load the solver settings, the display interval, window geometry and dock state."""
    raw = settings.value("config", "")
    if isinstance(raw, str) and raw:
        with contextlib.suppress(ValueError):
            panel.set_values(json.loads(raw))
    delay = settings.value("step_delay_ms")
    if delay is not None:
        with contextlib.suppress(TypeError, ValueError):
            panel.step_delay.setValue(int(delay))
    geometry = settings.value("geometry")
    if geometry is not None:
        window.restoreGeometry(geometry)
    state = settings.value("window_state")
    if state is not None:
        window.restoreState(state)


def save_window_settings(settings: QSettings, panel: ConfigPanel, window: QMainWindow) -> None:
    """Remember the solver settings (only those changed), geometry and dock state."""
    settings.setValue("config", json.dumps(panel.changed_values()))
    settings.setValue("step_delay_ms", panel.step_delay.value())
    settings.setValue("geometry", window.saveGeometry())
    settings.setValue("window_state", window.saveState())
    settings.sync()
