"""Joint names of a naming convention, for exports that a rig of that convention picks up by name.

``"puppet"`` keeps the puppet's own names. ``"mixamo"`` gives Mixamo's bone names (``Hips``, ``Spine``,
``LeftArm``, ...) and ``"mixamorig"`` the same with the ``mixamorig:`` prefix that Mixamo's downloaded rigs carry
in Blender, Maya and game engines. Each puppet joint takes the bone whose head sits at that joint (a BVH joint,
like a Blender bone made from it, starts at its joint), so the shoulder joint is ``LeftArm`` (the upper arm), the
elbow ``LeftForeArm``, the wrist ``LeftHand``. The mannequin's torso is one rigid piece, so its chest joint
takes the first spine bone (``Spine``); Mixamo's ``Spine1``, ``Spine2``, ``Neck``, ``LeftShoulder`` (the
clavicle), fingers and toes have no puppet joint. docs/export.md has the table.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the command line reads CONVENTIONS at start: no numpy for that
    from ..model.puppet import Puppet

MIXAMO = {
    "pelvis": "Hips", "chest": "Spine", "head": "Head",
    "l_shoulder": "LeftArm", "l_elbow": "LeftForeArm", "l_wrist": "LeftHand",
    "r_shoulder": "RightArm", "r_elbow": "RightForeArm", "r_wrist": "RightHand",
    "l_hip": "LeftUpLeg", "l_knee": "LeftLeg", "l_ankle": "LeftFoot",
    "r_hip": "RightUpLeg", "r_knee": "RightLeg", "r_ankle": "RightFoot",
}
CONVENTIONS = {"puppet": None, "mixamo": MIXAMO, "mixamorig": {k: f"mixamorig:{v}" for k, v in MIXAMO.items()}}


def joint_names(puppet: Puppet, names: str = "puppet") -> tuple[str, ...]:
    """The puppet's joint names (in joint order) in the convention ``names`` (one of :data:`CONVENTIONS`).

    Raises ValueError for an unknown convention, or a puppet with joints the convention has no name for (a
    custom puppet: export it with ``names="puppet"``).

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.export.names import joint_names
    >>> joint_names(puppetcam.default_puppet(), "mixamo")[:4]
    ('Hips', 'Spine', 'Head', 'LeftArm')
    """
    if names not in CONVENTIONS:
        raise ValueError(f"names must be one of {', '.join(CONVENTIONS)}, got {names!r}")
    table = CONVENTIONS[names]
    if table is None:
        return tuple(puppet.joint_names)
    missing = [n for n in puppet.joint_names if n not in table]
    if missing:
        raise ValueError(f"the puppet {puppet.name!r} has joints the {names} names do not cover: "
                         f"{', '.join(missing)} (the table covers the bundled mannequin's {', '.join(table)}); "
                         f"export it with its own names (names='puppet')")
    return tuple(table[n] for n in puppet.joint_names)
