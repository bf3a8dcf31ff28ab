"""Render a motion through several cameras into a recorded-session folder plus a ground-truth file.

The videos and manifest are written by :class:`puppetcam.capture.recorder.SessionWriter`, exactly as
``puppetcam record`` writes them, so replay reads synthetic and recorded sessions the same way. Beside them,
``truth.json`` (``"format": "puppetcam.synth_truth"``) holds, per frame, the pose (DOF angles), the root
placement in the world, and per camera each marker's exact projection and visible fraction; and per camera
its placement in the world. Each camera's intrinsics go into a calibration YAML (in ``calib_dir`` when given)
that the session copies as ``camN.calib.yaml``.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..calibration.yaml_io import intrinsics_yaml
from ..capture.frames import Frame, SourceProperties
from ..capture.multi import FrameSet
from ..capture.recorder import SessionWriter
from ..capture.session import MANIFEST_NAME, dumps_manifest
from ..fields import FieldReader
from ..fileio import atomic_write_json, atomic_write_text, read_json
from ..model.camera import Intrinsics
from ..model.kinematics import angles_from_pose
from ..model.puppet import Puppet
from ..model.views import View
from .disturb import Degradation, clutter_background, degrade, random_degradation
from .motion import PuppetMotion
from .problems import look_at, pinhole
from .raster import Raster
from .render import render_figure

logger = logging.getLogger(__name__)

TRUTH_FORMAT = "puppetcam.synth_truth"
TRUTH_VERSION = 1
TRUTH_NAME = "truth.json"
MAX_TRUTH_BYTES = 256 * 2**20  # per frame and camera about 500 bytes: a 10-minute four-camera session is 40 MiB
FIXED_TIME = "2026-01-01T00:00:00Z"  # written into generated files so that regeneration is byte-stable


@dataclass(frozen=True)
class SynthCamera:
    """A camera of a synthetic rig: id, intrinsics and its view of the *world* (X_cam = R X_world + t)."""

    camera_id: str
    intrinsics: Intrinsics
    world_view: View


def ring_of_cameras(n, *, width=640, height=480, focal_px=600.0, distance_m=0.75, elevation_deg=15.0,
                    spread_deg=80.0, target=(0.0, 0.0, 0.0)):
    """``n`` cameras on an arc in front of the figure (+z), ``spread_deg`` apart in all, looking at ``target``."""
    if n < 1:
        raise ValueError(f"cameras must be at least 1, got {n}")
    az = np.linspace(-spread_deg / 2, spread_deg / 2, n) if n > 1 else np.zeros(1)
    el = math.radians(elevation_deg)
    cams = []
    for k, a in enumerate(np.radians(az)):
        pos = np.asarray(target) + distance_m * np.array([math.cos(el) * math.sin(a), math.sin(el),
                                                          math.cos(el) * math.cos(a)])
        cams.append(SynthCamera(f"cam{k}", pinhole(width, height, focal_px), look_at(pos, target)))
    return tuple(cams)


def view_of_root(camera: SynthCamera, R_world_from_root, t_world_from_root):
    """The camera's view of the figure's root frame for one frame."""
    R = camera.world_view.R_cam_from_root @ R_world_from_root
    t = camera.world_view.R_cam_from_root @ t_world_from_root + camera.world_view.t_cam_from_root
    return View(R, t)


def _nulls(a, digits=3):
    return [None if not np.all(np.isfinite(r)) else [round(float(v), digits) for v in np.atleast_1d(r)]
            for r in a]


def write_synth_session(folder, puppet: Puppet, motion: PuppetMotion, cameras, rng, *, calib_dir=None,
                        clutter=True, distractors=True, disturbance=0.3, noise_scale=0.5, texture=True, codec="mjpg",
                        overwrite=False,
                        session_name=None):
    """Render ``motion`` through ``cameras`` (SynthCamera) into the session ``folder``; returns its path.

    disturbance : strength of the random camera effects (:func:`.disturb.random_degradation`), drawn once per
        camera (gain, white balance, blur) with fresh noise every frame; the video codec is the compression.
    calib_dir : where to write each camera's intrinsics YAML (``<session_name>_<id>.yaml``); default the
        session folder itself.
    """
    if not cameras:
        raise ValueError("cameras must not be empty")
    rasters, backgrounds, looks = {}, {}, {}
    hues = [float(h) for h in _marker_hues(puppet)] if distractors else []
    for cam in cameras:
        w, h = cam.intrinsics.width, cam.intrinsics.height
        rasters[cam.camera_id] = Raster(cam.intrinsics.K, w, h)
        pick = list(rng.choice(hues, size=min(3, len(hues)), replace=False)) if hues else []
        backgrounds[cam.camera_id] = clutter_background(w, h, rng, clutter=clutter, distractor_hues_deg=pick,
                                                        texture=texture)
        d = random_degradation(rng, strength=disturbance)
        looks[cam.camera_id] = Degradation(d.gain, d.white_balance_rgb, d.blur_sigma_px, d.noise_sigma * noise_scale, None)

    def rendered():
        for f in range(motion.frames):
            images, truths = [], []
            for cam in cameras:
                view = view_of_root(cam, motion.R_world_from_root[f], motion.t_world_from_root[f])
                ras = rasters[cam.camera_id]
                truths.append(render_figure(ras, puppet, motion.poses[f], view, cam.intrinsics, hand=motion.hands[f],
                                            background_rgb=backgrounds[cam.camera_id]))
                images.append(degrade(ras.colour, rng, looks[cam.camera_id]))
            yield images, truths, motion.poses[f], motion.R_world_from_root[f], motion.t_world_from_root[f]

    return write_rendered_session(folder, puppet, cameras, rendered(), fps=motion.fps, frames=motion.frames,
                                  label=motion.label, calib_dir=calib_dir, codec=codec, overwrite=overwrite,
                                  session_name=session_name)


def write_rendered_session(folder, puppet: Puppet, cameras, rendered, *, fps, frames, label, calib_dir=None,
                           codec="mjpg", overwrite=False, session_name=None):
    """Write frames already rendered into the session ``folder`` with its ``truth.json``; returns its path.

    rendered : ``frames`` items (images (C,) BGR, truths (C,) FrameTruth, pose, R_world_from_root (3, 3),
        t_world_from_root (3,)); cameras : the SynthCameras that took them; label : where the motion came from.
    """
    folder = Path(folder)
    name = session_name or folder.name
    calibs, props = {}, {}
    texts = {cam.camera_id: intrinsics_yaml(cam.intrinsics, camera_name=f"synthetic {cam.camera_id}",
                                            calibration_time=FIXED_TIME) for cam in cameras}
    if calib_dir is not None:
        calib_dir = Path(calib_dir)
        calib_dir.mkdir(parents=True, exist_ok=True)
        for cam in cameras:
            calibs[cam.camera_id] = calib_dir / f"{name}_{cam.camera_id}.yaml"
            atomic_write_text(calibs[cam.camera_id], texts[cam.camera_id])
    for cam in cameras:
        w, h = cam.intrinsics.width, cam.intrinsics.height
        props[cam.camera_id] = SourceProperties("synthetic", f"synth:{cam.camera_id}", w, h, fps, frames)
    n_m = len(puppet.marker_joints)
    proj = {c.camera_id: np.full((frames, n_m, 2), np.nan) for c in cameras}
    vis = {c.camera_id: np.zeros((frames, n_m)) for c in cameras}
    poses, Rs, ts = [], [], []
    writer = SessionWriter(folder, props, fps=fps, codec=codec, calibrations=calibs, overwrite=overwrite)
    with writer:
        for f, (images, truths, pose, R_w, t_w) in enumerate(rendered):
            out = []
            for cam, image, truth in zip(cameras, images, truths):
                proj[cam.camera_id][f] = truth.projections_px
                vis[cam.camera_id][f] = truth.visible_fraction
                out.append(Frame(image, f, f / fps, cam.camera_id))
            poses.append(pose)
            Rs.append(R_w)
            ts.append(t_w)
            writer.write(FrameSet(f, tuple(c.camera_id for c in cameras), tuple(out), 0.0, ()))
    if calib_dir is None:  # no calibration folder: the session keeps the only copy
        for cam in cameras:
            calibs[cam.camera_id] = folder / f"{cam.camera_id}.calib.yaml"
            atomic_write_text(calibs[cam.camera_id], texts[cam.camera_id])
    _fix_manifest(folder, {cid: p.name if calib_dir is None else f"{cid}.calib.yaml" for cid, p in calibs.items()})
    doc = {
        "format": TRUTH_FORMAT, "version": TRUTH_VERSION, "puppet": puppet.name, "motion": label,
        "fps": fps, "frames": frames, "markers": list(puppet.marker_names),
        "angles_rad": [[round(float(v), 6) for v in angles_from_pose(puppet, p)] for p in poses],
        "R_world_from_root": np.round(np.array(Rs), 6).tolist(),
        "t_world_from_root": np.round(np.array(ts), 6).tolist(),
        "cameras": [{"id": c.camera_id, "calibration": f"{c.camera_id}.calib.yaml",
                     "R_cam_from_world": np.round(c.world_view.R_cam_from_root, 9).tolist(),
                     "t_cam_from_world": np.round(c.world_view.t_cam_from_root, 9).tolist(),
                     "projections_px": [_nulls(fr) for fr in proj[c.camera_id]],
                     "visible_fraction": np.round(vis[c.camera_id], 3).tolist()} for c in cameras],
    }
    if label == "bvh":
        from .retarget import CMU_CREDIT
        doc["credit"] = CMU_CREDIT
    elif label.startswith("deepmimic:") or label in ("real", "mix"):
        from .deepmimic import DEEPMIMIC_CREDIT
        doc["credit"] = DEEPMIMIC_CREDIT
    atomic_write_json(folder / TRUTH_NAME, doc)
    logger.info("wrote synthetic session %s: %d frames x %d cameras", folder, frames, len(cameras))
    return folder


def _marker_hues(puppet):
    from ..markers.profile import hue_of_hex

    return sorted({hue_of_hex(puppet.joints[i].colour_hex) for i in puppet.marker_joints})


def _fix_manifest(folder, calibrations):
    """Stamp the manifest with a fixed creation time and name each camera's calibration copy."""
    path = folder / MANIFEST_NAME
    doc = json.loads(path.read_text(encoding="utf-8"))
    doc["created_utc"] = FIXED_TIME
    for cam in doc["cameras"]:
        cam["calibration"] = calibrations.get(cam["id"], cam.get("calibration"))
    atomic_write_text(path, dumps_manifest(doc))


def load_truth(path):
    """Read ``truth.json``: returns the document with ``angles_rad`` (F, n), ``R_world_from_root`` (F, 3, 3) and
    ``t_world_from_root`` (F, 3) as arrays, and per camera ``R_cam_from_world`` (3, 3), ``t_cam_from_world`` (3,),
    ``projections_px`` (F, M, 2) and ``visible_fraction`` (F, M) as arrays (NaN for null). Every field is checked;
    FileFormatError names the file and the field."""
    path = Path(path)
    r = FieldReader(path)
    doc = read_json(path, what="truth file", max_bytes=MAX_TRUTH_BYTES)
    r.header(doc, TRUTH_FORMAT, TRUTH_VERSION)
    for key in ("puppet", "motion"):
        r.string(doc, key, max_len=200)
    r.number(doc, "fps", positive=True, hi=1000)
    frames = r.integer(doc, "frames", lo=0, hi=10**7)
    markers = r.list(doc, "markers", min_len=1, max_len=256)
    for m in range(len(markers)):
        r.string(markers, m, "markers", nonempty=True)
    out = dict(doc)
    angles = r.array(doc, "angles_rad", shape=(frames, None), lo=-4 * math.pi, hi=4 * math.pi)
    out["angles_rad"] = angles
    out["R_world_from_root"] = r.array(doc, "R_world_from_root", shape=(frames, 3, 3), lo=-1.01, hi=1.01)
    out["t_world_from_root"] = r.array(doc, "t_world_from_root", shape=(frames, 3), lo=-1e4, hi=1e4)
    cams = []
    for c, cam in enumerate(r.list(doc, "cameras", min_len=1, max_len=64)):
        where = f"cameras[{c}]"
        cam = dict(r.object(cam, None, where))
        r.string(cam, "id", where, nonempty=True, max_len=200)
        r.string(cam, "calibration", where, default="")
        cam["R_cam_from_world"] = r.rotation(cam, "R_cam_from_world", where)
        cam["t_cam_from_world"] = r.array(cam, "t_cam_from_world", where, shape=(3,), lo=-1e4, hi=1e4)
        cam["projections_px"] = r.array(cam, "projections_px", where, shape=(frames, len(markers), 2),
                                        nullable=True, lo=-1e6, hi=1e6)
        cam["visible_fraction"] = r.array(cam, "visible_fraction", where, shape=(frames, len(markers)), lo=0, hi=1)
        cams.append(cam)
    out["cameras"] = cams
    return out
