"""Comparing a measured puppet with a true one in what images can tell apart.

Two puppets that put every marker in the same place for every pose look the same to any camera. The measurement
reports one member of each such family (see :mod:`puppetcam.selfcal.layout`): at an end joint the bone runs to the
marker's level, and below a hinge the marker's part in the bending plane is folded into the bone (the hinge's
zero turns with it, and so does everything else in the hinge's frame). :func:`canonical_geometry` maps any
puppet's lengths and offsets to that member, so that errors measure what matters.
"""

from __future__ import annotations

import numpy as np

from ..model.rotations import matrix_from_axis_angle
from .layout import Layout


def canonical_geometry(layout: Layout, joint_length, marker_offset):
    """(joint_length (N,), marker_offset (N, 3)) in the measurement's convention; inputs are not changed."""
    puppet = layout.puppet
    L = np.array(joint_length, dtype=float)
    mo = np.array(marker_offset, dtype=float)
    d = layout.direction
    for i, j in enumerate(puppet.joints):
        if i == 0 or layout.bone_of_joint[i] < 0 or not j.marker:
            continue
        basis = layout.marker_basis[list(layout.marker_joint).index(i)]
        if basis.shape[1] == 3:
            continue
        h = j.parent
        w = L[i] * d[i] + mo[i]  # the marker in the parent's frame
        if basis.shape[1] == 1:  # below a hinge: turn the hinge frame's contents so the marker lies along the bone
            a = basis[:, 0]
            along = (w @ a) * a
            plane = w - along
            # the angle about a from the plane part to the bone direction
            phi = np.arctan2(np.cross(plane, d[i]) @ a, plane @ d[i])
            R = matrix_from_axis_angle(a, phi)
            if puppet.joints[h].marker:
                mo[h] = R @ mo[h]
            L[i] = float(np.linalg.norm(plane))
            mo[i] = along
        else:
            L[i] = float(w @ d[i])
            mo[i] = w - L[i] * d[i]
    return L, mo
