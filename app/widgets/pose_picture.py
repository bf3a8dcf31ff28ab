"""A picture of a pose to hold: the template puppet drawn in a guided pose (QPainter stick figure, the figure
drawing of the 3D view), seen from the front, a little from above and from the figure's left (so depth shows),
with the pose's title; left limbs in one colour, right limbs in another, so "left" reads the same on the puppet
and in the picture."""

from __future__ import annotations

import numpy as np
from PyQt6.QtCore import QRectF, Qt
from PyQt6.QtGui import QColor, QFont, QPainter
from PyQt6.QtWidgets import QSizePolicy, QWidget

from puppetcam.model.kinematics import joint_positions

from ..measure_poses import GuidePose, guide_pose, guide_yaw
from .figure3d import Projection, draw_figure, orbit_matrix

LEFT = QColor(80, 170, 255)
RIGHT = QColor(255, 140, 60)
BODY = QColor(225, 225, 225)
VIEW_YAW = -0.35  # radians: a three-quarter view, so that limbs reaching toward the camera show
VIEW_PITCH = 0.35  # radians from above: limbs reaching toward the camera point down the picture


class PosePicture(QWidget):
    """Shows ``guide`` (a GuidePose) on ``puppet``; ``done`` marks it taken (a tick), ``current`` frames it."""

    def __init__(self, puppet, guide: GuidePose | None = None, parent=None):
        super().__init__(parent)
        self.puppet = puppet
        self.parents = [j.parent for j in puppet.joints]
        self.left = [i for i, j in enumerate(puppet.joints) if j.name.startswith(("l_", "left"))]
        self.right = [i for i, j in enumerate(puppet.joints) if j.name.startswith(("r_", "right"))]
        self.guide = guide
        self.done = False
        self.current = False
        self.setMinimumSize(90, 120)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)

    def set_guide(self, guide, *, done=False, current=False):
        self.guide, self.done, self.current = guide, done, current
        self.update()

    def joints(self):
        """(N, 3) world joint positions of the guided pose (y up, the figure turned by its yaw)."""
        P = joint_positions(self.puppet, guide_pose(self.puppet, self.guide))
        return (P - P.mean(axis=0)) @ guide_yaw(self.guide).T

    def paintEvent(self, event):
        p = QPainter(self)
        p.setRenderHint(QPainter.RenderHint.Antialiasing, True)
        p.fillRect(self.rect(), QColor(45, 45, 50) if not self.current else QColor(40, 60, 90))
        if self.guide is None:
            p.end()
            return
        title_h = 18
        h = self.puppet.height_m
        # orthographic: in a small picture perspective makes a limb reaching forward look longer than its twin
        proj = Projection(self.width(), self.height() - title_h, np.zeros(3), orbit_matrix(VIEW_YAW, VIEW_PITCH),
                          1.6 * h, perspective=False, y0=title_h)
        P = self.joints()
        width = max(2.0, self.width() / 60)
        draw_figure(p, proj, P, self.parents, BODY, width)
        # the limbs in their side's colour over the body
        for side, colour in ((self.left, LEFT), (self.right, RIGHT)):
            only = np.full_like(P, np.nan)
            only[side] = P[side]
            draw_figure(p, proj, only, self.parents, colour, width)
        p.setPen(QColor(240, 240, 240))
        font = QFont(p.font())
        font.setBold(self.current)
        p.setFont(font)
        label = ("\u2713 " if self.done else "") + self.guide.name
        p.drawText(QRectF(2, 0, self.width() - 4, title_h), Qt.AlignmentFlag.AlignCenter, label)
        if self.current:
            p.setPen(QColor(120, 180, 255))
            p.drawRect(QRectF(0.5, 0.5, self.width() - 1, self.height() - 1))
        p.end()
