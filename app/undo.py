"""Undo and redo of posing: one :class:`PoseCommand` per drag (or Reset Pose); over many
keys one :class:`KeyPosesCommand`."""

from __future__ import annotations

from PySide6.QtGui import QUndoCommand

from toonrig.core.keyposes import KeyPoses
from toonrig.core.pose import Pose

from .posing import PoseEditor


class PoseCommand(QUndoCommand):
    """Switch the editor between two (pose, target-is-posed) states.

    The first :meth:`redo` (run by ``QUndoStack.push``) re-applies the state the drag already
    showed, which is harmless and keeps redo exact.
    """

    def __init__(self, editor: PoseEditor, before: Pose | None, before_posed: bool,
                 after: Pose | None, after_posed: bool, text: str) -> None:
        super().__init__(text)
        self.editor = editor
        self.before = (before, before_posed)
        self.after = (after, after_posed)

    def redo(self) -> None:
        self.editor.apply_pose(*self.after)

    def undo(self) -> None:
        self.editor.apply_pose(*self.before)


class KeyPosesCommand(QUndoCommand):
    """Over many keys: switch the editor between two sets of posed keys and breakdowns, and
    show the time the edit was made at."""

    def __init__(self, editor: PoseEditor, before: KeyPoses, after: KeyPoses, t: float,
                 text: str) -> None:
        super().__init__(text)
        self.editor = editor
        self.before, self.after, self.t = before, after, float(t)

    def redo(self) -> None:
        self.editor.apply_key_poses(self.after, self.t)

    def undo(self) -> None:
        self.editor.apply_key_poses(self.before, self.t)
