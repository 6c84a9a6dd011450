"""Posing and scrubbing on the posed pane: the handles, live re-skinning, onion skin.

:class:`PoseEditor` owns what the posed pane shows: the frame at time ``t`` (the timeline)
from the reference pose to the target pose (the solved pose, or the animator's pose). At
``t = 1`` the handles are shown and can be dragged; every mouse move re-skins the drawing
with the rig's precomputed :class:`~toonrig.core.pose.Skinner` (one matrix product) and moves
the pane's painter paths in place. A finished drag is reported by :attr:`PoseEditor.pose_edited`
so the window can push it on the undo stack.

Over many keys (:attr:`PoseEditor.keys_mode`) the handles are shown at every time but the
reference's: a drag at a key time ``t = k`` re-poses key ``k``, a drag between keys makes (or
edits) a breakdown at that time (:mod:`toonrig.core.keyposes`); the frame shown is the keys'
timeline through those poses. Such a drag is reported by :attr:`PoseEditor.key_poses_edited`.
"""

from __future__ import annotations

import math

import numpy as np
from PySide6.QtCore import QObject, QPointF, Qt, Signal
from PySide6.QtGui import QColor, QPen
from PySide6.QtWidgets import QGraphicsPathItem

from toonrig.core.export import frame_viewbox
from toonrig.core.geometry import apply
from toonrig.core.keyposes import KeyPoses
from toonrig.core.pose import Pose
from toonrig.core.rig import Rig

from .handles import HandleItem
from .pane import DrawingPane
from .session_model import SessionModel
from .style import curves_path

#: Width in screen pixels of a highlighted cluster's curves.
HIGHLIGHT_PX = 3.5
#: Onion skin: colours (with alpha) of the reference and target keys, pen width in pixels.
ONION_REFERENCE, ONION_TARGET, ONION_PX = "#5a8dd6", "#d6735a", 1.5
ONION_ALPHA = 110


def _pen(colour: str, width: float, alpha: int = 255) -> QPen:
    c = QColor(colour)
    c.setAlpha(alpha)
    pen = QPen(c, width)
    pen.setCosmetic(True)
    pen.setCapStyle(Qt.PenCapStyle.RoundCap)
    pen.setJoinStyle(Qt.PenJoinStyle.RoundJoin)
    return pen


def same_pose(a: Pose | None, b: Pose | None) -> bool:
    """Whether two optional poses hold identical transforms."""
    if a is None or b is None:
        return a is b
    return bool(np.array_equal(a.transforms, b.transforms))


class PoseEditor(QObject):
    """The posed pane's state: rig, pose, timeline time, easing, target, onion skin.

    Signals
    -------
    changed()
        The displayed frame changed (after every re-skin).
    state_changed()
        ``t``, the target or the pose was set from outside the timeline (undo, load, drag).
    pose_edited(object, bool, object, str)
        A drag ended: ``(pose before, target-was-posed before, pose after, description)``.
    key_poses_edited(object, object, float, str)
        Over many keys, a drag ended: ``(KeyPoses before, KeyPoses after, time, description)``.
    """

    changed = Signal()
    state_changed = Signal()
    pose_edited = Signal(object, bool, object, str)
    key_poses_edited = Signal(object, object, float, str)

    def __init__(self, pane: DrawingPane, parent: QObject | None = None,
                 model: SessionModel | None = None) -> None:
        super().__init__(parent)
        self.pane = pane
        #: The state shown (rig, pose, t, easing, target): this editor renders it.
        self.model = model if model is not None else SessionModel()
        self.onion = False
        #: Over many keys: the timeline runs on from the last key back to the reference.
        self.loop = False
        self.curves: np.ndarray | None = None
        self.colours: list[str] = []
        self.handles: list[HandleItem] = []
        self.selected: int | None = None
        self._hover: int | None = None
        self._drag: dict | None = None
        #: The last handle picked and where (a click on the same spot cycles handles that tie).
        self.last_pick: tuple[float, float, int] | None = None
        self._curve_handle = np.zeros(0, dtype=np.int64)
        self._highlight = QGraphicsPathItem()
        self._highlight.setZValue(5.0)
        self._onion = [QGraphicsPathItem(), QGraphicsPathItem()]
        for onion, colour in zip(self._onion, (ONION_REFERENCE, ONION_TARGET), strict=True):
            onion.setPen(_pen(colour, ONION_PX, ONION_ALPHA))
            onion.setZValue(4.0)
        for extra in (self._highlight, *self._onion):
            extra.setVisible(False)
            pane.scene().addItem(extra)

    # --- the model's state (the editor keeps none of its own) --------------------------------

    @property
    def rig(self) -> Rig | None:
        return self.model.rig

    @rig.setter
    def rig(self, rig: Rig | None) -> None:
        self.model.rig = rig

    @property
    def pose(self) -> Pose | None:
        return self.model.pose

    @pose.setter
    def pose(self, pose: Pose | None) -> None:
        self.model.pose = pose

    @property
    def t(self) -> float:
        return self.model.t

    @t.setter
    def t(self, t: float) -> None:
        self.model.t = t

    @property
    def easing(self) -> str:
        return self.model.easing

    @easing.setter
    def easing(self, easing: str) -> None:
        self.model.easing = easing

    @property
    def target_posed(self) -> bool:
        return self.model.target_posed

    @target_posed.setter
    def target_posed(self, posed: bool) -> None:
        self.model.target_posed = posed

    # --- rig -----------------------------------------------------------------------------------

    def set_rig(self, rig: Rig | None, colours: list[str] | None = None) -> None:
        """Pose ``rig`` (``None``: stop posing); ``colours`` gives each handle's ``#rrggbb``."""
        for item in self.handles:
            self.pane.scene().removeItem(item)
        self.handles, self._drag, self._hover, self.selected = [], None, None, None
        for extra in (self._highlight, *self._onion):
            extra.setVisible(False)
        if rig is None:
            self.model.drop_rig()
            self.curves = None
            return
        self.model.show_rig(rig)
        self.colours = list(colours or ["#4e79a7"] * rig.n_handles)
        self._curve_handle = rig.curve_handles()
        self.pane.show_posed(rig.reference)
        if self.keys_mode:  # over many keys: frame every key and the half-way frames
            times = np.arange(0.0, rig.n_keys - 0.5, 0.5)
            end = self.camera(1.0)
            both = np.concatenate([rig.frame(float(t), loop=False).reshape(-1, 2)
                                   - self.camera(float(t)) + end for t in times])
        # Frame the whole motion as the camera sees it (exports follow the keys' viewBoxes, as
        # when two keys are cells of one sprite sheet): both keys and a few in-betweens (a
        # swinging arm reaches beyond both keys mid-way), each relative to its frame's camera.
        else:
            end = self.camera(1.0)
            both = np.concatenate(
                [rig.reference.curves.reshape(-1, 2) - self.camera(0.0) + end] + [
                    rig.frame(t, "linear", self.target).reshape(-1, 2) - self.camera(t) + end
                    for t in (0.25, 0.5, 0.75, 1.0)])
        if both.size:
            self.pane.fit_box(np.r_[both.min(0), both.max(0)])
        for h in range(rig.n_handles):
            item = HandleItem(h, self.colours[h % len(self.colours)], self)
            self.pane.scene().addItem(item)
            self.handles.append(item)
        self.refresh()
        self.state_changed.emit()

    @property
    def target(self) -> Pose:
        """The pose at ``t = 1``: the animator's pose if chosen and made, else the solved one."""
        target = self.model.target
        assert target is not None
        return target

    def current_rig(self) -> Rig | None:
        """The rig holding the animator's pose (what Save writes)."""
        return self.model.current_rig()

    @property
    def key_poses(self) -> KeyPoses:
        """Over many keys: the animator's posed keys and breakdowns."""
        return self.model.key_poses

    def frame_transforms(self, t: float | None = None) -> np.ndarray:
        """Handle transforms ``(H, 2, 3)`` of the displayed frame (or of time ``t``)."""
        assert self.rig is not None
        if self.keys_mode:
            return self.rig.posed_transforms(self.t if t is None else t, self.key_poses,
                                             self.easing, self.loop)
        return self.target.at(self.t, self.rig.pivots, self.easing, self.rig.parents,
                              self.rig.axes).transforms

    # --- what is shown -------------------------------------------------------------------------

    @property
    def keys_mode(self) -> bool:
        """The rig has more than two keys: time runs over all of them (issue 14)."""
        return self.rig is not None and getattr(self.rig, "n_keys", 2) > 2

    @property
    def editable(self) -> bool:
        """Handles can be dragged at the displayed time: ``t = 1`` for two keys; over many
        keys every time but the reference's (``t = 0``, and ``t = N`` of a loop)."""
        if self.rig is None:
            return False
        if not self.keys_mode:
            return self.t == 1.0
        return 0.0 < self.t < float(self.rig.n_keys) if self.loop else self.t > 0.0

    def keys_frame(self, t: float) -> np.ndarray:
        """Over many keys: control points ``(n, 4, 2)`` at ``t`` through the posed keys."""
        assert self.rig is not None
        if not self.key_poses.used():
            return self.rig.frame(t, self.easing, None, loop=self.loop)
        if t <= 0.0:
            return self.rig.reference.curves.copy()
        return self.rig.skinner.skin(self.frame_transforms(t))

    def apply_key_poses(self, poses: KeyPoses, t: float | None = None) -> None:
        """Set the animator's poses over many keys (undo / redo / reset); shows ``t``."""
        self.model.key_poses = poses
        if t is not None:
            self.t = min(max(float(t), 0.0), self.span)
        self.refresh()
        self.state_changed.emit()

    @property
    def span(self) -> float:
        """The last time: 1, or ``N - 1`` over N keys (``N`` with :attr:`loop`)."""
        if not self.keys_mode:
            return 1.0
        return float(self.rig.t_max(self.loop))  # type: ignore[union-attr]

    def set_time(self, t: float) -> None:
        """Show the frame at time ``t`` in [0, 1] (over N keys: in [0, :attr:`span`])."""
        self.t = min(max(float(t), 0.0), self.span)
        self.refresh()

    def set_loop(self, loop: bool) -> None:
        """Over many keys: run on from the last key back to the reference."""
        self.loop = bool(loop)
        self.t = min(self.t, self.span)
        self.refresh()

    def neighbour_keys(self) -> tuple[int, int]:
        """The keys around the displayed frame (over many keys): ``(k, k + 1)`` of its
        segment; the end key of a loop is the reference (0)."""
        assert self.rig is not None
        k, _ = self.rig.segment(self.t, self.loop)
        return k, (k + 1) % self.rig.n_keys

    def set_easing(self, easing: str) -> None:
        self.easing = easing
        self.refresh()

    def set_target_posed(self, posed: bool) -> None:
        """Target the animator's pose (``True``) or the solved pose."""
        self.target_posed = bool(posed)
        self.refresh()

    def set_onion(self, show: bool) -> None:
        """Show the reference and target keys faintly behind the frame."""
        self.onion = bool(show)
        self.refresh()

    def apply_pose(self, pose: Pose | None, posed: bool) -> None:
        """Set the animator's pose and the target (undo / redo / reset); shows ``t = 1``."""
        self.pose = pose
        self.target_posed = posed
        self.t = 1.0
        self.refresh()
        self.state_changed.emit()

    def refresh(self) -> None:
        """Re-skin and redraw the displayed frame, handles, highlight and onion skin."""
        rig = self.rig
        if rig is None:
            return
        target = self.target
        keys = self.keys_mode
        if keys:  # over many keys: the keys (and the animator's poses), one after another
            self.curves = self.keys_frame(self.t)
        else:
            self.curves = rig.frame(self.t, self.easing, target)
        self.pane.set_curves(self.curves)
        camera = self.camera(self.t)
        self.pane.follow(*(camera - self.camera(1.0)))  # the view follows the camera
        editable = self.editable
        if rig.n_handles:
            where = apply(self.frame_transforms(), rig.pivots).tolist()
            for item, (x, y) in zip(self.handles, where, strict=True):
                item.setPos(x, y)
                item.setVisible(editable)
        self._update_highlight()
        if self.onion and keys:
            # The two keys around this frame (as the rig draws them), seen by its camera.
            for onion, k in zip(self._onion, self.neighbour_keys(), strict=True):
                onion.setPath(curves_path(self.keys_frame(float(k)) + camera
                                          - self.camera(float(k))))
        elif self.onion:
            # Both keys as this frame's camera would see them.
            target_curves = self.curves if self.t == 1.0 else rig.frame(1.0, self.easing, target)
            self._onion[0].setPath(curves_path(rig.reference.curves + camera - self.camera(0.0)))
            self._onion[1].setPath(curves_path(target_curves + camera - self.camera(1.0)))
        for onion in self._onion:
            onion.setVisible(self.onion)
        self.changed.emit()

    def camera(self, t: float) -> np.ndarray:
        """Centre ``(2,)`` of the camera (the viewBox moving between the keys') at ``t``."""
        if self.rig is None:
            return np.zeros(2)
        if self.keys_mode:  # the viewBox moving from key k's to key k + 1's
            k, s = self.rig.segment(t, self.loop)
            drawings = self.rig.drawings
            a = np.asarray(drawings[k].viewbox, float)
            b = np.asarray(drawings[(k + 1) % len(drawings)].viewbox, float)
            x, y, w, h = (1.0 - s) * a + s * b
            return np.array([x + 0.5 * w, y + 0.5 * h])
        x, y, w, h = frame_viewbox(self.rig, t, self.easing)
        return np.array([x + 0.5 * w, y + 0.5 * h])

    def _update_highlight(self) -> None:
        h = self._hover if self._hover is not None else self.selected
        if h is None or self.curves is None or not self.editable:
            self._highlight.setVisible(False)
            return
        self._highlight.setPen(_pen(self.colours[h % len(self.colours)], HIGHLIGHT_PX))
        self._highlight.setPath(curves_path(self.curves[self._curve_handle == h]))
        self._highlight.setVisible(True)

    def highlighted(self) -> int | None:
        """The handle whose curves are highlighted (hovered, else selected)."""
        if not self._highlight.isVisible():
            return None
        return self._hover if self._hover is not None else self.selected

    def select(self, handle: int | None) -> None:
        """Select a handle (its curves stay highlighted)."""
        self.selected = handle
        for item in self.handles:
            item.set_highlight(selected=item.index == handle)
        self._update_highlight()

    # --- gestures (called by HandleItem) -------------------------------------------------------

    def hover(self, handle: int, inside: bool) -> None:
        if inside:
            self._hover = handle
        elif self._hover == handle:
            self._hover = None
        if 0 <= handle < len(self.handles):
            self.handles[handle].set_highlight(hovered=inside)
        self._update_highlight()

    def begin_drag(self, handle: int, mode: str, scene_pos: QPointF) -> None:
        """Start moving (``mode="move"``) or rotating (``"rotate"``) ``handle``."""
        if self.rig is None or not self.editable:
            return
        base = Pose(self.frame_transforms()) if self.keys_mode else self.target
        centre = apply(base.transforms[handle], self.rig.pivots[handle])
        x, y = scene_pos.x(), scene_pos.y()
        self._drag = {"handle": handle, "mode": mode, "start": (x, y), "base": base,
                      "before": (self.pose, self.target_posed), "centre": centre,
                      "key_poses": self.key_poses, "t": self.t,
                      "angle": math.atan2(y - centre[1], x - centre[0]), "turned": 0.0}
        self.select(handle)

    def drag_to(self, scene_pos: QPointF) -> None:
        """Follow the mouse: re-skin the drawing for the pose it makes."""
        drag = self._drag
        if drag is None or self.rig is None:
            return
        h, base = drag["handle"], drag["base"]
        x, y = scene_pos.x(), scene_pos.y()
        if drag["mode"] == "move":
            pose = base.moved(h, x - drag["start"][0], y - drag["start"][1], self.rig.parents)
        else:
            cx, cy = drag["centre"]
            if math.hypot(x - cx, y - cy) > 1e-9:
                angle = math.atan2(y - cy, x - cx)
                step = (angle - drag["angle"] + math.pi) % (2 * math.pi) - math.pi
                drag["turned"] += step
                drag["angle"] = angle
            pose = base.rotated(h, drag["turned"], self.rig.pivots[h], self.rig.parents)
        if self.keys_mode:  # re-pose the key at this time, or a breakdown between keys
            self.model.key_poses = drag["key_poses"] if np.array_equal(
                pose.transforms, base.transforms) else drag["key_poses"].with_pose(drag["t"], pose)
        else:
            self.pose = pose
            self.target_posed = True
        self.refresh()

    def end_drag(self) -> None:
        """Finish the gesture; reports it (for undo) if the pose changed."""
        drag, self._drag = self._drag, None
        if drag is None:
            return
        before, before_posed = drag["before"]
        h = drag["handle"] + 1
        if drag["mode"] == "move":
            text = f"Move handle {h}"
        else:
            text = f"Rotate handle {h} by {math.degrees(drag['turned']):.0f}°"
        if self.keys_mode:
            if self.key_poses == drag["key_poses"]:
                return
            t = float(drag["t"])
            where = f"key {int(t)}" if t.is_integer() else f"a breakdown at t = {t:.2f}"
            self.state_changed.emit()
            self.key_poses_edited.emit(drag["key_poses"], self.key_poses, t,
                                       f"{text} ({where})")
            return
        if same_pose(before, self.pose) and before_posed == self.target_posed:
            return
        self.state_changed.emit()
        self.pose_edited.emit(before, before_posed, self.pose, text)

    @property
    def dragging(self) -> bool:
        return self._drag is not None
