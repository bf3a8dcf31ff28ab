"""Frames to poses, one frame-set at a time: detect each camera's markers, solve, remember for the next frame.

The tracker is the streaming heart of replay and of the app's live view. Each step:

1. predicts every marker's pixel position and apparent size from the previous solve, so the detector can pick
   the right blob and search only around the predictions;
2. detects the markers in each camera's image; a camera whose search comes back with fewer markers than it
   had (a big move, a dropped frame, a cut in the recording) is searched again over its whole image, and so
   is one that has been missing markers for 30 frames (they may have left the region searched);
3. solves warm from the previous frame. When that fails, leaves found markers unexplained, or followed a thin
   detection, the whole images are searched and solved cold as well, and the answer that explains more markers
   with a sane residual is kept: a jump between frames costs that frame some extra work, not the frame;
4. once enough frames have been solved with free views, estimates the cameras' relative poses from them and
   from then on solves with the rig locked (6 unknowns a frame instead of 6 per camera); an estimated rig that
   stops fitting (the cameras were moved) is dropped and learned again;
5. follows each camera's marker hues as its white balance drifts (:class:`puppetcam.markers.HueAdapter`), from
   the markers the solve confirmed, and learns the markers' physical size for the size predictions.

It keeps only the previous result, so memory stays flat however long the recording is. A bad frame (an image
of the wrong size, all black, all one colour, not an image at all) never raises: the camera sits the frame out
and the FrameFit's ``notes`` say why.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from ..markers.adapt import HueAdapter
from ..markers.detector import MarkerDetector
from ..markers.image import check_image
from ..model.camera import Intrinsics
from ..model.puppet import Puppet
from ..model.views import Rig
from ..solve import SolveResult, SolverOptions, rig_from_solves, skeleton
from .fitting import FrameSolver, better
from .framefit import FrameFit, inliers, predict_markers

log = logging.getLogger(__name__)

THIN_LOSS = 2  # a camera finding this many markers fewer than last frame is searched over its whole image
REACQUIRE_EVERY = 30  # a camera missing markers is searched over its whole image at least every this many frames
FIGURE_GROW = 0.35  # a marker lost in one camera is looked for this share of the figure's size around it
JUMPY = (2, 5)  # when this many of the last frames needed recovering, every frame is searched whole and solved
# cold as well (independent poses, a 5 fps capture of fast motion): predictions have stopped predicting
MAX_RADIUS_SAMPLES = 400
DROPPED_DOUBT = 2  # a fit that had to leave out this many found markers is raced against a cold one (one is
# usually a marker half hidden behind a limb, its centre off)


class Tracker:
    """Streaming detection and solving for a fixed set of cameras.

    cameras : C Intrinsics, in the order images are passed to :meth:`step`
    detector : a MarkerDetector for the puppet's markers, shared by all cameras, or a sequence of C of them (one
        per camera: cameras see hues differently, so each can have its own learned colours)
    rig : a known rig to lock from the start (None: free views); a given rig is never dropped
    lock_rig_after : after this many good free-view solves, estimate the rig and lock it (None: never)
    roi_margin_px : search only this far around predicted markers (None: the whole image)
    recover : search the whole images and solve cold when tracking around the predictions fails (see above)
    adapt_colours : follow each camera's hues as its white balance drifts
    executor : a :class:`concurrent.futures.Executor` (threads) to detect a frame-set's cameras on alongside the
        calling thread, which does one of them (None: one after the other). The results are the same: the
        detectors keep no state while detecting, and each camera's detection is put back in camera order.
    """

    def __init__(self, puppet: Puppet, cameras, detector, *, options: SolverOptions | None = None,
                 rig: Rig | None = None, lock_rig_after: int | None = 15, roi_margin_px: float | None = 40.0,
                 recover: bool = True, adapt_colours: bool = True, executor=None):
        self.puppet = puppet
        self._skeleton = skeleton(puppet)
        self.cameras = list(cameras)
        if not self.cameras or not all(isinstance(c, Intrinsics) for c in self.cameras):
            raise ValueError("cameras must be a non-empty list of Intrinsics")
        detectors = (detector,) * len(self.cameras) if isinstance(detector, MarkerDetector) else tuple(detector)
        if len(detectors) != len(self.cameras):
            raise ValueError(f"got {len(detectors)} detectors for {len(self.cameras)} cameras: give one for all "
                             "cameras or one per camera")
        for c, d in enumerate(detectors):
            if not isinstance(d, MarkerDetector):
                raise ValueError(f"detector {c} must be a MarkerDetector, got {type(d).__name__}")
            if tuple(d.marker_names) != tuple(puppet.marker_names):
                raise ValueError(f"detector {c}'s markers are not the puppet's")
        if rig is not None and rig.n_cameras != len(self.cameras):
            raise ValueError(f"the rig has {rig.n_cameras} cameras, the tracker {len(self.cameras)}")
        if lock_rig_after is not None and lock_rig_after < 1:
            raise ValueError(f"lock_rig_after must be positive or None, got {lock_rig_after}")
        if roi_margin_px is not None and not roi_margin_px > 0:
            raise ValueError(f"roi_margin_px must be positive or None, got {roi_margin_px}")
        self.detectors = detectors
        self.options = options or SolverOptions()
        self._solver = FrameSolver(puppet, self.cameras, self.options, recover=recover)
        self.rig = rig
        self._rig_given = rig is not None
        self.lock_rig_after = lock_rig_after
        self.roi_margin_px = roi_margin_px
        self.recover = bool(recover)
        self.adapt_colours = bool(adapt_colours)
        self.executor = executor
        self._adapters = [None] * len(self.cameras)
        self._previous = None
        self._previous_found = None  # (C,) markers each camera found last frame
        self._since_whole = np.zeros(len(self.cameras), dtype=int)  # frames since each camera was searched whole
        self._troubled = []  # per recent frame: whether it needed recovering
        self._free_solves = []  # good free-view results kept until the rig is estimated
        self._radius_samples = []  # marker radius in metres, from well-seen markers of good fits
        self._predicted = None  # (result, pixels, depth) of the last prediction
        self._marker_radius_m = None
        # each marker's physical radius relative to the puppet's median one: the tracker learns one size (how big
        # the markers really look) and expects each marker at its share of it (all 1.0 for a version 1 puppet)
        radii = self.puppet.marker_radii_m
        self._relative_radius = radii / float(np.median(radii))

    @property
    def rig_locked(self):
        return self.rig is not None

    @property
    def marker_radius_m(self):
        """The markers' radius learned from the fits so far (metres), or None before there is enough: of a marker
        of the puppet's median ``marker_radius_m`` (the others are expected in proportion to theirs)."""
        return self._marker_radius_m

    def set_detector(self, camera, detector: MarkerDetector):
        """Detect camera ``camera``'s markers with ``detector`` from the next frame on (a new colour profile)."""
        if not isinstance(detector, MarkerDetector) or tuple(detector.marker_names) != tuple(self.puppet.marker_names):
            raise ValueError("detector must be a MarkerDetector for the tracker's puppet")
        detectors = list(self.detectors)
        detectors[camera] = detector
        self.detectors = tuple(detectors)
        self._adapters[camera] = None

    def adopt(self, result: SolveResult):
        """Solve the next frame warm from ``result`` instead of the last fit: a pose the animator chose (a limb
        flipped, an alternative picked) that fits the same image. The images cannot tell it from the fit it
        replaces, so the warm starts carry the choice on while the pose moves.

        result : a SolveResult with a pose and a view for each of the tracker's cameras."""
        if not isinstance(result, SolveResult) or result.pose is None:
            raise ValueError(f"result must be a SolveResult with a pose, got {type(result).__name__}"
                             + ("" if not isinstance(result, SolveResult) else " without a pose"))
        if len(result.views) != len(self.cameras) or any(v is None for v in result.views):
            raise ValueError(f"result has {len(result.views)} view(s), not one for each of the tracker's "
                             f"{len(self.cameras)} camera(s)")
        if result.pose.R_local.shape[0] != len(self.puppet.joints):
            raise ValueError(f"result's pose has {result.pose.R_local.shape[0]} joints, puppet "
                             f"{self.puppet.name!r} has {len(self.puppet.joints)}")
        self._previous = result

    def reset(self):
        """Forget the previous pose: the next frame is solved cold."""
        self._previous = None
        self._previous_found = None
        self._troubled = []

    # --- detection ---------------------------------------------------------------------------------------------
    def _check_images(self, images):
        """The usable images (None for a camera that sits out) and notes saying why a camera sat out."""
        if len(images) != len(self.cameras):
            raise ValueError(f"got {len(images)} images for {len(self.cameras)} cameras")
        out, notes = [], []
        for c, (image, cam) in enumerate(zip(images, self.cameras)):
            if image is None:
                out.append(None)
                continue
            try:
                check_image(image)
            except ValueError as exc:
                notes.append(f"cam {c}: {exc}; it sat this frame out")
                out.append(None)
                continue
            if image.shape[:2] != (cam.height, cam.width):
                notes.append(f"cam {c}: image of {image.shape[1]}x{image.shape[0]}, its calibration is for "
                             f"{cam.width}x{cam.height}; it sat this frame out")
                out.append(None)
                continue
            out.append(image)
        return out, tuple(notes)

    def _detect(self, images, previous, cameras=None, *, whole=False, around=None):
        """Detections per camera (None for a camera without an image), around ``previous``'s predictions unless
        ``whole``; only ``cameras`` (default all). ``around`` (a result): search without predictions, as over a
        whole image, but only in the box around that result's figure grown by FIGURE_GROW of its size (a limb
        that went the wrong way, a marker the search around the predictions missed)."""
        cams = range(len(images)) if cameras is None else cameras
        predicted = depth = None
        if previous is not None and not whole:
            predicted, depth = self._predictions(previous)
        figure = self._predictions(around)[0] if around is not None else None
        jobs = {}
        for c in cams:
            if images[c] is None:
                jobs[c] = None
            elif figure is not None:
                jobs[c] = {"search_box": _grown_box(figure[c], self.roi_margin_px)}
            elif predicted is not None:
                jobs[c] = self._around(c, predicted, depth)
            else:
                jobs[c] = {}
        return self._detect_each(images, jobs)

    def _around(self, c, predicted, depth):
        """The detect options of camera ``c``'s search around ``predicted`` (C, M, 2) at ``depth`` (C, M)."""
        kw = {"predicted_px": predicted[c], "roi_margin_px": self.roi_margin_px}
        if self._marker_radius_m is not None:
            kw["expected_radius_px"] = (self.cameras[c].focal_px * self._marker_radius_m
                                        * self._relative_radius / depth[c])
        return kw

    def _detect_each(self, images, jobs):
        """{camera: Detection, or None where its options are None} for ``jobs`` {camera: detect options}; with
        an executor the cameras but the first are detected on it while this thread does the first (and any the
        executor has not started by then)."""
        todo = [c for c, kw in jobs.items() if kw is not None]
        futures = {}
        if self.executor is not None and len(todo) > 1:
            futures = {c: self.executor.submit(self.detectors[c].detect, images[c], **jobs[c]) for c in todo[1:]}
        out = {}
        for c, kw in jobs.items():
            if kw is None:
                out[c] = None
            elif c in futures and not futures[c].cancel():  # not started yet: this thread does it instead
                out[c] = futures[c].result()
            else:
                out[c] = self.detectors[c].detect(images[c], **kw)
        return out

    def _predictions(self, result):
        """predict_markers of ``result``, computed once however often it is asked for."""
        if self._predicted is None or self._predicted[0] is not result:
            self._predicted = (result,) + predict_markers(self.puppet, result, self.cameras)
        return self._predicted[1], self._predicted[2]

    def detect(self, images):
        """(C, M, 2) marker pixels in each camera's image (None for a camera without a frame), searched around
        the previous pose's predictions."""
        images, _ = self._check_images(images)
        return _points(self._detect(images, self._previous), len(self.cameras), len(self.puppet.marker_joints))

    # --- the step ----------------------------------------------------------------------------------------------
    def step(self, images, *, index=0, time_s=0.0) -> FrameFit:
        """Detect and solve one frame-set; never raises for a bad frame (the FrameFit says what went wrong).

        A camera without a usable image, or (with free views) with fewer than three markers found, sits this
        frame out: the others are solved and its view in the result is None. Markers the final fit does not
        explain (a wrong blob) are left out of the fit and of ``points_px``.
        """
        images, notes = self._check_images(images)
        C, M = len(self.cameras), len(self.puppet.marker_joints)
        previous = self._previous
        dets = self._detect(images, previous)
        thin, forced = [], False
        if previous is None or self.roi_margin_px is None:
            self._since_whole[:] = 0
        elif self.recover and sum(self._troubled[-JUMPY[1]:]) >= JUMPY[0]:
            thin, forced = [c for c in range(C) if images[c] is not None], True
            dets.update(self._detect(images, None, thin, whole=True))
            self._since_whole[:] = 0
        elif self.recover:
            thin = self._thin(dets)
            # markers missing for a while may have left the region searched (a figure turned, a pose jumped)
            again = [c for c, det in dets.items() if det is not None and c not in thin and not det.found.all()
                     and self._since_whole[c] >= REACQUIRE_EVERY]
            if thin or again:  # a big move: the search around the predictions missed what the whole image shows
                dets.update(self._detect(images, None, thin + again, whole=True))
            self._since_whole += 1
            self._since_whole[thin + again] = 0
        found = _points(dets, C, M)
        result, points = self._fit(found, previous)
        if result and previous is not None and self.recover and self.roi_margin_px is not None:
            result, points, dets, found = self._follow(images, dets, found, result, points, previous)
        recovered = False
        dropped = np.isfinite(found[..., 0]).sum() - np.isfinite(points[..., 0]).sum() >= DROPPED_DOUBT
        # a marker two cameras saw last frame that one of them lost now: a move the search around the
        # predictions missed in that camera, or a limb that went the wrong way where only one camera saw it
        lost = self._newly_lost(previous, result) if self.recover and previous is not None and not forced else []
        doubtful = thin or dropped or self._solver.doubtful(result, points)
        if self.recover and previous is not None and lost and not doubtful and self.roi_margin_px is not None:
            # search the whole image of a camera that lost a marker, and race only when that finds more than the
            # search around the predictions did (usually the marker went behind something)
            wider = self._detect(images, None, [c for c in lost if self._since_whole[c] > 0], whole=True,
                                 around=result)
            gained = [c for c, det in wider.items() if det is not None
                      and int(det.found.sum()) > int(dets[c].found.sum())]
            if gained:
                dets.update(wider)
                doubtful = True
        if self.recover and previous is not None and doubtful:
            if self.roi_margin_px is not None:
                rest = [c for c in range(C) if self._since_whole[c] > 0 and c not in lost]
                dets.update(self._detect(images, None, rest, whole=True))
                self._since_whole[rest] = 0
            every = _points(dets, C, M)
            cold, cold_points = self._fit(every, None)
            if better(cold, result):
                cold = self._nearest_twin(cold, previous)
                # the cold fit may win only for the markers the wider search added: fitted warm to those too, the
                # previous pose keeps a limb one camera sees on the side it was (the images cannot tell)
                warm, warm_points = self._fit(every, previous) if _differs(every, found) else (None, None)
                if warm is not None and not better(cold, warm):
                    result, points = warm, warm_points
                else:
                    result, points, recovered = cold, cold_points, True
        if previous is not None and self.recover:
            troubled = bool((thin and not forced) or dropped or recovered or not result)
            self._troubled = self._troubled[-JUMPY[1]:] + [troubled]
        if not result and self.rig is not None and not self._rig_given and self.recover:
            result, points = self._try_unlocking(points, result)
        if not result:
            self.reset()
            reason = "no marker found in any camera" if not np.isfinite(points).any() else result.message
            return FrameFit(index, time_s, points, result if result.pose is not None or np.isfinite(points).any()
                            else None, True, reason, self.rig_locked, recovered, notes, _coverage(dets, points))
        self._previous = result if all(v is not None for v in result.views) else None
        self._previous_found = np.isfinite(points[..., 0]).sum(axis=1)
        self._learn(result, dets, points)
        self._maybe_lock(result)
        return FrameFit(index, time_s, points, result, False, "", self.rig_locked, recovered, notes,
                        _coverage(dets, points))

    def _fit(self, points, previous, *, rig="tracker"):
        """(result, points used) of :meth:`FrameSolver.fit` with the tracker's rig (or ``rig``)."""
        return self._solver.fit(points, previous, self.rig if rig == "tracker" else rig)

    def _nearest_twin(self, result, previous):
        """Of a cold fit and its alternatives that fit as well (limbs only one camera saw, mirrored in depth),
        the one nearest the previous pose: the images cannot tell them apart, continuity can."""
        alternatives = [h for h in result.hypotheses if h and h.rms_px <= 1.1 * result.rms_px + 0.05]
        if not alternatives:
            return result
        skel = self._skeleton
        before = skel.marker_positions(previous.pose.R_local)
        best = min([result] + alternatives,
                   key=lambda h: float(np.linalg.norm(skel.marker_positions(h.pose.R_local) - before, axis=1).sum()))
        return best if best is result else replace(best, hypotheses=result.hypotheses)

    def _follow(self, images, dets, found, result, points, previous):
        """After a move bigger than the search gate (the whole figure shifted, a limb swung), search again around
        where the warm fit put the markers and fit again when that finds more. Returns (result, points, dets,
        found)."""
        before, _ = self._predictions(previous)
        after, depth = self._predictions(result)  # cached: the next frame's predictions if this fit stays
        moved = np.nanmax(np.hypot(*(after - before).transpose(2, 0, 1)), axis=1, initial=0.0)
        gate = min(d.gate_px for d in self.detectors)
        cams = [c for c in range(len(self.cameras)) if images[c] is not None and moved[c] > 0.5 * gate
                and dets[c] is not None and not dets[c].found.all()]
        if not cams:
            return result, points, dets, found
        again = self._detect_each(images, {c: self._around(c, after, depth) for c in cams})
        gained = {c: d for c, d in again.items() if int(d.found.sum()) > int(dets[c].found.sum())}
        if not gained:
            return result, points, dets, found
        new_dets = {**dets, **gained}
        new_found = _points(new_dets, len(self.cameras), len(self.puppet.marker_joints))
        refit, refit_points = self._fit(new_found, result)
        if refit and int(inliers(refit).sum()) > int(inliers(result).sum()):
            return refit, refit_points, new_dets, new_found
        return result, points, dets, found

    def _newly_lost(self, previous, result):
        """Cameras that no longer see a limb marker they saw last frame while another camera still does (its
        depth is now a guess between mirror twins)."""
        if result.pose is None or not result.ambiguous_markers:
            return []
        names = self.puppet.marker_names
        new = [names.index(n) for n in result.ambiguous_markers if n not in previous.ambiguous_markers]
        if not new:
            return []
        before = np.isfinite(previous.residuals_px[:, new])
        now = np.isfinite(result.residuals_px[:, new])
        return [c for c in range(len(self.cameras)) if np.any(before[c] & ~now[c])]

    def _thin(self, dets):
        """Cameras whose search around the predictions found far fewer markers than they had last frame."""
        if self._previous_found is None:
            return []
        out = []
        for c, det in dets.items():
            if det is None:
                continue
            had = int(self._previous_found[c])
            if had and int(det.found.sum()) <= had - THIN_LOSS:
                out.append(c)
        return out

    def _try_unlocking(self, points, result):
        """An estimated rig that no longer fits (the cameras were moved): solve with free views; if that works,
        drop the rig and learn it again. Returns (result, points)."""
        free, free_points = self._fit(points, None, rig=None)
        if not free:
            return result, points
        log.info("the estimated camera rig no longer fits (%s); solving with free views and estimating it again",
                 result.message)
        self.rig = None
        self._free_solves = []
        return free, free_points

    # --- what good frames teach ---------------------------------------------------------------------------------
    def _learn(self, result, dets, points):
        good = inliers(result)
        if not good.size:
            return
        _, depth = self._predictions(result)
        for c, det in dets.items():
            if det is None or det.radius_px is None:
                continue
            ok = good[c] & np.isfinite(points[c, :, 0])
            whole = ok & (det.coverage >= 0.9) & np.isfinite(depth[c])
            if whole.any():  # the physical radius, from markers seen whole: radius_px * depth / focal
                self._radius_samples.extend((det.radius_px[whole] * depth[c][whole] / self.cameras[c].focal_px)
                                            / self._relative_radius[whole])
            if self.adapt_colours and ok.any():
                adapter = self._adapters[c]
                if adapter is None:
                    adapter = self._adapters[c] = HueAdapter(self.detectors[c].profile)
                new = adapter.update(self.detectors[c].colour_index[ok], det.hue_deg[ok])
                if new is not None:
                    detectors = list(self.detectors)
                    d = self.detectors[c]
                    detectors[c] = MarkerDetector(new, d.marker_names, gate_px=d.gate_px, margin_px=d.margin_px)
                    self.detectors = tuple(detectors)
        if len(self._radius_samples) >= 20:
            del self._radius_samples[:-MAX_RADIUS_SAMPLES]
            self._marker_radius_m = float(np.median(self._radius_samples))

    def _maybe_lock(self, result):
        if self.rig is not None or self.lock_rig_after is None or len(self.cameras) < 2:
            return
        if result.ambiguous_markers or any(v is None for v in result.views):
            return
        self._free_solves.append(result)
        if len(self._free_solves) >= self.lock_rig_after:
            self.rig = rig_from_solves(self._free_solves)
            self._free_solves = []
            log.info("camera rig estimated from %d frames; solving with it locked from now on", self.lock_rig_after)


def _grown_box(points, margin):
    """(x0, y0, x1, y1): the box around ``points`` (M, 2) (NaN rows ignored) grown by FIGURE_GROW of its larger
    side and at least ``margin`` px; the whole plane when no point is known."""
    ok = np.isfinite(points[:, 0])
    if not ok.any():
        return -10**6, -10**6, 10**6, 10**6
    lo, hi = points[ok].min(axis=0), points[ok].max(axis=0)
    grow = max(FIGURE_GROW * float(np.max(hi - lo)), float(margin or 0.0))
    return (int(np.floor(lo[0] - grow)), int(np.floor(lo[1] - grow)), int(np.ceil(hi[0] + grow)) + 1,
            int(np.ceil(hi[1] + grow)) + 1)


def _differs(a, b):
    """Whether two (C, M, 2) point arrays differ (NaN equal to NaN)."""
    return not np.array_equal(a, b, equal_nan=True)


def _coverage(dets, points):
    """(C, M) the rim coverage of the detections behind ``points`` (C, M, 2), NaN where a point is NaN."""
    cov = np.full(points.shape[:2], np.nan)
    for c, det in dets.items():
        if det is not None:
            cov[c] = det.coverage
    cov[~np.isfinite(points[..., 0])] = np.nan
    return cov


def _points(dets, C, M):
    points = np.full((C, M, 2), np.nan)
    for c, det in dets.items():
        if det is not None:
            points[c] = det.points_px
    return points
