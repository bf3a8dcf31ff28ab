"""Values the solver hands out: views, rigs, options and the solve result."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.kinematics import Pose
from ..model.pose_prior import PosePrior
from ..model.views import Rig, View  # noqa: F401  (re-exported: solve results carry them)
from .lm import LMSettings


@dataclass(frozen=True)
class SolverOptions:
    """Options of :func:`puppetcam.solve.solve`.

    huber_px : robust loss threshold in pixels (None: plain least squares)
    max_rms_px : a fit whose RMS reprojection error exceeds this is reported as failed
    sigma_view_rot_deg, sigma_view_t_height : prior sigmas of the view rotation and translation (the
        latter in figure heights); with the joints' sigmas only their relative sizes matter
    cold_fallback : when a warm start fails, run the full cold start
    n_hypotheses : how many distinct poses a one-camera solve returns
    pose_prior : how one-camera hypotheses are ranked besides the image and the limits: True, the bundled
        prior learned from real motion when the puppet has its limbs (:func:`puppetcam.model.pose_prior.pose_prior_for`);
        False, none; or a :class:`~puppetcam.model.pose_prior.PosePrior`
    pose_prior_weight_px : the same prior as a weak term inside every LM fit (:mod:`puppetcam.solve.prior_rows`):
        each limb's best mixture component's Mahalanobis residual, scaled to pixels by this; 0 (the default)
        leaves it out and every fit exactly as without it. Equal to the detection noise (0.5 px) it makes the
        fit the posterior's mode; see docs/solver.md for the value measured
    """

    huber_px: float | None = None
    max_rms_px: float = 3.0
    sigma_view_rot_deg: float = 60.0
    sigma_view_t_height: float = 1.0
    cold_fallback: bool = True
    n_hypotheses: int = 8
    lm: LMSettings = field(default_factory=LMSettings)
    warm_max_iterations: int = 30
    pose_prior: object = True
    pose_prior_weight_px: float = 0.0

    def __post_init__(self):
        if self.huber_px is not None and not self.huber_px > 0:
            raise ValueError(f"huber_px must be positive or None, got {self.huber_px!r}")
        for name in ("max_rms_px", "sigma_view_rot_deg", "sigma_view_t_height"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        w = self.pose_prior_weight_px
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not 0.0 <= w < 1e3:
            raise ValueError(f"pose_prior_weight_px must be a number from 0 (off) to below 1000, got {w!r}")
        for name in ("n_hypotheses", "warm_max_iterations"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
        if not (self.pose_prior is True or self.pose_prior is False or isinstance(self.pose_prior, PosePrior)):
            raise ValueError(f"pose_prior must be True, False or a PosePrior, got {self.pose_prior!r}")
        if not isinstance(self.lm, LMSettings):
            raise ValueError(f"lm must be an LMSettings, got {type(self.lm).__name__}")


@dataclass(frozen=True)
class SolveResult:
    """The outcome of one solve; falsy when it failed (``message`` says why).

    pose : internal pose; views : per camera (None for a camera left out for too few markers)
    root_in_rig : the root's pose in the rig frame (locked-rig mode only)
    residuals_px : (C, M) reprojection error per marker, NaN where unobserved
    param_std : (n,) standard deviations of the parameters (tangent layout of puppetcam.solve.state)
    joint_std_deg : (N,) per joint, the RMS standard deviation of its DOFs in degrees (0 for fixed joints); it
        includes a ball joint's twist, which no image fixes when the limb below it is straight
    joint_std_mm : (N,) per joint, the standard deviation of its position relative to the root (pelvis) in mm,
        from the same covariance: how well the pose is known where it shows (0 for the rigid torso)
    hypotheses : for one camera, the distinct candidate poses ranked best first (this result is the first)
    ambiguous_markers : limb markers only one of several cameras saw: their depth is a guess (mirror twin)
    """

    success: bool
    message: str
    pose: Pose | None
    views: tuple
    rms_px: float
    residuals_px: np.ndarray
    iterations: int
    converged: bool
    lambda_trace: tuple
    param_std: np.ndarray
    joint_std_deg: np.ndarray
    n_observations: int
    root_in_rig: View | None = None
    flipped_joints: tuple = ()
    hypotheses: tuple = ()
    method: str = ""
    ambiguous_markers: tuple = ()
    joint_std_mm: np.ndarray | None = None

    def __bool__(self):
        return bool(self.success)
