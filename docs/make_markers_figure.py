"""Draw docs/images/markers_detect.png: a frame of the sample session ``sample_videos/keyframes`` (rendered by
``puppetcam synth``), the detector's points on it (white crosses; red circles: truth where the detector reported
nothing), and the label image of the one-pass classification beside it.

Run from the checkout after ``puppetcam synth --samples``: .venv/bin/python docs/make_markers_figure.py
"""

from pathlib import Path

import cv2
import numpy as np

from puppetcam.capture.session import open_session
from puppetcam.markers import MarkerDetector, default_profile
from puppetcam.data import sample_session
from puppetcam.model import default_puppet
from puppetcam.synth.session import load_truth

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "images" / "markers_detect.png"
SESSION = sample_session("keyframes")
SET, CAMERA = 20, 0  # a move: the hand is in the picture


def main():
    puppet = default_puppet()
    profile = default_profile(puppet)
    truth = load_truth(SESSION / "truth.json")
    multi = open_session(SESSION)
    multi.open()
    try:
        for _ in range(SET + 1):
            frameset = multi.read()
        frame = frameset.frames[CAMERA]
    finally:
        multi.close()
    det = MarkerDetector(profile, puppet.marker_names).detect(frame.image)
    gt = truth["cameras"][CAMERA]["projections_px"][SET]
    zoom = 2
    x0, y0, x1, y1 = 170, 60, 470, 420  # around the figure
    img = cv2.resize(frame.image[y0:y1, x0:x1], None, fx=zoom, fy=zoom, interpolation=cv2.INTER_CUBIC)
    for m, name in enumerate(puppet.marker_names):
        p = det.points_px[m]
        if np.isfinite(p).all():
            c = (int(round((p[0] - x0) * zoom)), int(round((p[1] - y0) * zoom)))
            cv2.drawMarker(img, c, (255, 255, 255), cv2.MARKER_CROSS, 14, 1, cv2.LINE_AA)
            cv2.putText(img, name, (c[0] + 9, c[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
        elif np.isfinite(gt[m]).all():
            c = (int(round((gt[m, 0] - x0) * zoom)), int(round((gt[m, 1] - y0) * zoom)))
            cv2.circle(img, c, 12, (0, 0, 255), 1, cv2.LINE_AA)
    # the label image, each colour drawn in its marker's colour
    palette = np.zeros((256, 3), np.uint8)
    for k, c in enumerate(profile.colours):
        hexc = puppet.joints[puppet.index(c.joints[0])].colour_hex
        palette[k + 1] = (int(hexc[5:7], 16), int(hexc[3:5], 16), int(hexc[1:3], 16))
    labels = palette[det.label_mask[y0:y1, x0:x1]]
    labels = cv2.resize(labels, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST)
    for panel, text in ((img, "frame + detections"), (labels, "label image (one pass)")):
        cv2.putText(panel, text, (10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(OUT), np.hstack([img, np.full((img.shape[0], 6, 3), 255, np.uint8), labels]))
    print(f"wrote {OUT}: {int(det.found.sum())} of {len(puppet.marker_names)} markers found")


if __name__ == "__main__":
    main()
