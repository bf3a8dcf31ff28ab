"""Self-calibration sessions drawn by Blender's path tracer (Cycles) instead of our own rasteriser.

Figures measured on images from the renderer the code was developed beside overstate: the detector's constants
may fit its shading. :func:`blender_rendered_session` draws the same figure (the primitives of
:func:`puppetcam.synth.render.figure_primitives`: the true puppet with its off-centre markers) in Blender, in a
subprocess with ``bpy`` (:mod:`puppetcam.synth.blender_render`), passes each picture through the same webcam
model (:func:`puppetcam.synth.disturb.degrade`) and detects it with the puppet's own colours. Only the renderer
differs from :func:`puppetcam.synth.selfcal.rendered_session`: Blender's light transport, shading and highlights.
"""

from __future__ import annotations

import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

HINT = ("python3 -m venv .venv-blender && .venv-blender/bin/pip install -e '.[blender]' in the checkout, or set "
        "PUPPETCAM_BPY_PYTHON to a Python that has bpy")
TIMEOUT_S_PER_IMAGE = 120.0  # a 640x480 image at 16 samples takes 1-2 s on this 2-core machine
BACKGROUND_SRGB = (0.55, 0.57, 0.60)
SAMPLES = 16
MARKER_ROUGHNESS, WOOD_ROUGHNESS = 0.35, 0.6  # glossy painted beads, matt wood


def scene_images(session, folder, *, look=None) -> tuple[list, list]:
    """(images, index): the SCENE.json image entries of every picture of ``session`` (a
    :class:`~puppetcam.synth.selfcal.SelfcalSession`, in :func:`~puppetcam.synth.selfcal.camera_views` order),
    PNGs in ``folder``, and per image its (frame-set, shot, camera)."""
    from .render import Look, figure_primitives
    from .selfcal import camera_views

    look = look or Look()
    images, index, last = [], [], None
    for f, s, c, pose, view in camera_views(session):
        if f != last:  # one frame-set's figure, seen by each of its shots and cameras
            spheres, capsules = figure_primitives(session.truth, pose, look)
            last = f
        R, t, cam = view.R_cam_from_root, view.t_cam_from_root, session.cameras[c]
        images.append({
            "path": str(Path(folder) / f"f{f:03d}_s{s}_c{c}.png"), "width": int(cam.width),
            "height": int(cam.height), "f_px": float(cam.K[0, 0]), "cx": float(cam.K[0, 2]), "cy": float(cam.K[1, 2]),
            "spheres": [[(R @ centre + t).tolist(), float(radius), [float(v) for v in rgb],
                         MARKER_ROUGHNESS if pid >= 0 else WOOD_ROUGHNESS] for centre, radius, rgb, pid in spheres],
            "capsules": [[(R @ a + t).tolist(), (R @ b + t).tolist(), float(radius), [float(v) for v in rgb],
                          WOOD_ROUGHNESS] for a, b, radius, rgb, _ in capsules]})
        index.append((f, s, c))
    return images, index


def render(images, *, python=None, samples=SAMPLES):
    """Draw ``images`` (SCENE.json entries) with Cycles in a ``bpy`` subprocess; returns their paths. python :
    the interpreter with bpy (default :func:`puppetcam.stream.addon.bpy_python`). Raises RuntimeError naming
    what to install when there is none, or what Blender said when it failed."""
    from ..stream.addon import bpy_python

    python = python or bpy_python()
    if python is None:
        raise RuntimeError(f"drawing with Blender needs a Python with bpy (Blender as a module): {HINT}")
    with tempfile.TemporaryDirectory(prefix="puppetcam-blender-") as tmp:
        scene = Path(tmp) / "scene.json"
        scene.write_text(json.dumps({"images": list(images), "background": list(BACKGROUND_SRGB),
                                     "samples": int(samples)}))
        try:
            run = subprocess.run([python, str(Path(__file__).with_name("blender_render.py")), str(scene)],
                                 capture_output=True, text=True, timeout=TIMEOUT_S_PER_IMAGE * max(len(images), 1))
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"Blender ({python}) did not draw {len(images)} images within "
                               f"{TIMEOUT_S_PER_IMAGE * len(images):.0f} s") from None
    missing = [im["path"] for im in images if not Path(im["path"]).is_file()]
    if run.returncode != 0 or missing:
        raise RuntimeError(f"Blender ({python}) failed drawing the images (exit {run.returncode}; "
                           f"{len(missing)} not written). It said:\n{(run.stdout + run.stderr)[-2000:]}")
    return [im["path"] for im in images]


def blender_rendered_session(session, rng: np.random.Generator, *, look=None, python=None, samples=SAMPLES):
    """``session`` with its points found in Cycles renders, as :func:`~puppetcam.synth.selfcal.rendered_session`
    finds them in our rasteriser's (:func:`~puppetcam.synth.selfcal.detected_session`: the webcam model, the
    puppet's own colours; a marker hidden or missed is NaN, the rim coverage comes with the points). Slow: 1-2 s
    an image."""
    import cv2

    from .selfcal import detected_session

    with tempfile.TemporaryDirectory(prefix="puppetcam-cycles-") as folder:
        images, index = scene_images(session, folder, look=look)
        paths = render(images, python=python, samples=samples)
        pictures = ((key, cv2.imread(path, cv2.IMREAD_COLOR)[:, :, ::-1].astype(np.float64) / 255.0)
                    for key, path in zip(index, paths))
        return detected_session(session, rng, pictures)
