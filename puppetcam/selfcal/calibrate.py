"""Measure a puppet and its cameras from frame-sets of varied held poses: the public entry points.

``calibrate_puppet(template, pose_sets, cameras)`` runs the whole thing; :class:`PuppetCalibrator` does it
incrementally (add a frame-set, re-estimate warm, read the estimates and their uncertainties), for a wizard that
shows the estimate shrinking. Each frame-set is one held pose: ``points_px`` (S, C, M, 2), S shots (the figure
turned between them, or one shot of a recording), C cameras of a rig, rows in ``template.marker_names`` order.
"""

from __future__ import annotations

import logging

import numpy as np

from ..model.camera import Intrinsics
from ..model.puppet import Puppet
from .bundle import Bundle, BundleSettings
from .layout import Layout, joint_marker_offsets, make_layout
from .options import SelfcalError, SelfcalOptions, check_scale
from .result import SelfcalResult, _span, measured_puppet, result_from_fit
from .residuals import Kinematics, Shared, frame_residuals
from .start import check_cameras, initial_frames, initial_rig, solve_pose_set
from .twins import hinge_twins, mirrored, walking_back
from .weights import noise_scales

log = logging.getLogger(__name__)

MIN_POSE_SETS = 5
DISTINCT_FRACTION = 0.03  # two frame-sets whose markers (root frame) all agree within this share of the height
# are one pose (compared as marker positions: a straight limb's twist is not seen, its angles are arbitrary)
MIN_SEEN_FRACTION = 0.5  # a marker seen in fewer frame-sets than this share cannot be measured
# a frame-set fitting worse than OUTLIER_PX and OUTLIER_FACTOR times the median frame-set is solved again: with
# about 60 residuals a frame-set, three times the median RMS (nine times its chi-square) is not noise
OUTLIER_PX = 1.5
OUTLIER_FACTOR = 3.0
FIRST_STAGE_MARKER_PRIOR = 0.01  # the first, coarse fit's marker prior (3 mm per axis on a 30 cm puppet)
# a frame-set solved again with the measurement that fits this share better than before: the whole is fitted again
SECOND_LOOK_GAIN = 0.1
# a limb's mirror twin replaces the measurement when it lowers the cost by more than this many residual variances
# (one chi-square unit: two minima the images cannot tell apart keep the one reached from the template)
TWIN_GAIN = 1.0
# what each fit of an estimate is called in its progress reports, in the order they can run ("mirror twin of" is
# followed by the hinge joint's name); "bones and cameras" runs only on the first estimate
ATTEMPT_STAGES = ("everything", "flipped poses solved again", "outliers left out")
STAGES = ("bones and cameras", *ATTEMPT_STAGES, "every pose solved again", "mirror twin of", "weighted by noise")


class PuppetCalibrator:
    """Incremental measurement: ``add`` frame-sets, ``estimate`` (warm from the previous estimate).

    template : the puppet whose joints, types and rest directions are kept; cameras : each camera's starting
    intrinsics (:func:`puppetcam.default_intrinsics` when unknown, their image size matters).
    """

    def __init__(self, template: Puppet, cameras, options: SelfcalOptions | None = None):
        check_cameras(cameras)
        self.template = template
        self.cameras = tuple(cameras)
        self.options = options or SelfcalOptions()
        check_scale(template, self.options)
        self.layout: Layout = make_layout(template, len(self.cameras), symmetric=self.options.symmetric,
                                          principal_point=self.options.principal_point, k1=self.options.k1)
        self.kin = Kinematics(self.layout)
        self.points = []
        self.coverage = []  # per frame-set (S, C, M) each detection's rim coverage, NaN where not known
        self._starts = []  # per frame-set (pose, views) from the solver, None if unsolved
        self._shared = None
        self._frames = {}

    @property
    def n_pose_sets(self):
        return len(self.points)

    def add(self, points_px, coverage=None):
        """Add one frame-set: (S, C, M, 2) pixels (or (C, M, 2) for one shot). Solves it alone for the start.
        coverage : (S, C, M) (or (C, M)), optional: the share of each marker's rim its detection saw
        (``Detection.coverage``); partly covered markers are then weighted by their measured noise."""
        pts = np.asarray(points_px, dtype=float)
        if pts.ndim == 3:
            pts = pts[None]
        M = len(self.template.marker_joints)
        if pts.ndim != 4 or pts.shape[1:] != (len(self.cameras), M, 2):
            raise SelfcalError(f"a frame-set must have shape (shots, {len(self.cameras)}, {M}, 2), got {pts.shape}")
        if np.isinf(pts).any():
            raise SelfcalError("a frame-set has an infinite coordinate; mark missing markers with NaN")
        cov = np.full(pts.shape[:3], np.nan)
        if coverage is not None:
            given = np.asarray(coverage, dtype=float)
            if given.shape not in (pts.shape[:3], pts.shape[1:3]):
                raise SelfcalError(f"a frame-set's coverage must have shape {pts.shape[:3]}, got {given.shape}")
            cov[:] = given
        self.points.append(pts)
        self.coverage.append(cov)
        self._starts.append(solve_pose_set(self.template, pts, self.cameras))
        return self

    # -- checks with messages naming what is missing
    def _check(self, usable):
        names = self.template.marker_names
        n = len(usable)
        if n < MIN_POSE_SETS:
            failed = len(self.points) - n
            extra = f" ({failed} could not be solved: too few markers seen)" if failed else ""
            raise SelfcalError(f"too few poses: {n} usable frame-set(s){extra}; hold at least {MIN_POSE_SETS} "
                               "(10 to 30 is best) different poses, bending each elbow and knee and raising each "
                               "arm and leg in some of them")
        seen = np.array([np.isfinite(self.points[f]).all(axis=-1).any(axis=(0, 1)) for f in usable])  # (F, M)
        frac = seen.mean(axis=0)
        rare = [f"{names[m]} ({int(seen[:, m].sum())} of {n})" for m in np.flatnonzero(frac < MIN_SEEN_FRACTION)]
        if rare:
            raise SelfcalError(f"marker(s) missing in most frame-sets: {', '.join(rare)}; each marker must be seen "
                               "in at least half of them: check its colour (puppetcam colours learn) and that "
                               "nothing covers it")

    def _check_distinct(self, shared, frames):
        """SelfcalError when the fitted frame-sets hold too few different poses (compared as the markers' positions
        in the root frame, fitted with the measured puppet: the template's own solves can differ for one pose)."""
        tol = DISTINCT_FRACTION * self.template.height_m
        distinct = []
        for st in frames:
            P = self.kin.markers(shared, st.R_local)[2]
            if not any(np.linalg.norm(P - Q, axis=1).max() < tol for Q in distinct):
                distinct.append(P)
        if len(distinct) < MIN_POSE_SETS:
            raise SelfcalError(f"the {len(frames)} frame-sets show only {len(distinct)} distinct pose(s) (a pose "
                               f"repeated): hold at least {MIN_POSE_SETS} different poses, moving the arms and legs "
                               "between them")

    def _shared_start(self, usable):
        C = len(self.cameras)
        R_rig, t_rig = initial_rig([self._starts[f][1] for f in usable], C)
        mo = joint_marker_offsets(self.template)[list(self.layout.marker_joint)]
        lengths = np.array([self.layout.template_length[j[0]] for j in self.layout.bone_joints])
        return Shared(lengths=lengths, marker_offset=mo.copy(),
                      focal=np.array([c.focal_px for c in self.cameras]),
                      pp=np.array([[c.K[0, 2], c.K[1, 2]] for c in self.cameras]),
                      k1=np.array([c.dist[0] if c.dist.size else 0.0 for c in self.cameras]),
                      R_rig=R_rig, t_rig=t_rig)

    def estimate(self, *, progress=None) -> SelfcalResult:
        """Bundle-adjust every frame-set added so far (warm from the last estimate). Raises SelfcalError.

        progress : called as ``progress(stage, iteration, cost)`` after each iteration of each of the fits the
        estimate runs in turn (about ten on the mannequin, fewer when warm), ``stage`` naming the fit ("bones and
        cameras", "everything", ..., see :data:`STAGES`) and ``iteration`` counting from 1 in each; a fit stops
        where it converges, at the latest after ``options.max_iterations``."""
        usable = [f for f, s in enumerate(self._starts) if s is not None]
        self._check(usable)
        warm = self._shared is not None
        if not warm:
            self._shared = self._shared_start(usable)
        start_shared = self._shared
        new = [f for f in usable if f not in self._frames]
        for f in new:
            pose, views = self._starts[f]
            self._frames[f] = initial_frames(pose, views, self._shared.R_rig, self._shared.t_rig)
        if warm and new:
            # the new frame-sets were solved with the template and the starting intrinsics: settle them under
            # the current estimate before everything moves together
            self._frames.update(dict(zip(new, self._settle(self._shared, new, [self._frames[f] for f in new]))))
        frames = [self._frames[f] for f in usable]
        settings = BundleSettings(max_iterations=self.options.max_iterations, huber_px=self.options.huber_px)
        dropped = [f for f in range(len(self.points)) if f not in usable]
        if not warm:
            # coarse to fine: the bones and cameras first, with the markers held near the template's places, then
            # everything; freed at once, a marker offset and a bone it trades with can settle into a worse minimum
            # together (a forearm's marker and the upper arm's length, seen on a puppet with markers missing in
            # some views)
            shared, frames, _ = self._bundle(usable, settings, prior=FIRST_STAGE_MARKER_PRIOR).adjust(
                start_shared, frames, start=start_shared, progress=_staged(progress, "bones and cameras"))
            start_shared = shared
        for attempt in range(3):
            bundle = self._bundle(usable, settings)
            shared, frames, outcome = bundle.adjust(start_shared, frames, start=start_shared,
                                                    progress=_staged(progress, ATTEMPT_STAGES[attempt]))
            self._shared = shared
            self._frames.update(dict(zip(usable, frames)))
            rms = np.array([_frame_rms(self.kin, shared, st, self.points[f]) for f, st in zip(usable, frames)])
            bad = [k for k in range(len(usable)) if rms[k] > max(OUTLIER_PX, OUTLIER_FACTOR * np.median(rms))]
            if not bad or attempt == 2:
                break
            if attempt == 0:
                # a frame-set the template's solve put in a wrong configuration (a limb flipped): solve it again
                # with the puppet and cameras measured so far, then settle it
                puppet, cams = self._current(shared)
                for k in bad:
                    again = self._solve_again(puppet, cams, shared, usable[k])
                    if again is not None:
                        frames[k] = again
                settled = self._settle(shared, [usable[k] for k in bad], [frames[k] for k in bad])
                for k, st in zip(bad, settled):
                    frames[k] = st
            else:
                # still no fit: leave those frame-sets out (reported in ``dropped``)
                log.info("leaving out frame-sets %s: RMS %s px", [usable[k] for k in bad], rms[bad])
                dropped += [usable[k] for k in bad]
                keep = [k for k in range(len(usable)) if k not in bad]
                usable = [usable[k] for k in keep]
                frames = [frames[k] for k in keep]
                self._check(usable)
            start_shared = shared
        frames, better = self._second_look(shared, frames, usable)
        if better:
            log.info("%d frame-set(s) fit better solved again with the measurement: fitting again", better)
            shared, frames, outcome = self._bundle(usable, settings).adjust(
                shared, frames, start=start_shared, progress=_staged(progress, "every pose solved again"))
            self._shared = shared
            self._frames.update(dict(zip(usable, frames)))
        shared, frames, outcome = self._twin_look(shared, frames, outcome, usable, settings, start_shared, progress)
        scales = self._noise_scales(shared, frames, usable)
        if scales is not None:  # partly covered markers measured noisier: fit again, each point by its noise
            bundle = self._bundle(usable, settings, scales=scales)
            shared, frames, outcome = bundle.adjust(shared, frames, start=start_shared,
                                                    progress=_staged(progress, "weighted by noise"))
            self._shared = shared
            self._frames.update(dict(zip(usable, frames)))
        self._check_distinct(shared, frames)
        return result_from_fit(self, shared, frames, outcome, tuple(sorted(dropped)))

    def _second_look(self, shared, frames, usable):
        """Every usable frame-set solved again from scratch with the puppet and cameras measured so far (the pose
        solver tries each limb's configurations), settled with them held, kept where it fits better.

        The starts come from the template puppet and the guessed cameras; a few frame-sets can keep a limb in a
        wrong configuration that fits only a little worse, and the bundle then bends the shared geometry to them
        (a forearm 3 % of the height off, confidently, on a drawn session). Returns (frames, the number that fit
        more than SECOND_LOOK_GAIN better); the frames are the given ones when that number is 0."""
        puppet, cams = self._current(shared)
        todo, starts = [], []
        for k, f in enumerate(usable):
            again = self._solve_again(puppet, cams, shared, f)
            if again is not None:
                todo.append(k)
                starts.append(again)
        if not todo:
            return frames, 0
        settled = self._settle(shared, [usable[k] for k in todo], starts)
        out, better = list(frames), 0
        for k, state in zip(todo, settled):
            old = _frame_rms(self.kin, shared, frames[k], self.points[usable[k]])
            new = _frame_rms(self.kin, shared, state, self.points[usable[k]])
            if new < old:
                out[k] = state
                better += new < (1 - SECOND_LOOK_GAIN) * old
        return (out, better) if better else (frames, 0)

    def _twin_look(self, shared, frames, outcome, usable, settings, start, progress):
        """Each hinged limb's mirror twin (:mod:`.twins`) fitted from the current measurement, kept where it fits
        better by more than TWIN_GAIN times the residual variance; returns (shared, frames, outcome)."""
        bundle = self._bundle(usable, settings)
        cost = bundle.cost(shared, frames, start)
        for twin in hinge_twins(self.layout):
            tw_shared, tw_frames = mirrored(self.kin, twin, shared, frames)
            name = self.template.joints[twin.hinge].name
            tw_shared, tw_frames, tw_outcome = bundle.adjust(
                tw_shared, tw_frames, start=start, progress=_staged(progress, f"mirror twin of {name}"),
                abandon=walking_back(twin, shared.marker_offset, tw_shared.marker_offset))
            if tw_outcome.message != "abandoned" and tw_outcome.cost < cost - TWIN_GAIN * outcome.sigma_px ** 2:
                log.info("the mirror twin of %s fits better (cost %.4g against %.4g): kept", name, tw_outcome.cost,
                         cost)
                shared, frames, outcome, cost = tw_shared, tw_frames, tw_outcome, tw_outcome.cost
                self._shared = shared
                self._frames.update(dict(zip(usable, frames)))
        return shared, frames, outcome

    def _solve_again(self, puppet, cams, shared, f):
        """Frame-set ``f`` solved from scratch by the pose solver with ``puppet`` and ``cams`` (the measurement so
        far, :meth:`_current`), as a FrameState in the rig of ``shared``; None when it cannot be solved."""
        again = solve_pose_set(puppet, self.points[f], cams)
        return None if again is None else initial_frames(again[0], again[1], shared.R_rig, shared.t_rig)

    def _settle(self, shared, fs, states):
        """The FrameStates of frame-sets ``fs`` fitted from ``states`` with the shared unknowns held."""
        settle = Bundle(self.kin, [self.points[f] for f in fs], self._image_sizes,
                        settings=BundleSettings(max_iterations=30, huber_px=self.options.huber_px))
        _, settled, _ = settle.adjust(shared, list(states), fix_shared=True)
        return settled

    @property
    def _image_sizes(self):
        return [(c.width, c.height) for c in self.cameras]

    def _bundle(self, usable, settings, scales=None, prior="options"):
        """The bundle adjustment of the usable frame-sets, with the marker prior of the options (or ``prior``: a
        share of the height, or None)."""
        share = self.options.marker_prior if prior == "options" else prior
        marker_prior = None
        if share is not None:
            mean = joint_marker_offsets(self.template)[list(self.layout.marker_joint)]
            marker_prior = (mean, share * self.template.height_m)
        return Bundle(self.kin, [self.points[f] for f in usable], self._image_sizes, settings=settings,
                      scales=scales, marker_prior=marker_prior)

    def _noise_scales(self, shared, frames, usable):
        """Per usable frame-set (S, C, M) noise scales by detection coverage (:mod:`.weights`), from the fit's
        residuals; None when no coverage is known or every group fits alike."""
        if not any(np.isfinite(self.coverage[f]).any() for f in usable):
            return None
        res, cov, seen_all = [], [], []
        for f, st in zip(usable, frames):
            r, _, _, seen = frame_residuals(self.kin, shared, st, self.points[f], jacobian=False)
            res.append(r)
            cov.append(self.coverage[f][seen])
            seen_all.append(seen)
        flat = noise_scales(np.concatenate(res), np.concatenate(cov))
        if np.all(flat == 1.0):
            return None
        out, k = [], 0
        for seen in seen_all:
            scale = np.ones(seen.shape)
            n = int(seen.sum())
            scale[seen] = flat[k:k + n]
            k += n
            out.append(scale)
        log.info("noise scales by coverage: %s", np.unique(np.round(flat, 2)))
        return out

    def _current(self, shared):
        """The puppet and cameras of the current estimate at the fitting scale (for re-solving frame-sets)."""
        L = self.kin.joint_lengths(shared.lengths)
        mo = joint_marker_offsets(self.template)
        mo[list(self.layout.marker_joint)] = shared.marker_offset
        span0 = _span(self.layout, self.layout.template_length)
        puppet = measured_puppet(self.template, L, mo, self.template.height_m * _span(self.layout, L) / span0)
        cams = [Intrinsics(np.array([[shared.focal[c], 0, shared.pp[c, 0]], [0, shared.focal[c], shared.pp[c, 1]],
                                     [0, 0, 1.0]]), np.array([shared.k1[c], 0, 0, 0, 0]), cam.width, cam.height)
                for c, cam in enumerate(self.cameras)]
        return puppet, cams


def _staged(progress, stage):
    """``progress(stage, iteration, cost)`` as the ``progress(iteration, cost)`` of one fit, or None."""
    return None if progress is None else (lambda it, cost: progress(stage, it, cost))


def _frame_rms(kin, shared, state, points):
    r, _, _, _ = frame_residuals(kin, shared, state, points, jacobian=False)
    return float(np.sqrt(np.mean(np.sum(r * r, axis=1)))) if len(r) else 0.0


def calibrate_puppet(template: Puppet, pose_sets, cameras, *, options: SelfcalOptions | None = None,
                     progress=None, coverage=None) -> SelfcalResult:
    """Measure ``template``'s bone lengths and marker offsets and the cameras from frame-sets of held poses.

    Parameters
    ----------
    template : Puppet
        The figure's joints and types (the bundled mannequin by default); its lengths are the start.
    pose_sets : sequence of ndarray, each (S, C, M, 2) (or (C, M, 2))
        Per held pose, the markers' pixels in each shot and camera, NaN where unseen.
    cameras : sequence of C Intrinsics
        The starting intrinsics (:func:`puppetcam.default_intrinsics` when uncalibrated).
    options : SelfcalOptions, optional
        Symmetry, what to estimate, and the scale.
    progress : callable, optional
        Called as ``progress(stage, done, total)``: ``"solving"`` per frame-set (of all), then per iteration of
        each fit ``"adjusting: "`` and the fit's name (:data:`STAGES`), ``done`` counting from 1 in each fit and
        ``total`` 0 (not known ahead: a fit stops where it converges).
    coverage : sequence of ndarray, each (S, C, M), optional
        Per frame-set the share of each marker's rim its detection saw (NaN unknown): partly covered markers are
        weighted by the noise the fit measures for them.

    Returns
    -------
    SelfcalResult

    Raises
    ------
    SelfcalError
        Too few poses, one pose repeated, markers missing in most frame-sets, or a bad scale option.
    """
    cal = PuppetCalibrator(template, cameras, options)
    pose_sets = list(pose_sets)
    coverage = [None] * len(pose_sets) if coverage is None else list(coverage)
    if len(coverage) != len(pose_sets):
        raise SelfcalError(f"coverage for {len(coverage)} frame-sets, points for {len(pose_sets)}")
    for k, (pts, cov) in enumerate(zip(pose_sets, coverage)):
        cal.add(pts, cov)
        if progress is not None:
            progress("solving", k + 1, len(pose_sets))
    return cal.estimate(progress=None if progress is None else fit_progress(progress))


def fit_progress(progress):
    """The ``progress(stage, done, total)`` of :func:`calibrate_puppet` (and of the app's measuring jobs) as the
    ``progress(stage, iteration, cost)`` that :meth:`PuppetCalibrator.estimate` calls."""
    return lambda stage, it, cost: progress(f"adjusting: {stage}", it, 0)
