"""The session as a Qt-free model: what is open, solved, posed and saved (napari's split).

:class:`SessionModel` holds the state the window, the posed pane, the timeline, the
corrections tool and the rig-file session share; each of them renders it and forwards
gestures to it, and listens to its events (``model.events.<field>.connect(fn)``, see
:mod:`toonrig.app.events`). Nothing here imports Qt.

Fields
------
reference, deformed : Drawing or None
    The open key frames.
config : Config
    The settings of the last solve started (or of the rig opened).
result : SolveResult or None
    The last completed solve (or the opened rig's).
solve_corrections : Corrections
    The corrections the current (or last) solve was started with; the rig is built with them.
rig : Rig or None
    The rig on screen (solved or opened, with the corrections previewed); its own ``pose``
    is ignored: :meth:`current_rig` gives it the animator's.
pose : Pose or None
    The animator's pose (``None``: none made).
target_posed : bool
    Whether the timeline's target is the animator's pose (else the solved one).
key_poses : KeyPoses
    Over many keys: the animator's posed keys and breakdowns (:mod:`toonrig.core.keyposes`);
    each key's "target posed" is in it.
t : float
    The timeline's time in [0, 1] (over N keys: [0, N - 1], or [0, N] with a loop).
easing : str
    The timeline's easing.
path : Path or None
    The rig file the session is saved in (``None``: never saved).
dirty : bool
    Pose edits not yet saved.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

from toonrig.core.config import Config
from toonrig.core.corrections import EMPTY, Corrections
from toonrig.core.drawing import Drawing
from toonrig.core.keyposes import EMPTY_POSES, KeyPoses
from toonrig.core.pose import Pose
from toonrig.core.rig import Rig
from toonrig.core.solver.result import SolveResult

from .events import EventedModel


class SessionModel(EventedModel):
    """The shared state of one window; see the module docstring for the fields."""

    FIELDS: ClassVar[tuple[str, ...]] = (
        "reference", "deformed", "config", "result", "solve_corrections", "rig", "pose",
        "target_posed", "key_poses", "t", "easing", "path", "dirty")

    reference: Drawing | None
    deformed: Drawing | None
    config: Config
    result: SolveResult | None
    solve_corrections: Corrections
    rig: Rig | None
    pose: Pose | None
    target_posed: bool
    key_poses: KeyPoses
    t: float
    easing: str
    path: Path | None
    dirty: bool

    def __init__(self) -> None:
        super().__init__()
        self.reference = None
        self.deformed = None
        self.config = Config()
        self.result = None
        self.solve_corrections = EMPTY
        self.rig = None
        self.pose = None
        self.target_posed = False
        self.key_poses = EMPTY_POSES
        self.t = 1.0
        self.easing = "linear"
        self.path = None
        self.dirty = False

    # --- derived ---------------------------------------------------------------------------

    @property
    def both_open(self) -> bool:
        """Whether a reference and a deformed key frame are open (a solve can start)."""
        return self.reference is not None and self.deformed is not None

    def current_rig(self) -> Rig | None:
        """The rig holding the animator's pose (what Save writes)."""
        if self.rig is None:
            return None
        rig = self.rig.with_pose(self.pose)
        if rig.n_keys > 2:
            from dataclasses import replace

            rig = replace(rig, posed_keys=self.key_poses)
        return rig

    @property
    def target(self) -> Pose | None:
        """The pose at ``t = 1``: the animator's pose if chosen and made, else the solved one."""
        if self.rig is None:
            return None
        if self.target_posed and self.pose is not None:
            return self.pose
        return self.rig.solved_pose

    # --- transitions -------------------------------------------------------------------------

    def open_drawings(self, reference: Drawing | None = None,
                      deformed: Drawing | None = None) -> None:
        """New key frames (``None`` keeps that side): the solve, the rig and the file go."""
        self.drop_solve()
        if reference is not None:
            self.reference = reference
        if deformed is not None:
            self.deformed = deformed

    def drop_solve(self) -> None:
        """Forget the solve and the rig (a new solve starts, or new drawings open)."""
        self.result = None
        self.drop_rig()

    def drop_rig(self) -> None:
        """Forget the rig, its pose and its file (the drawings and the solve stay)."""
        self.rig = None
        self.pose = None
        self.target_posed = False
        self.key_poses = EMPTY_POSES
        self.t = 1.0
        self.path = None
        self.dirty = False

    def show_rig(self, rig: Rig) -> None:
        """Show ``rig`` with its saved pose, at ``t = 1``."""
        self.key_poses = rig.posed_keys
        if not rig.posed_keys.is_empty or rig.posed_keys.solved:  # kept here, not in the rig
            from dataclasses import replace

            rig = replace(rig, posed_keys=EMPTY_POSES)
        self.rig = rig
        self.pose = rig.pose
        self.target_posed = rig.pose is not None
        self.t = 1.0

    def load(self, rig: Rig) -> None:
        """An opened rig file: its drawings, settings and solve (the rig follows with
        :meth:`show_rig` once it is on screen)."""
        self.drop_solve()
        self.reference, self.deformed = rig.reference, rig.deformed
        self.config = rig.config
        self.result = rig.result
        self.solve_corrections = rig.corrections
