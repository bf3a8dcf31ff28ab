"""The 3D view, painted with QPainter (no OpenGL, so it renders on Qt's offscreen platform too).

Shows the live pose (from the worker's newest fit), the key pose under the playhead and, faintly, the keys
before and after it (onion skin), over a ground grid. Drag orbits, the wheel zooms, P toggles perspective,
double-click re-frames. Clicking a limb of the live figure (Shift+click: backwards), or pressing its number
1-4 (Shift: backwards), emits ``limb_clicked(limb, back)``: the window cycles that limb's depth. World frame: y up (see :mod:`puppetcam.timeline.keyframe`).
"""

from __future__ import annotations

import numpy as np
from PyQt6.QtCore import QLineF, Qt, pyqtSignal
from PyQt6.QtGui import QColor, QPainter, QPen
from PyQt6.QtWidgets import QWidget

from puppetcam.model import Skeleton
from puppetcam.solve.flips import limbs as puppet_limbs
from puppetcam.timeline import root_placement_from_view

from .figure3d import Projection, draw_figure, orbit_matrix  # noqa: F401  (orbit_matrix: re-exported)


def world_joints(skeleton, pose, R_world_from_root, t_world_from_root):
    """(N, 3) joint centres in the world."""
    _, origin = skeleton.forward(pose.R_local)
    return origin @ np.asarray(R_world_from_root).T + np.asarray(t_world_from_root)


def result_joints(skeleton, result, *, reference=0, R_world_from_cam=None, t_world_from_cam=None):
    """World joints (N, 3) of a SolveResult's pose placed through camera ``reference``'s view (the first camera
    with a view when that one has none; None when there is none). The world defaults to that camera's frame
    with y up (see :func:`puppetcam.timeline.root_placement_from_view`)."""
    if result is None or result.pose is None:
        return None
    ref = reference if result.views[reference] is not None else next((c for c, v in enumerate(result.views) if v),
                                                                      None)
    if ref is None:
        return None
    R, t = root_placement_from_view(result.views[ref], R_world_from_cam=R_world_from_cam,
                                    t_world_from_cam=t_world_from_cam)
    return world_joints(skeleton, result.pose, R, t)


def live_joints(skeleton, fit, world, reference=0):
    """World joints of a FrameFit's pose through camera ``reference``'s view (None when there is none)."""
    if fit is None or fit.failed:
        return None
    return result_joints(skeleton, fit.result, reference=reference, R_world_from_cam=world.R_world_from_cam,
                         t_world_from_cam=world.t_world_from_cam)


CLICK_PX = 4  # a press and release this close together is a click, not an orbit
HIT_PX = 14  # a click this close to a limb's bone picks the limb


class View3D(QWidget):
    """Takes the project; listens to its timeline; :meth:`set_time` moves the playhead pose, :meth:`set_live`
    the live one. ``limb_clicked(int, bool)``: a limb of the live figure clicked or its number pressed."""

    limb_clicked = pyqtSignal(int, bool)

    def __init__(self, project, parent=None):
        super().__init__(parent)
        self.project = project
        self.timeline = project.timeline
        self.skeleton = Skeleton(project.puppet)
        self.parents = [j.parent for j in project.puppet.joints]
        self.limbs = puppet_limbs(project.puppet)
        self.time_s = 0.0
        self.live = None  # (N, 3)
        self.key_pose = None
        self.onion = []
        self.target = None
        self.yaw, self.pitch, self.distance = 0.5, 0.35, 1.8 * project.puppet.height_m
        self.perspective = True
        self._drag_from = None
        self.setMinimumSize(200, 160)
        self.setFocusPolicy(Qt.FocusPolicy.ClickFocus)
        self._unsubscribe = self.timeline.subscribe(self._timeline_changed)

    def detach(self):
        """Stop listening to the timeline (before the widget is replaced)."""
        self._unsubscribe()

    def _timeline_changed(self, change):
        self._update_keys()

    def set_time(self, time_s):
        self.time_s = float(time_s)
        self._update_keys()

    def set_live(self, fit):
        self.live = live_joints(self.skeleton, fit, self.project.world)
        if self.target is None and self.live is not None:
            self.frame(self.live)
        self.update()

    def _update_keys(self):
        tl = self.timeline
        if len(tl) == 0:
            self.key_pose, self.onion = None, []
        else:
            pose, R, t = tl.pose_at(self.time_s)
            self.key_pose = world_joints(self.skeleton, pose, R, t)
            times = tl.times
            before = times[times < self.time_s - 1e-6][-2:]
            after = times[times > self.time_s + 1e-6][:2]
            near = [tl[tl.index_at(t)] for t in list(before) + list(after)]
            self.onion = [world_joints(self.skeleton, k.pose, k.R_world_from_root, k.root_t_m) for k in near]
            if self.target is None:
                self.frame(self.key_pose)
        self.update()

    def frame(self, joints=None):
        """Centre the view on ``joints`` (default: whatever is shown)."""
        joints = joints if joints is not None else (self.live if self.live is not None else self.key_pose)
        if joints is not None:
            self.target = joints.mean(axis=0)
            self.ground_y = float(joints[:, 1].min())
        self.update()

    # --- projection ----------------------------------------------------------------------------------------------
    def projection(self):
        """The view's current :class:`~app.widgets.figure3d.Projection` of world points into the widget."""
        target = np.zeros(3) if self.target is None else self.target
        return Projection(self.width(), self.height(), target, orbit_matrix(self.yaw, self.pitch), self.distance,
                          self.perspective)

    def project_points(self, P):
        """(K, 3) world points -> (K, 2) widget pixels, NaN behind the eye."""
        return self.projection()(P)

    # --- painting ------------------------------------------------------------------------------------------------
    def paintEvent(self, event):
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        p.fillRect(self.rect(), QColor(38, 40, 46))
        self._paint_grid(p)
        for joints in self.onion:
            self._paint_figure(p, joints, QColor(150, 150, 170, 70), 1.5)
        if self.key_pose is not None:
            self._paint_figure(p, self.key_pose, QColor(255, 170, 40), 2.5)
        if self.live is not None:
            self._paint_figure(p, self.live, QColor(90, 200, 255), 2.0)
            self._paint_limb_numbers(p)
        p.setPen(QColor(220, 220, 220))
        p.drawText(8, 16, f"3D  {'perspective' if self.perspective else 'orthographic'}   "
                          f"orange: key at {self.time_s:.2f} s   blue: live")
        p.end()

    def _paint_limb_numbers(self, p):
        """Each limb's number (its key) beside its end: click the limb or press the number to flip it."""
        px = self.project_points(self.live)
        p.setPen(QColor(90, 200, 255))
        for k, limb in enumerate(self.limbs[:9]):
            end = px[limb.joints[-1]]
            if np.isfinite(end).all():
                p.drawText(int(end[0]) + 6, int(end[1]) + 4, str(k + 1))

    def _paint_grid(self, p):
        if self.target is None:
            return
        step = self.project.puppet.height_m / 4
        n = 8
        y = getattr(self, "ground_y", 0.0)
        cx, cz = self.target[0], self.target[2]
        ticks = np.arange(-n, n + 1) * step
        far = np.full_like(ticks, n * step)
        # both ends of every grid line, projected in one call: (2 (2n + 1), 2 ends, 3)
        ends = np.concatenate([np.stack([np.stack([cx + ticks, np.full_like(ticks, y), cz - far], 1),
                                         np.stack([cx + ticks, np.full_like(ticks, y), cz + far], 1)], 1),
                               np.stack([np.stack([cx - far, np.full_like(ticks, y), cz + ticks], 1),
                                         np.stack([cx + far, np.full_like(ticks, y), cz + ticks], 1)], 1)])
        px = self.projection()(ends.reshape(-1, 3)).reshape(-1, 2, 2)
        p.setPen(QPen(QColor(80, 84, 92), 1))
        p.drawLines([QLineF(*seg[0], *seg[1]) for seg in px if np.isfinite(seg).all()])

    def _paint_figure(self, p, joints, colour, width):
        draw_figure(p, self.projection(), joints, self.parents, colour, width)

    # --- interaction ---------------------------------------------------------------------------------------------
    def limb_at(self, pos):
        """Index of the live figure's limb whose bone passes nearest widget point ``pos`` (within HIT_PX), or None."""
        if self.live is None:
            return None
        px = self.project_points(self.live)
        q = np.array([pos.x(), pos.y()])
        best, best_d = None, HIT_PX
        for k, limb in enumerate(self.limbs):
            for i in limb.joints[1:]:
                a, b = px[self.parents[i]], px[i]
                if not (np.isfinite(a).all() and np.isfinite(b).all()):
                    continue
                ab = b - a
                s = float(np.clip((q - a) @ ab / max(float(ab @ ab), 1e-9), 0.0, 1.0))
                d = float(np.linalg.norm(a + s * ab - q))
                if d < best_d:
                    best, best_d = k, d
        return best

    def mousePressEvent(self, event):
        self._drag_from = event.position()
        self._press_at = event.position()

    def mouseMoveEvent(self, event):
        if self._drag_from is None:
            return
        d = event.position() - self._drag_from
        self._drag_from = event.position()
        self.yaw += d.x() * 0.01
        self.pitch = max(-1.5, min(1.5, self.pitch + d.y() * 0.01))
        self.update()

    def mouseReleaseEvent(self, event):
        self._drag_from = None
        start = getattr(self, "_press_at", None)
        self._press_at = None
        if start is None or (event.position() - start).manhattanLength() > CLICK_PX:
            return
        k = self.limb_at(event.position())
        if k is not None:
            self.limb_clicked.emit(k, bool(event.modifiers() & Qt.KeyboardModifier.ShiftModifier))

    def wheelEvent(self, event):
        self.distance *= 0.85 if event.angleDelta().y() > 0 else 1 / 0.85
        self.update()

    def mouseDoubleClickEvent(self, event):
        self.frame()

    def keyPressEvent(self, event):
        key = int(event.key())
        digits = {int(Qt.Key.Key_1.value) + k: k for k in range(len(self.limbs))}
        # Shift+1 arrives as "!" on many layouts: the keys under the digits count too
        digits.update({ord(c): k for k, c in enumerate("!@#$"[:len(self.limbs)])})
        if event.key() == Qt.Key.Key_P:
            self.perspective = not self.perspective
            self.update()
        elif key in digits:
            self.limb_clicked.emit(digits[key], bool(event.modifiers() & Qt.KeyboardModifier.ShiftModifier)
                                   or chr(key) in "!@#$")
        else:
            super().keyPressEvent(event)
