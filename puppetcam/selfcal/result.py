"""The measurement's result in the user's gauge: the measured puppet and cameras, each estimate with its standard
deviation (the bundle's covariance carried through the scaling to the given height or bone), and the advice."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.camera import Intrinsics
from ..model.puppet import Puppet
from .layout import joint_marker_offsets, make_layout
from .report import describe_unconstrained


@dataclass(frozen=True)
class SelfcalResult:
    """What the measurement found.

    puppet : the measured puppet (the template's joints, limits and colours with the measured bone lengths,
        marker offsets and height); cameras : each camera's measured Intrinsics; R_rig, t_rig : (C, 3, 3), (C, 3)
        camera from rig (camera 0's frame), metres; bone_length_m, bone_std_m : per joint (N,) (0 for the root);
        marker_offset_m : (N, 3) in each joint's frame; marker_std_m : (N, 3); focal_std_px : (C,);
        rig_rotation_std_deg : (C,); estimates : every estimate with its uncertainty; unconstrained : the ones
        the poses did not fix, each with advice; rms_px : per marker at the solution.
    """

    puppet: Puppet
    cameras: tuple
    R_rig: np.ndarray
    t_rig: np.ndarray
    bone_length_m: np.ndarray
    bone_std_m: np.ndarray
    marker_offset_m: np.ndarray
    marker_std_m: np.ndarray
    focal_std_px: np.ndarray
    rig_rotation_std_deg: np.ndarray
    estimates: tuple
    unconstrained: tuple
    rms_px: float
    iterations: int
    converged: bool
    n_pose_sets: int
    dropped: tuple = ()
    poses: tuple = field(default=(), repr=False)

    def summary(self):
        """A readable table of the estimates, then the advice."""
        lines = [f"{self.n_pose_sets} frame-sets, RMS {self.rms_px:.3f} px, {self.iterations} iterations"]
        for e in self.estimates:
            lines.append("  " + e.line())
        if self.unconstrained:
            lines.append("not fixed by these poses:")
            for e in self.unconstrained:
                lines.append(f"  {e.name}: +-{e.std:.3g} {e.unit}; {e.advice}")
        return "\n".join(lines)


def _span(layout, joint_length):
    from ..model.kinematics import forward

    offset = joint_length[:, None] * layout.direction
    origin = forward(layout.parent, offset, np.tile(np.eye(3), (len(joint_length), 1, 1)))[1]
    return float(origin[:, 1].max() - origin[:, 1].min())


def measured_puppet(template: Puppet, joint_length, marker_offset, height_m):
    """The template with new bone lengths (N,) along its rest directions, marker offsets (N, 3) in each joint's
    frame and a new height: its joints, types, limits and colours are kept."""
    dirs = make_layout(template, 1).direction
    sized = Puppet(name=template.name + "-measured", height_m=float(height_m), joints=template.joints, source="",
                   marker_radius_m=template.marker_radius_m)
    out = sized.with_bone_offsets(np.asarray(joint_length, dtype=float)[:, None] * dirs)
    return out.with_marker_offsets(np.asarray(marker_offset, dtype=float)[list(template.marker_joints)])


def result_from_fit(cal, shared, frames, outcome, dropped) -> SelfcalResult:
    """The fit in the user's gauge (the scale option), with the covariance carried through the scaling."""
    lay, template = cal.layout, cal.template
    L = cal.kin.joint_lengths(shared.lengths)
    span0 = _span(lay, lay.template_length)

    def height_of(L_joint):
        return template.height_m * _span(lay, L_joint) / span0

    if cal.options.bone is not None:
        i = template.index(cal.options.bone[0])

        def gauge(lengths):
            return cal.options.bone[1] / cal.kin.joint_lengths(lengths)[i]
    else:
        target = cal.options.height_m if cal.options.height_m is not None else template.height_m

        def gauge(lengths):
            return target / height_of(cal.kin.joint_lengths(lengths))
    k = gauge(shared.lengths)
    # covariance in the user's gauge: theta' = k(theta) theta on the length-like columns
    n = lay.n_shared
    length_cols = np.zeros(n, dtype=bool)
    length_cols[lay.slices["bones"]] = True
    length_cols[lay.slices["markers"]] = True
    theta = np.zeros(n)
    theta[lay.slices["bones"]] = shared.lengths
    for m, cols in enumerate(lay.marker_cols):
        theta[cols] = lay.marker_basis[m].T @ shared.marker_offset[m]
    rig_t_cols = [lay.slices["rig"].start + 6 * (c - 1) + 3 + a for c in range(1, lay.n_cameras) for a in range(3)]
    length_cols[rig_t_cols] = True
    for c in range(1, lay.n_cameras):
        theta[lay.slices["rig"].start + 6 * (c - 1) + 3:lay.slices["rig"].start + 6 * c] = shared.t_rig[c]
    grad = np.zeros(n)
    eps = 1e-7
    for b in range(lay.n_bones):
        d = shared.lengths.copy()
        d[b] += eps * max(abs(d[b]), 1e-3)
        grad[lay.slices["bones"].start + b] = (gauge(d) - k) / (d[b] - shared.lengths[b])
    G = np.eye(n)
    G[length_cols, :] *= 0.0
    G[length_cols, length_cols] = k
    G[length_cols] += np.outer(theta[length_cols], grad)
    cov = G @ outcome.cov_shared @ G.T
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    N = len(template.joints)
    bone_length = L * k
    bone_length[0] = 0.0
    bone_std = np.zeros(N)
    for b, joints in enumerate(lay.bone_joints):
        for j in joints:
            bone_std[j] = std[lay.slices["bones"].start + b]
    marker_offset = joint_marker_offsets(template)
    marker_std = np.zeros((N, 3))
    for m, cols in enumerate(lay.marker_cols):
        j = lay.marker_joint[m]
        marker_offset[j] = shared.marker_offset[m] * k
        B = lay.marker_basis[m]
        marker_std[j] = np.sqrt(np.maximum(np.diag(B @ cov[np.ix_(cols, cols)] @ B.T), 0.0))
    ni = lay.n_intrinsic_per_camera
    cams, focal_std = [], []
    for c, cam in enumerate(cal.cameras):
        col = lay.slices["intrinsics"].start + ni * c
        focal_std.append(std[col])
        f = shared.focal[c]
        K = np.array([[f, 0.0, shared.pp[c, 0]], [0.0, f, shared.pp[c, 1]], [0.0, 0.0, 1.0]])
        dist = np.zeros(5)
        dist[0] = shared.k1[c]
        cams.append(Intrinsics(K, dist, cam.width, cam.height, calibrated=True))
    rig_std = np.zeros(lay.n_cameras)
    for c in range(1, lay.n_cameras):
        col = lay.slices["rig"].start + 6 * (c - 1)
        rig_std[c] = math.degrees(math.sqrt(max(np.trace(cov[col:col + 3, col:col + 3]), 0.0)))
    height = height_of(L) * k
    puppet = measured_puppet(template, bone_length, marker_offset, height)
    estimates, unconstrained = describe_unconstrained(
        lay, bone_length, bone_std, marker_offset, marker_std, np.array([c.focal_px for c in cams]),
        np.array(focal_std), rig_std, height)
    return SelfcalResult(
        puppet=puppet, cameras=tuple(cams), R_rig=shared.R_rig.copy(), t_rig=shared.t_rig * k,
        bone_length_m=bone_length, bone_std_m=bone_std, marker_offset_m=marker_offset, marker_std_m=marker_std,
        focal_std_px=np.array(focal_std), rig_rotation_std_deg=rig_std, estimates=estimates,
        unconstrained=unconstrained, rms_px=outcome.rms_px, iterations=outcome.iterations,
        converged=outcome.converged, n_pose_sets=len(frames), dropped=dropped,
        poses=tuple(f.R_local.copy() for f in frames))


