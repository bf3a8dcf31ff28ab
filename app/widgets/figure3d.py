"""Projecting and painting a stick figure with QPainter: shared by the 3D view and the alternatives picture.

World frame: y up. A :class:`Projection` turns world points into the pixels of a rectangle; :func:`draw_figure`
paints the joints and bones through one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PyQt6.QtCore import QPointF, Qt
from PyQt6.QtGui import QPen

from puppetcam.model.rotations import matrix_from_angle


def orbit_matrix(yaw, pitch):
    """View rotation: turn the world by ``yaw`` about y, then tilt by ``pitch`` about x (radians)."""
    return matrix_from_angle(0, pitch) @ matrix_from_angle(1, yaw)


@dataclass(frozen=True)
class Projection:
    """An orbiting eye ``distance`` from ``target`` (3,), turned by ``R_view`` (3, 3, see :func:`orbit_matrix`),
    looking into a ``width`` x ``height`` pixel rectangle whose top-left corner is (``x0``, ``y0``)."""

    width: float
    height: float
    target: np.ndarray
    R_view: np.ndarray
    distance: float
    perspective: bool = True
    x0: float = 0.0
    y0: float = 0.0

    def __call__(self, P):
        """(K, 3) world points -> (K, 2) pixels, NaN behind the eye."""
        X = (np.asarray(P, dtype=float) - self.target) @ self.R_view.T
        scale = 0.45 * min(self.width, self.height)
        if self.perspective:
            depth = self.distance - X[:, 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                f = np.where(depth > 1e-3, self.distance / depth, np.nan)
        else:
            f = np.ones(len(X))
        k = scale / (0.6 * self.distance)
        return np.stack([self.x0 + self.width / 2 + X[:, 0] * f * k,
                         self.y0 + self.height / 2 - X[:, 1] * f * k], axis=1)


def draw_figure(painter, projection, joints, parents, colour, width, *, highlight=(), highlight_colour=None):
    """Bones (joint to parent) and joint dots of ``joints`` (N, 3) through ``projection``; the joints in
    ``highlight`` (indices) and the bones ending at them in ``highlight_colour``."""
    px = projection(joints)
    marked = set(highlight) if highlight_colour is not None else set()
    for i, parent in enumerate(parents):
        if parent >= 0 and np.isfinite(px[[i, parent]]).all():
            painter.setPen(QPen(highlight_colour if i in marked else colour, width))
            painter.drawLine(QPointF(*px[parent]), QPointF(*px[i]))
    for i, q in enumerate(px):
        if np.isfinite(q).all():
            c = highlight_colour if i in marked else colour
            painter.setPen(QPen(c, width))
            painter.setBrush(c)
            painter.drawEllipse(QPointF(*q), width + 1, width + 1)
    painter.setBrush(Qt.BrushStyle.NoBrush)
