"""Self-calibration images drawn by Blender's Cycles (:mod:`puppetcam.synth.blender_session`), the renderer the
detector was not developed beside: Blender's camera is ours (focal length, an off-centre principal point, OpenCV's
pixel centres), and the detector finds the markers in its pictures where they project."""

import dataclasses

import numpy as np

from blender_helpers import BPY_PYTHON, needs_bpy
from puppetcam.model import default_puppet
from puppetcam.synth.blender_session import blender_rendered_session
from puppetcam.synth.render import Look, figure_primitives
from puppetcam.synth.selfcal import camera_views, selfcal_session


def _projections(session):
    """Per frame-set (S, C, M, 2): where each marker's centre projects in each camera."""
    out = [np.empty(p.shape) for p in session.points]
    for f, s, c, pose, view in camera_views(session):
        spheres, _ = figure_primitives(session.truth, pose, Look())
        centres = np.array([centre for centre, _, _, pid in spheres if pid >= 0])
        out[f][s, c] = session.cameras[c].project(centres @ view.R_cam_from_root.T + view.t_cam_from_root)
    return out


@needs_bpy
def test_cycles_images_show_the_markers_where_our_camera_projects_them():
    s = selfcal_session(default_puppet(), np.random.default_rng(7), frame_sets=2, cameras=2, noise_px=0.0)
    # camera 1's principal point off the centre: a wrong sign or unit of Blender's shift moves every marker
    K = s.cameras[1].K.copy()
    K[0, 2] += 25.0
    K[1, 2] -= 15.0
    s = dataclasses.replace(s, cameras=(s.cameras[0], dataclasses.replace(s.cameras[1], K=K)))
    drawn = blender_rendered_session(s, np.random.default_rng(1), python=BPY_PYTHON)
    found = np.stack(drawn.points)
    truth = np.stack(_projections(s))
    seen = np.isfinite(found[..., 0])
    assert seen.mean() > 0.85, seen.mean()  # a few markers the figure hides from a camera
    d = (found - truth)[seen]
    err = np.linalg.norm(d, axis=1)
    # half a pixel off in both axes (Blender's pixel corners for OpenCV's centres) gave a median of 0.88 px
    # (partly covered markers, their centres leaning to the side seen, make the tail: 2 px at the 90th percentile)
    assert np.median(err) < 0.6 and np.percentile(err, 75) < 1.0, (np.median(err), np.percentile(err, 75))
    assert np.all(np.abs(d.mean(axis=0)) < 0.25), d.mean(axis=0)
    for c in range(2):  # each camera on its own, the off-centre one too
        assert np.median(np.linalg.norm((found - truth)[:, :, c][seen[:, :, c]], axis=1)) < 0.6
    cov = np.stack(drawn.coverage)[seen]
    assert np.all((cov > 0) & (cov <= 1))
