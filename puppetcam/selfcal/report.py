"""Estimates with their uncertainties, and advice for the ones the poses did not fix.

A parameter counts as not fixed when its standard deviation exceeds half the accuracy the measurement aims at:
a bone length 0.25 % of the height, a marker offset 0.2 % of the height (0.6 mm on a 30 cm puppet), a focal length
0.5 %, the rig's rotation 0.1 degree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BONE_STD_LIMIT = 0.0025  # of the height
MARKER_STD_LIMIT = 0.002  # of the height
FOCAL_STD_LIMIT = 0.005  # of the focal length
RIG_STD_LIMIT_DEG = 0.1


@dataclass(frozen=True)
class Estimate:
    """One measured value: name, value, std (standard deviation), unit; constrained; advice (a pose to add)."""

    name: str
    value: float
    std: float
    unit: str
    constrained: bool = True
    advice: str = ""

    def line(self):
        flag = "" if self.constrained else "  (not fixed)"
        return f"{self.name:<34} {self.value:10.4g} {self.unit:<3} +- {self.std:.2g}{flag}"


def readable(name):
    """'l_elbow' -> 'left elbow'."""
    for prefix, side in (("l_", "left "), ("r_", "right "), ("left_", "left "), ("right_", "right ")):
        if name.startswith(prefix):
            return side + name[len(prefix):].replace("_", " ")
    return name.replace("_", " ")


def _move(joint, puppet):
    if joint.dof == "hinge":
        return f"bend the {readable(joint.name)}"
    if joint.dof == "ball":
        return f"move the {readable(joint.name)} in several directions (raise, swing forward and sideways, twist)"
    if joint.parent >= 0 and puppet.joints[joint.parent].dof != "fixed":
        return _move(puppet.joints[joint.parent], puppet)
    return "turn the puppet to show its side and its back"


def bone_advice(puppet, i):
    j = puppet.joints[i]
    if j.dof != "fixed":
        return _move(j, puppet) + " (the joint's centre shows only when it turns)"
    return _move(j, puppet)


def marker_advice(puppet, i):
    j = puppet.joints[i]
    if j.dof == "fixed" and (j.parent < 0 or puppet.joints[j.parent].dof == "fixed"):
        return "turn the puppet to show its side (a marker's depth shows only from the side)"
    return _move(j if j.dof != "fixed" else puppet.joints[j.parent], puppet) + \
        " and turn the puppet to show its side"


def describe_unconstrained(layout, bone_length, bone_std, marker_offset, marker_std, focal, focal_std, rig_std,
                           height):
    """(estimates, unconstrained): tuples of Estimate, lengths in cm and mm for readability."""
    puppet = layout.puppet
    est, bad = [], []

    def add(e):
        est.append(e)
        if not e.constrained:
            bad.append(e)

    for b, joints in enumerate(layout.bone_joints):
        i = joints[0]
        ok = bone_std[i] <= BONE_STD_LIMIT * height
        add(Estimate(f"bone {'/'.join(puppet.joints[k].name for k in joints)}", bone_length[i] * 100,
                     bone_std[i] * 100, "cm", bool(ok), "" if ok else bone_advice(puppet, i)))
    for i in layout.marker_joint:
        worst = float(np.max(marker_std[i]))
        ok = worst <= MARKER_STD_LIMIT * height
        add(Estimate(f"marker {puppet.joints[i].name} offset", float(np.linalg.norm(marker_offset[i])) * 1000,
                     worst * 1000, "mm", bool(ok), "" if ok else marker_advice(puppet, i)))
    for c, (f, s) in enumerate(zip(focal, focal_std)):
        ok = s <= FOCAL_STD_LIMIT * f
        add(Estimate(f"camera {c} focal length", float(f), float(s), "px", bool(ok),
                     "" if ok else "hold poses nearer to and farther from the camera and near the picture's edges"))
    for c in range(1, len(rig_std)):
        ok = rig_std[c] <= RIG_STD_LIMIT_DEG
        add(Estimate(f"camera {c} rotation in the rig", 0.0, float(rig_std[c]), "deg", bool(ok),
                     "" if ok else "hold more poses that every camera sees, in different places"))
    return tuple(est), tuple(bad)
