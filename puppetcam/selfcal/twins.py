"""Mirror twins of a hinged limb: a second minimum of the bundle adjustment that it cannot walk out of.

The part of a marker's offset along its hinge's axis (an elbow marker's place towards the thumb or towards the
little finger) is seen only weakly: in a bent pose, turning the limb about the line from its ball joint to its end
moves the marker along that axis, so every frame-set can absorb a change of it, and only the poses near straight
and the tilt of the hinge tell the two sides apart. A fit that starts from the template (its markers' places, each
limb turned for them in every frame-set) can settle on the wrong side: on a drawn session a forearm's two markers
came out 15 and 16 mm off with standard deviations of 1.4-1.6 mm, and the upper arm 1.25 % of the height long.

The twin of a hinge is the measurement with those parts of its limb's markers negated, each frame-set's limb
turned about its ball joint so that its markers stay where they were; the calibration fits it and keeps whichever
of the two fits the images better (:meth:`puppetcam.selfcal.PuppetCalibrator.estimate`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .layout import Layout
from .residuals import Kinematics, Shared

ALONG_AXIS_MIN = 0.5  # a marker row whose free offset reaches at least this far along the hinge axis takes part


@dataclass(frozen=True)
class HingeTwin:
    """hinge : the hinge joint; ball : its parent, the ball joint the limb turns about; rows : the marker rows
    (into ``layout.marker_joint``) carried rigidly by the hinge (its own, and on fixed joints below it);
    axis : (3,) the hinge's unit axis in the frame of those markers."""

    hinge: int
    ball: int
    rows: tuple
    axis: np.ndarray


def _carried(puppet, k, h):
    """Whether joint ``k`` moves rigidly with hinge ``h``: ``h`` itself, or below it through fixed joints only."""
    while k != h:
        if k < 0 or puppet.joints[k].dof != "fixed":
            return False
        k = puppet.joints[k].parent
    return True


def hinge_twins(layout: Layout) -> tuple:
    """The twins worth trying: every hinge below a ball joint whose markers have a free part along its axis."""
    puppet = layout.puppet
    out = []
    for h, joint in enumerate(puppet.joints):
        if joint.dof != "hinge" or joint.parent < 0 or puppet.joints[joint.parent].dof != "ball":
            continue
        axis = np.asarray(joint.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        rows = tuple(m for m, k in enumerate(layout.marker_joint) if _carried(puppet, int(k), h)
                     and np.linalg.norm(layout.marker_basis[m].T @ axis) >= ALONG_AXIS_MIN)
        if rows:
            out.append(HingeTwin(h, joint.parent, rows, axis))
    return tuple(out)


def _turn(P, Q, eps=1e-9):
    """The rotation W minimising sum |W p - q|^2 over the rows of P, Q (N, 3); a nearly collinear set leaves its
    turn about that line free, which the small pull towards no turn fixes."""
    H = P.T @ Q + eps * max(float(np.sum(np.linalg.norm(P, axis=1) * np.linalg.norm(Q, axis=1))), 1e-300) * np.eye(3)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    return Vt.T @ np.diag([1.0, 1.0, d]) @ U.T


def mirrored(kin: Kinematics, twin: HingeTwin, shared: Shared, frames):
    """(shared, frames) of the twin: the limb's markers' parts along the hinge axis negated, and in each frame-set
    the ball joint turned (the best turn about it) to put those markers back where ``shared`` and ``frames`` put
    them: exactly where the hinge's axis is square to the bone above it (as on the mannequin), since the mirrored
    limb is then congruent with the original; the fit that follows does the rest. Inputs unchanged."""
    a = twin.axis
    rows = list(twin.rows)
    out_shared = shared.copy()
    m = out_shared.marker_offset[rows]
    out_shared.marker_offset[rows] = m - 2.0 * np.outer(m @ a, a)
    parent = kin.layout.parent[twin.ball]
    out = []
    for state in frames:
        R_world, origin, before = kin.markers(shared, state.R_local)
        _, _, after = kin.markers(out_shared, state.R_local)
        pivot = origin[twin.ball]
        W = _turn(after[rows] - pivot, before[rows] - pivot)  # in the root frame
        Rp = R_world[parent] if parent >= 0 else np.eye(3)
        new = state.copy()
        new.R_local[twin.ball] = Rp.T @ W @ Rp @ state.R_local[twin.ball]
        out.append(new)
    return out_shared, out


def walking_back(twin: HingeTwin, before, after):
    """``abandon`` for the twin's fit (:meth:`puppetcam.selfcal.bundle.Bundle.adjust`): True once the limb's
    markers' parts along the axis have gone back more than half way from the twin's (``after``, (M, 3)) to the
    measurement's (``before``): that fit is returning to the minimum it came from, and finishing it would cost
    about a calibration's worth of steps for nothing."""
    rows = list(twin.rows)
    b = np.asarray(before, dtype=float)[rows] @ twin.axis
    span = np.asarray(after, dtype=float)[rows] @ twin.axis - b
    reach = float(span @ span)

    def test(shared):
        if reach == 0.0:
            return True  # nothing to mirror: the twin is the measurement
        return float((shared.marker_offset[rows] @ twin.axis - b) @ span) < 0.5 * reach

    return test
