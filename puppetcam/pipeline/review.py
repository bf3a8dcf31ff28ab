"""Is this fit good enough to key? A verdict with the reasons, so a bad key is never captured silently.

The app asks before keying a doubtful fit (WARN) and refuses a bad one (BAD); whoever keys a doubtful fit
without asking (the app's auto keys, offline replay) keeps the verdict's text as the key's review note
(:func:`review_note`), so the timeline flags the same keys however they were made."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GOOD, WARN, BAD = "good", "warn", "bad"


@dataclass(frozen=True)
class FitVerdict:
    """level : "good", "warn" (capture only after asking) or "bad" (refused); problems : one line each."""

    level: str
    problems: tuple

    @property
    def text(self):
        return "fit looks good" if not self.problems else "\n".join(self.problems)


def assess(fit, puppet, *, max_rms_px=2.0, max_joint_std=0.03, max_joint_std_deg=10.0):
    """The verdict on a :class:`puppetcam.pipeline.FrameFit` (None: no frame yet).

    A joint is uncertain when its position (relative to the pelvis) is known to no better than ``max_joint_std``
    of the figure's height (9 mm on the 30 cm mannequin); results without positions fall back to angles over
    ``max_joint_std_deg`` (which also flag a straight limb's twist, that no image can fix)."""
    if fit is None:
        return FitVerdict(BAD, ("no frame yet",))
    r = fit.result
    if fit.failed or r is None or r.pose is None:
        return FitVerdict(BAD, (f"no fit: {fit.reason or (r.message if r is not None else 'no result')}",))
    problems = []
    if not math.isfinite(r.rms_px) or r.rms_px > max_rms_px:
        problems.append(f"poor fit: RMS {r.rms_px:.2f} px (over {max_rms_px:g} px)")
    names = puppet.marker_names
    for c in range(fit.points_px.shape[0]):
        if r.views[c] is None:
            problems.append(f"camera {c} sat this frame out")
            continue
        missing = [names[m] for m in range(len(names)) if not np.isfinite(fit.points_px[c, m]).all()]
        if missing:
            problems.append(f"camera {c}: markers missing: {', '.join(missing)}")
    if r.ambiguous_markers:
        amb = ", ".join(names[m] if isinstance(m, (int, np.integer)) else str(m) for m in r.ambiguous_markers)
        problems.append(f"depth ambiguous (one camera only saw): {amb}")
    if r.joint_std_mm is not None:
        std, limit, unit = np.asarray(r.joint_std_mm, dtype=float), 1000.0 * max_joint_std * puppet.height_m, "mm"
    else:
        std, limit, unit = np.asarray(r.joint_std_deg, dtype=float), max_joint_std_deg, "deg"
    if std.size and np.isfinite(std).any() and np.nanmax(std) > limit:
        j = int(np.nanargmax(std))
        problems.append(f"uncertain joint: {puppet.joints[j].name} +/- {std[j]:.1f} {unit} (over {limit:.0f} {unit})")
    if len(r.hypotheses) > 1:
        problems.append(f"one camera: {len(r.hypotheses)} mirror poses fit; pick one in the status panel")
    return FitVerdict(WARN if problems else GOOD, tuple(problems))


def review_note(verdict):
    """The review note a key made from a fit with ``verdict`` carries: the problems of a doubtful (WARN) fit, else
    "" (a good fit needs no look; a bad one is never keyed)."""
    return verdict.text if verdict is not None and verdict.level == WARN else ""


def reviewer(puppet, **limits):
    """A function FrameFit -> review note (see :func:`assess` for ``limits``), for the key selectors
    (:func:`puppetcam.pipeline.keys.key_selector`'s ``review``)."""
    return lambda fit: review_note(assess(fit, puppet, **limits))
