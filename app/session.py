"""Save and load the session (the rig file), unsaved-changes prompts and the autosave.

A session is the rig with the animator's pose; :func:`toonrig.core.rigfile.save_rig` writes
it atomically and :func:`~toonrig.core.rigfile.load_rig` restores both drawings, the handles
and the pose. Pose edits since the last save (the undo stack is not clean) are unsaved
changes: quitting, opening another file or solving again asks Save / Discard / Cancel. The
autosave (every minute and after each drag) goes to ``autosave.rig.json`` under
``QStandardPaths.AppDataLocation``; a clean quit deletes it, so finding it at start means the
last session ended in a crash, and recovery is offered.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtCore import QObject, QStandardPaths, QTimer
from PySide6.QtWidgets import QFileDialog

from toonrig.core.errors import ToonrigError
from toonrig.core.rigfile import OutsideFolderError, load_rig, save_rig

if TYPE_CHECKING:
    from .studio import Studio

RIG_FILTER = "toonrig rigs (*.rig.json *.json);;All files (*)"
RIG_SUFFIX = ".rig.json"
AUTOSAVE_NAME = "autosave.rig.json"
#: Autosave period in milliseconds.
AUTOSAVE_MS = 60_000


def default_autosave_path() -> Path:
    """``<AppDataLocation>/autosave.rig.json`` (the folder is created when first written)."""
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation)
    return Path(base or Path.home() / ".toonrig") / AUTOSAVE_NAME


class Session(QObject):
    """The rig file behind the window: path, dirty state, save / open / autosave."""

    def __init__(self, studio: Studio, autosave_path: Path | None = None) -> None:
        super().__init__(studio)
        self.studio = studio
        self.window = studio.window
        self.model = studio.model
        self.autosave_path = autosave_path or default_autosave_path()
        self.timer = QTimer(self)
        self.timer.setInterval(AUTOSAVE_MS)
        self.timer.timeout.connect(self.autosave)
        self.timer.start()
        self.last_autosave_s = float("nan")

    @property
    def path(self) -> Path | None:
        """The rig file of the session (the model's ``path``)."""
        return self.model.path

    @path.setter
    def path(self, path: Path | None) -> None:
        self.model.path = path

    @property
    def dirty(self) -> bool:
        """Pose edits not yet saved (the model's ``dirty``)."""
        return self.model.dirty

    # --- saving --------------------------------------------------------------------------------

    def save(self, path: str | Path | None = None) -> bool:
        """Save the rig (to ``path``, else its file, else ask for one); ``True`` if written."""
        rig = self.studio.rig
        if rig is None:
            self.window.show_error("Nothing to save", "Solve first: there is no rig yet.")
            return False
        if path is None and self.path is None:
            return self.save_as()
        target = Path(path) if path is not None else self.path
        assert target is not None
        try:
            save_rig(rig, target)
        except ToonrigError as error:
            self.window.show_error("Cannot save the rig", str(error))
            return False
        except OSError as error:
            self.window.show_error("Cannot save the rig", f"{target}: {error.strerror or error}")
            return False
        self.path = target
        self._remember(target)
        self.studio.undo.setClean()
        self.window.settings.setValue("last_rig_dir", str(target.parent))
        self.window.statusBar().showMessage(f"Saved {target}", 5000)
        self.studio.update_titles()
        return True

    def save_as(self) -> bool:
        """Ask for a file name and save there."""
        if self.studio.rig is None:
            return self.save()
        start = self.path or Path(str(self.window.settings.value(
            "last_rig_dir", str(Path.home())))) / self.suggested_name()
        chosen, _ = QFileDialog.getSaveFileName(self.window, "Save rig", str(start), RIG_FILTER)
        if not chosen:
            return False
        if not chosen.endswith(".json"):
            chosen += RIG_SUFFIX
        return self.save(chosen)

    def suggested_name(self) -> str:
        rig = self.studio.rig
        name = rig.reference.name.rsplit(".", 1)[0] if rig is not None else "untitled"
        return f"{name}{RIG_SUFFIX}"

    def maybe_discard(self) -> bool:
        """Before dropping the session: ``True`` to go on (saved / discarded), ``False`` to stop."""
        if not self.dirty:
            return True
        answer = self.window.ask_unsaved()
        if answer == "save":
            return self.save()
        return answer == "discard"

    def _remember(self, path: Path) -> None:
        """List the rig in File ▸ Recent Files."""
        from .files import add_recent

        add_recent(self.window.settings, str(Path(path).resolve()), "")
        self.window.menus.refresh_recent()

    # --- opening -------------------------------------------------------------------------------

    def open_dialog(self) -> bool:
        """File ▸ Open Rig…"""
        if not self.maybe_discard():
            return False
        start = str(self.window.settings.value("last_rig_dir", str(Path.home())))
        chosen, _ = QFileDialog.getOpenFileName(self.window, "Open rig", start, RIG_FILTER)
        return bool(chosen) and self.open(chosen, ask=False)

    def open(self, path: str | Path, ask: bool = True, keep_path: bool = True) -> bool:
        """Open a rig file: both drawings, the handles and the saved pose."""
        if ask and not self.maybe_discard():
            return False
        path = Path(path)
        try:
            try:  # the autosave is the app's own file; any other rig is asked about
                rig = load_rig(path, allow_outside=not keep_path)
            except OutsideFolderError as outside:
                if not self.window.ask_allow_outside(str(outside)):
                    return False
                rig = load_rig(path, allow_outside=True)
        except ToonrigError as error:
            self.window.show_error("Cannot open the rig", str(error).splitlines()[0])
            return False
        self.studio.load_session(rig)
        self.path = path if keep_path else None
        if keep_path:
            self.window.settings.setValue("last_rig_dir", str(path.parent))
            self._remember(path)
        self.studio.update_titles()
        self.window.statusBar().showMessage(
            f"Opened {path.name}: {rig.n_handles} handles"
            f"{', with a saved pose' if rig.pose is not None else ''}.", 8000)
        return True

    # --- autosave ------------------------------------------------------------------------------

    def autosave(self) -> bool:
        """Write the session to the autosave file if it has unsaved changes."""
        rig = self.studio.rig
        if rig is None or not self.dirty:
            return False
        start = time.perf_counter()
        try:
            self.autosave_path.parent.mkdir(parents=True, exist_ok=True)
            save_rig(rig, self.autosave_path)
        except (ToonrigError, OSError) as error:  # never interrupt the animator for this
            self.window.statusBar().showMessage(f"Autosave failed: {error}", 5000)
            return False
        self.last_autosave_s = time.perf_counter() - start
        self.window.settings.setValue("autosave_source", str(self.path or ""))
        return True

    def clear_autosave(self) -> None:
        """Delete the autosave (a clean quit)."""
        with contextlib.suppress(OSError):
            self.autosave_path.unlink()
        self.window.settings.remove("autosave_source")

    def offer_recovery(self) -> bool:
        """At start: if an autosave survived a crash, offer to restore it."""
        if not self.autosave_path.exists():
            return False
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(self.autosave_path.stat().st_mtime))
        if not self.window.ask_recover(when):
            self.clear_autosave()
            return False
        source = str(self.window.settings.value("autosave_source", "") or "")
        if not self.open(self.autosave_path, ask=False, keep_path=False):
            return False
        self.path = Path(source) if source else None
        self.studio.mark_recovered()
        self.studio.update_titles()
        return True
