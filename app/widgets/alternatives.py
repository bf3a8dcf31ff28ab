"""The solver's alternative poses side by side (one camera: limbs mirrored in depth), to pick the one to key.

Each hypothesis (at most :data:`MAX_SHOWN`) is a small QPainter drawing of the figure in the camera's frame,
all seen from the same eye: the mirror ambiguity lies along the camera's line of sight, so the eye looks across
it (:data:`SIDE_YAW` from the camera's line of sight, a little from above) and an arrow shows which way the
camera looks. Behind each hypothesis the best one is drawn faintly; the bones where it differs from the best
(its flipped limbs) are drawn in red and named in its caption, under its RMS. The picked one is framed in
orange. Click a thumbnail, press 1-8 or the arrow keys to pick.
"""

from __future__ import annotations

import math

import numpy as np
from PyQt6.QtCore import QPointF, QRectF, Qt, pyqtSignal
from PyQt6.QtGui import QColor, QPainter, QPen
from PyQt6.QtWidgets import QSizePolicy, QWidget

from puppetcam.model import Skeleton

from ..view_state import ViewState
from .figure3d import Projection, draw_figure, orbit_matrix
from .view3d import result_joints

MAX_SHOWN = 8
COLUMNS = 4
CELL_HEIGHT = 136  # pixels, caption included
CAPTION_HEIGHT = 36
DIFFER_FRACTION = 0.02  # a joint that moved more than this share of the figure's height differs from the best
SIDE_YAW, SIDE_PITCH = math.pi / 2, 0.35  # radians: across the camera's line of sight, a little from above
ARROW_PX = 22  # length of the camera-direction arrow
R_VIEW = orbit_matrix(SIDE_YAW, SIDE_PITCH)

FIGURE, BEST, FLIPPED = QColor(90, 200, 255), QColor(150, 150, 170, 90), QColor(255, 70, 70)
PICKED, FRAME, TEXT = QColor(255, 170, 40), QColor(80, 84, 92), QColor(220, 220, 220)


def hypothesis_joints(skeleton, hypotheses):
    """(N, 3) joints of each hypothesis in its camera's frame with y up (the camera at the origin, looking
    along -z), placed through its first view."""
    return [result_joints(skeleton, h) for h in hypotheses]


def differing_joints(joints, best, height_m):
    """Indices of the joints of ``joints`` (N, 3) more than :data:`DIFFER_FRACTION` of ``height_m`` away from
    their place in ``best`` (N, 3)."""
    d = np.linalg.norm(np.asarray(joints) - np.asarray(best), axis=1)
    return tuple(int(i) for i in np.flatnonzero(d > DIFFER_FRACTION * height_m))


def flipped_names(puppet, moved):
    """The limbs that moved, named by their top moved joint (one whose parent did not move): "l_wrist" is the
    forearm, "l_elbow" the whole arm; "whole figure" when the root moved."""
    moved = set(moved)
    names = []
    for i in sorted(moved):
        parent = puppet.joints[i].parent
        if parent < 0:
            return ["whole figure"]
        if parent not in moved:
            names.append(puppet.joints[i].name)
    return names


class AlternativesView(QWidget):
    """Thumbnails of a SolveResult's hypotheses; ``picked(int)`` when the animator picks one (not when
    :meth:`set_hypotheses` is called); :attr:`chosen` is the picked index, kept in ``state.hypothesis`` (a
    :class:`app.view_state.ViewState`, the window's, or one of its own) and redrawn when that changes."""

    picked = pyqtSignal(int)

    def __init__(self, puppet, parent=None, *, state=None):
        super().__init__(parent)
        self.puppet = puppet
        self.state = state if state is not None else ViewState()
        self.detach = self.state.subscribe(self._on_state_change)
        self.skeleton = Skeleton(puppet)
        self.parents = [j.parent for j in puppet.joints]
        self.joints = []  # (N, 3) per hypothesis shown
        self.rms = []
        self.moved = []  # per hypothesis: the joints that differ from the best
        self.captions = []  # per hypothesis: (RMS line, flipped line)
        self._source = None
        self._extent = (1.0, 1.0)
        self.target = np.zeros(3)
        self._look = np.array([0.0, 0.0, -1.0])  # the camera's line of sight
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setToolTip("the solver's alternative poses, best first, seen from the side of the camera's line "
                        "of sight; red: where one differs from the best. Click or press 1-8 to pick the one "
                        "to key")

    def set_hypotheses(self, hypotheses):
        """Show these SolveResults (best first); repaints only when they changed. Returns whether they did."""
        if hypotheses is self._source:
            return False
        self._source = hypotheses
        shown = [h for h in tuple(hypotheses)[:MAX_SHOWN] if h is not None and h.pose is not None]
        joints = hypothesis_joints(self.skeleton, shown)
        pairs = [(j, h.rms_px) for j, h in zip(joints, shown) if j is not None]
        rms = [r for _, r in pairs]
        joints = [j for j, _ in pairs]
        if rms == self.rms and len(joints) == len(self.joints) and all(
                np.allclose(a, b, atol=1e-9) for a, b in zip(joints, self.joints)):
            return False
        self.joints, self.rms = joints, rms
        h = self.puppet.height_m
        self.moved = [differing_joints(j, joints[0], h) for j in joints]
        self.captions = []
        for k, (r, moved) in enumerate(zip(rms, self.moved)):
            flips = "best" if k == 0 else (", ".join(flipped_names(self.puppet, moved)) if moved else "same joints")
            self.captions.append((f"{k + 1}: {r:.2f} px", flips))
        if self.chosen >= len(joints):
            self.state.hypothesis = 0
        self._frame()
        rows = math.ceil(len(joints) / COLUMNS) if joints else 0
        self.setFixedHeight(max(1, rows) * CELL_HEIGHT)
        self.update()
        return True

    def _frame(self):
        """The eye's target (the best's centre), the camera's line of sight and the extent every thumbnail must
        hold."""
        if not self.joints:
            return
        h = self.puppet.height_m
        self.target = self.joints[0].mean(axis=0)
        self._look = self.target / max(np.linalg.norm(self.target), 1e-9)  # the camera is at the origin
        X = (np.concatenate(self.joints) - self.target) @ R_VIEW.T
        self._extent = (max(float(np.abs(X[:, 0]).max()), 0.1 * h), max(float(np.abs(X[:, 1]).max()), 0.1 * h))

    # --- geometry ------------------------------------------------------------------------------------------------
    def columns(self):
        return max(1, min(len(self.joints), COLUMNS))

    def cell_rect(self, k):
        """The thumbnail of hypothesis ``k``, caption included (widget pixels)."""
        w = self.width() / self.columns()
        return QRectF((k % self.columns()) * w, (k // self.columns()) * CELL_HEIGHT, w, CELL_HEIGHT)

    def figure_rect(self, k):
        r = self.cell_rect(k)
        return QRectF(r.x() + 3, r.y() + 3, r.width() - 6, r.height() - CAPTION_HEIGHT - 6)

    def index_at(self, pos):
        for k in range(len(self.joints)):
            if self.cell_rect(k).contains(pos):
                return k
        return None

    def projection(self, k):
        r = self.figure_rect(k)
        scale = min(0.45 * r.width() / self._extent[0], 0.45 * r.height() / self._extent[1])  # pixels per metre
        distance = 0.45 * min(r.width(), r.height()) / (0.6 * scale)
        return Projection(r.width(), r.height(), self.target, R_VIEW, distance, False, r.x(), r.y())

    # --- painting ------------------------------------------------------------------------------------------------
    def paintEvent(self, event):
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing)
        p.fillRect(self.rect(), QColor(38, 40, 46))
        for k in range(len(self.joints)):
            self._paint_thumbnail(p, k)
        p.end()

    def _paint_thumbnail(self, p, k):
        cell = self.cell_rect(k).adjusted(1, 1, -1, -1)
        proj = self.projection(k)
        if k:
            draw_figure(p, proj, self.joints[0], self.parents, BEST, 1.0)
        draw_figure(p, proj, self.joints[k], self.parents, FIGURE, 1.5, highlight=self.moved[k],
                    highlight_colour=FLIPPED)
        self._paint_arrow(p, proj, cell)
        p.setPen(TEXT)
        metrics = p.fontMetrics()
        for line, text in enumerate(self.captions[k]):
            y = cell.bottom() - CAPTION_HEIGHT + 4 + line * (CAPTION_HEIGHT // 2)
            shown = metrics.elidedText(text, Qt.TextElideMode.ElideRight, int(cell.width()) - 6)
            p.setPen(FLIPPED if line and k and self.moved[k] else TEXT)
            p.drawText(QRectF(cell.x() + 3, y, cell.width() - 6, CAPTION_HEIGHT // 2),
                       Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignVCenter, shown)
        p.setPen(QPen(PICKED if k == self.chosen else FRAME, 3 if k == self.chosen else 1))
        p.drawRect(cell)

    def _paint_arrow(self, p, proj, cell):
        """Which way the camera looks, as seen from this eye: an arrow in the cell's top corner."""
        ends = proj(np.array([self.target, self.target + 0.1 * self.puppet.height_m * self._look]))
        d = ends[1] - ends[0]
        n = np.linalg.norm(d)
        if not n > 1e-6:
            return
        d = d / n
        centre = np.array([cell.right() - ARROW_PX / 2 - 6, cell.top() + 8 + ARROW_PX / 4])
        tail, head = centre - d * ARROW_PX / 2, centre + d * ARROW_PX / 2
        p.setPen(QPen(TEXT, 1.2))
        p.drawLine(QPointF(*tail), QPointF(*head))
        side = np.array([-d[1], d[0]])
        for s in (1, -1):
            p.drawLine(QPointF(*head), QPointF(*(head - 6 * d + s * 3.5 * side)))
        p.drawText(QRectF(cell.x() + 3, cell.top() + 2, cell.width() - ARROW_PX - 12, 14),
                   Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter, "camera")

    # --- picking -------------------------------------------------------------------------------------------------
    @property
    def chosen(self):
        return self.state.hypothesis

    def _on_state_change(self, change):
        if change.attribute == "hypothesis":
            self.update()

    def pick(self, k):
        """Pick hypothesis ``k`` as the animator would (emits ``picked``)."""
        if not 0 <= k < len(self.joints):
            return
        self.state.hypothesis = k
        self.picked.emit(k)

    def mousePressEvent(self, event):
        k = self.index_at(event.position())
        if k is not None:
            self.pick(k)

    def keyPressEvent(self, event):
        key = int(event.key())
        steps = {Qt.Key.Key_Left.value: -1, Qt.Key.Key_Right.value: 1, Qt.Key.Key_Up.value: -COLUMNS,
                 Qt.Key.Key_Down.value: COLUMNS}
        if Qt.Key.Key_1.value <= key <= Qt.Key.Key_8.value:
            self.pick(key - Qt.Key.Key_1.value)
        elif key in steps and self.joints:
            self.pick(min(max(self.chosen + steps[key], 0), len(self.joints) - 1))
        else:
            super().keyPressEvent(event)
