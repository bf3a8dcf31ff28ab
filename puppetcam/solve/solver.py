"""The public pose solver: validated inputs in, a :class:`SolveResult` out.

``solve`` fits the puppet to per-camera marker points from any number of uncalibrated (free views) or
rig-locked cameras. With a ``start`` (the previous frame's result) it iterates from there; otherwise it runs
the cold start of :mod:`puppetcam.solve.cold`. One camera gives ranked hypotheses
(:mod:`puppetcam.solve.single_view`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..model.camera import Intrinsics
from ..model.kinematics import Pose, rest_pose
from ..model.puppet import Puppet
from . import init
from .cold import cold_solve
from .fitter import Fitter, failed_result, skeleton
from .limits import violations
from .residuals import Problem
from .result import Rig, SolveResult, SolverOptions
from .single_view import solve_single_view

log = logging.getLogger(__name__)
MAX_POINT_PX = 1e6


def build_problem(puppet: Puppet, points_px, cameras, rig: Rig | None = None) -> Problem:
    """Check the inputs and turn pixel points into a :class:`Problem`.

    points_px : (C, M, 2) pixels in ``puppet.marker_names`` order, NaN where a marker is missing
    cameras : sequence of C :class:`Intrinsics`
    """
    pts = np.asarray(points_px, dtype=float)
    M = len(puppet.marker_joints)
    cameras = list(cameras)
    if pts.ndim == 2:
        pts = pts[None]
    if pts.ndim != 3 or pts.shape[1:] != (M, 2):
        raise ValueError(f"points_px must have shape (cameras, {M}, 2) for puppet {puppet.name!r} "
                         f"(markers {', '.join(puppet.marker_names)}), got {np.shape(points_px)}")
    C = pts.shape[0]
    if len(cameras) != C:
        raise ValueError(f"points_px holds {C} camera(s) but {len(cameras)} camera intrinsics were given")
    for c, cam in enumerate(cameras):
        if not isinstance(cam, Intrinsics):
            raise ValueError(f"cameras[{c}] must be an Intrinsics, got {type(cam).__name__}")
    if np.any(np.isinf(pts)):
        c, m, _ = np.argwhere(np.isinf(pts))[0]
        raise ValueError(f"points_px[{c}] has an infinite coordinate for marker {puppet.marker_names[m]!r}; "
                         "mark a missing marker with NaN")
    far = np.nan_to_num(np.abs(pts), nan=0.0) > MAX_POINT_PX
    if far.any():
        c, m, _ = np.argwhere(far)[0]
        raise ValueError(f"points_px[{c}] for marker {puppet.marker_names[m]!r} is {pts[c, m].tolist()}, more than "
                         f"{MAX_POINT_PX:g} px from the image: not a detection")
    if rig is not None and rig.n_cameras != C:
        raise ValueError(f"the rig describes {rig.n_cameras} camera(s) but points_px holds {C}")
    if any(cam.distorted for cam in cameras):
        uv = np.stack([cam.normalise(pts[c]) for c, cam in enumerate(cameras)])
    else:
        # all pinhole: one affine map for every camera (NaN stays NaN)
        K = np.stack([cam.K for cam in cameras])
        y = (pts[..., 1] - K[:, 1, 2, None]) / K[:, 1, 1, None]
        x = (pts[..., 0] - K[:, 0, 2, None] - K[:, 0, 1, None] * y) / K[:, 0, 0, None]
        uv = np.stack([x, y], axis=-1)
    observed = ~np.isnan(uv[..., 0]) & ~np.isnan(uv[..., 1])
    focal = np.array([cam.focal_px for cam in cameras])
    if rig is None:
        return Problem(uv, observed, focal, np.arange(C), np.broadcast_to(np.eye(3), (C, 3, 3)).copy(),
                       np.zeros((C, 3)))
    return Problem(uv, observed, focal, np.zeros(C, dtype=int), np.array(rig.R_cam_from_rig),
                   np.array(rig.t_cam_from_rig), locked=True)


def points_from_mapping(puppet: Puppet, per_camera):
    """(C, M, 2) points from a list of {joint name: (x, y)} dicts; unknown joint names raise ValueError."""
    out = np.full((len(per_camera), len(puppet.marker_joints), 2), np.nan)
    row = {name: m for m, name in enumerate(puppet.marker_names)}
    for c, mapping in enumerate(per_camera):
        for name, xy in mapping.items():
            if name not in row:
                raise ValueError(f"camera {c}: no marker {name!r} on puppet {puppet.name!r}; "
                                 f"its markers are {', '.join(puppet.marker_names)}")
            out[c, row[name]] = xy
    return out


def solve(puppet: Puppet, points_px: ArrayLike, cameras: Sequence[Intrinsics], *, rig: Rig | None = None,
          start=None, options: SolverOptions | None = None) -> SolveResult:
    """Fit ``puppet`` to marker points seen by one or more cameras.

    Parameters
    ----------
    puppet : Puppet
        The figure (:func:`puppetcam.default_puppet` or :func:`puppetcam.load_puppet`).
    points_px : array_like, shape (C, M, 2)
        Pixels per camera, rows in ``puppet.marker_names`` order, NaN where a marker is missing.
    cameras : sequence of Intrinsics, length C
        Each camera's intrinsics (:func:`puppetcam.default_intrinsics` when uncalibrated).
    rig : Rig, optional
        Known relative camera poses (locked-rig mode: 6 root unknowns instead of 6 per camera).
    start : SolveResult or (Pose, views) or "neutral", optional
        A previous result to warm-start from; ``"neutral"`` runs the paper's plain method from the rest pose
        facing each camera (for comparison); None: the cold start.
    options : SolverOptions, optional
        The solver's settings.

    Returns
    -------
    SolveResult
        The pose, each camera's view and the fit's figures; falsy when the fit failed (``message`` says why).

    Raises
    ------
    ValueError
        Points, cameras or start of the wrong shape or kind.

    Examples
    --------
    >>> import numpy as np
    >>> import puppetcam
    >>> from puppetcam.synth.problems import make_problem
    >>> puppet = puppetcam.default_puppet()
    >>> problem = make_problem(puppet, np.random.default_rng(1), n_cameras=2, noise_px=0.3)
    >>> problem.points_px.shape
    (2, 15, 2)
    >>> result = puppetcam.solve(puppet, problem.points_px, problem.cameras)
    >>> bool(result), result.rms_px < 1.0
    (True, True)
    """
    options = options or SolverOptions()
    problem = build_problem(puppet, points_px, cameras, rig)
    fitter = Fitter(puppet, problem, options)
    too_few = fitter.too_few_markers()
    if too_few is not None:
        return too_few
    if problem.free_views:
        few = [c for c in range(problem.n_cameras) if problem.observed[c].sum() < 3]
        if few:
            return failed_result(problem, f"camera(s) {few} see fewer than 3 markers: their views are "
                                          "undetermined; leave them out of this solve",
                                 int(problem.obs_camera.size), "none")

    if isinstance(start, str):
        if start != "neutral":
            raise ValueError(f"start must be None, a SolveResult, (pose, views) or 'neutral', got {start!r}")
        # the paper's plain method: rest pose facing each camera, nothing else
        R, t = init.neutral_views(problem.uv, problem.observed, fitter.skel.rest_markers)
        return fitter.result(fitter.fit(fitter.state(rest_pose(puppet), R, t)), method="neutral")

    if start is not None:
        out = fitter.fit(_warm_state(fitter, start), max_iterations=options.warm_max_iterations)
        result = fitter.result(out, method="warm")
        if result or not options.cold_fallback:
            return result
        log.info("warm start failed (%s); trying a cold start", result.message)

    if problem.n_cameras == 1:
        return solve_single_view(fitter)
    return cold_solve(fitter)


def _warm_state(fitter, start):
    if isinstance(start, SolveResult):
        if start.pose is None:
            raise ValueError("start is a failed SolveResult with no pose; solve cold instead (start=None)")
        pose, views = start.pose, start.views
    elif isinstance(start, tuple) and len(start) == 2 and isinstance(start[0], Pose):
        pose, views = start
    else:
        raise ValueError(f"start must be None, a SolveResult, (pose, views) or 'neutral', got {type(start).__name__}")
    if pose.R_local.shape != (len(fitter.puppet.joints), 3, 3):
        raise ValueError(f"start pose has {pose.R_local.shape[0]} joints, puppet {fitter.puppet.name!r} has "
                         f"{len(fitter.puppet.joints)}")
    problem = fitter.problem
    if len(views) != problem.n_cameras or any(v is None for v in views):
        raise ValueError(f"start has {len(views)} view(s) for {problem.n_cameras} camera(s)")
    return fitter.state(pose, np.stack([v.R_cam_from_root for v in views]),
                        np.stack([v.t_cam_from_root for v in views]))


def limit_violation_deg(puppet: Puppet, pose: Pose):
    """Per-joint distance outside the joint limits in degrees: ndarray, shape (N,)."""
    return np.degrees(violations(skeleton(puppet), pose.R_local, pose.hinge_angle))
