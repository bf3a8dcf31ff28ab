"""What a self-calibration is asked for (:class:`SelfcalOptions`), the scale's checks, and its one error."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.puppet import MAX_HEIGHT_M, MIN_HEIGHT_M, Puppet

MAX_RATIO = 5.0  # a given length more than 5x off the template's is a unit slip, not a puppet
# A marker sits on its limb's surface, about a limb's radius (3 % of the height on an artist's mannequin) from its
# joint's axis: a weak prior (this share of the height, per axis) holds the template's offsets where the poses do
# not fix them (an elbow marker's place along a forearm that seldom bends trades against the upper arm's length,
# and the detector's bias would pick the trade). Well-fixed offsets are left where the images put them.
MARKER_PRIOR_FRACTION = 0.05


class SelfcalError(ValueError):
    """The frame-sets or options cannot give a measurement; the message names what is missing."""


@dataclass(frozen=True)
class SelfcalOptions:
    """symmetric : left and right bones share their lengths; principal_point, k1 : estimate them too;
    height_m : the measured figure's height (scale); bone : (joint name, length in metres) instead; neither: the
    template's height. huber_px : robust loss threshold; max_iterations : of the bundle adjustment;
    marker_prior : the standard deviation, as a share of the height, of a weak prior holding each marker offset near
    the template's (None: no prior)."""

    symmetric: bool = False
    principal_point: bool = False
    k1: bool = False
    height_m: float | None = None
    bone: tuple | None = None
    huber_px: float | None = 3.0
    max_iterations: int = 100
    marker_prior: float | None = MARKER_PRIOR_FRACTION

    def __post_init__(self):
        if self.height_m is not None and self.bone is not None:
            raise SelfcalError("give the scale once: a height or one bone's length, not both")
        if self.height_m is not None and not (MIN_HEIGHT_M <= self.height_m <= MAX_HEIGHT_M):
            raise SelfcalError(f"the height must be between {MIN_HEIGHT_M * 100:g} cm and {MAX_HEIGHT_M:g} m, "
                               f"got {self.height_m * 100:g} cm")
        if self.marker_prior is not None and not (isinstance(self.marker_prior, (int, float))
                                                  and 0 < self.marker_prior < 1):
            raise SelfcalError(f"marker_prior must be a share of the height in (0, 1) or None, got "
                               f"{self.marker_prior!r}")
        if self.bone is not None:
            if not (isinstance(self.bone, tuple) and len(self.bone) == 2):
                raise SelfcalError(f"bone must be (joint name, length in metres), got {self.bone!r}")
            name, length = self.bone
            if not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0):
                raise SelfcalError(f"the length given for bone {name!r} must be a positive number, got {length!r}")


def check_scale(template: Puppet, options: SelfcalOptions):
    """SelfcalError when the scale option names a bone the template lacks or a length far from the template's."""
    if options.bone is not None:
        name, length = options.bone
        if name not in template.joint_names:
            raise SelfcalError(f"--bone {name}: puppet {template.name!r} has no joint {name!r}; its bones end "
                               f"at {', '.join(template.joint_names[1:])}")
        i = template.index(name)
        L0 = float(np.linalg.norm(template.joints[i].offset_m))
        if i == 0 or L0 == 0:
            raise SelfcalError(f"--bone {name}: {name!r} is the root, it has no bone; name the joint at a "
                               "bone's lower end, e.g. l_elbow for the upper arm")
        if not (1 / MAX_RATIO <= length / L0 <= MAX_RATIO):
            raise SelfcalError(f"--bone {name}={length * 100:g} cm is {length / L0:.3g} times the template's "
                               f"{L0 * 100:.3g} cm: not a plausible length (a unit slip?)")
    if options.height_m is not None:
        ratio = options.height_m / template.height_m
        if not (1 / MAX_RATIO <= ratio <= MAX_RATIO):
            raise SelfcalError(f"the height {options.height_m * 100:g} cm is {ratio:.3g} times the "
                               f"template's {template.height_m * 100:g} cm: not a plausible height (a unit slip?)")
