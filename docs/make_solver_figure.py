"""Draw docs/images/solver_fit.png: a seeded two-camera solve, measured markers and the fitted wireframe.

Run from the checkout: .venv/bin/python docs/make_solver_figure.py
"""

from pathlib import Path

import cv2
import numpy as np

from puppetcam.export.overlay import draw_fit
from puppetcam.model import Intrinsics, default_puppet
from puppetcam.solve import solve
from puppetcam.synth.problems import make_problem

OUT = Path(__file__).resolve().parent / "images" / "solver_fit.png"


def main():
    puppet = default_puppet()
    pr = make_problem(puppet, np.random.default_rng(4), n_cameras=2, noise_px=0.5)
    result = solve(puppet, pr.points_px, pr.cameras)
    panels = []
    zoom = 2.0  # draw at twice the camera's resolution, then crop around the figure
    for c, cam in enumerate(pr.cameras):
        big = Intrinsics(np.diag([zoom, zoom, 1.0]) @ cam.K, cam.dist, int(cam.width * zoom), int(cam.height * zoom))
        canvas = np.full((big.height, big.width, 3), 48, np.uint8)
        label = f"camera {c}: RMS {np.sqrt(np.nanmean(result.residuals_px[c] ** 2)):.2f} px"
        pts = pr.points_px[c] * zoom
        img = draw_fit(canvas, puppet, big, result.views[c], result.pose, measured_px=pts,
                       residuals_px=result.residuals_px[c])
        lo, hi = np.nanmin(pts, axis=0), np.nanmax(pts, axis=0)
        half = int(max(hi - lo) / 2) + 60
        cx, cy = ((lo + hi) / 2).astype(int)
        padded = cv2.copyMakeBorder(img, half, half, half, half, cv2.BORDER_CONSTANT, value=(48, 48, 48))
        panel = np.ascontiguousarray(padded[cy:cy + 2 * half, cx:cx + 2 * half])
        panel = cv2.resize(panel, (460, 460), interpolation=cv2.INTER_AREA)
        cv2.putText(panel, label, (10, 26), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 1, cv2.LINE_AA)
        panels.append(panel)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(OUT), np.hstack(panels))
    print(f"wrote {OUT} ({result.message}, {result.iterations} iterations)")


if __name__ == "__main__":
    main()
