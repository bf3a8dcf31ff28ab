"""Writing puppet definition files: version 2 TOML (docs/puppet-format.md), read back exactly by
:func:`puppetcam.model.load_puppet`.

:func:`puppet_to_dict` builds the file-shaped dictionary (the one a project embeds), :func:`puppet_toml` turns it
into TOML text and :func:`save_puppet` writes it atomically. Angles are stored in radians and written in degrees:
each is written as the degree value whose conversion gives the stored radians back bit for bit (one exists for every
angle that was read from a file; an angle set in code is written to within one unit in the last place).
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..fileio import atomic_write_text
from .puppet import FORMAT, VERSION, Puppet, puppet_from_dict


def _deg(rad):
    """The double d with np.radians(d) == rad, searched a few units in the last place around degrees(rad)."""
    rad = float(rad)
    d = float(np.degrees(rad))
    if float(np.radians(d)) == rad:
        return d
    up = down = d
    for _ in range(64):
        up, down = math.nextafter(up, math.inf), math.nextafter(down, -math.inf)
        for c in (up, down):
            if float(np.radians(c)) == rad:
                return c
    return d


def _floats(values):
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


def puppet_to_dict(puppet: Puppet) -> dict:
    """The version 2 file of ``puppet`` as a dictionary (what ``tomllib`` gives for the file :func:`save_puppet`
    writes). Fields at their defaults are left out: a marker offset of zero, a marker radius equal to the file's
    ``marker_radius_m``.

    Returns
    -------
    dict
        ``{"format": "puppetcam.puppet", "version": 2, "name", "height_m", "marker_radius_m", "joints": [...]}``;
        :func:`puppetcam.model.puppet_from_dict` of it is ``puppet`` again.
    """
    joints = []
    for j in puppet.joints:
        entry = {"name": j.name}
        if j.parent >= 0:
            entry["parent"] = puppet.joints[j.parent].name
            entry["offset_m"] = _floats(j.offset_m)
        entry["dof"] = j.dof
        if j.dof == "hinge":
            entry["axis"] = _floats(j.axis)
            entry["limits_deg"] = [_deg(v) for v in j.limits[0]]
            entry["sigma_deg"] = _deg(j.sigma[0])
        elif j.dof == "ball":
            entry["euler"] = j.euler
            entry["limits_deg"] = [[_deg(v) for v in row] for row in j.limits]
            entry["sigma_deg"] = [_deg(v) for v in j.sigma]
        entry["marker"] = bool(j.marker)
        entry["colour_hex"] = j.colour_hex
        if j.marker and np.any(j.marker_offset_m != 0):
            entry["marker_offset_m"] = _floats(j.marker_offset_m)
        if j.marker and j.marker_radius_m != puppet.marker_radius_m:
            entry["marker_radius_m"] = float(j.marker_radius_m)
        joints.append(entry)
    return {"format": FORMAT, "version": VERSION, "name": puppet.name, "height_m": float(puppet.height_m),
            "marker_radius_m": float(puppet.marker_radius_m), "joints": joints}


def _value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write {v!r} in a puppet file")
        return repr(v)  # the shortest text that reads back as the same double
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write a {type(v).__name__} in a puppet file")


def _key(k):
    return k if k.replace("_", "").isalnum() and k.isascii() else _value(k)


def puppet_toml(doc: dict) -> str:
    """TOML text of a puppet dictionary (:func:`puppet_to_dict`): the top-level values, then one ``[[joints]]``
    table per joint."""
    lines = ["# A puppetcam puppet definition (docs/puppet-format.md)."]
    for k, v in doc.items():
        if k != "joints":
            lines.append(f"{_key(k)} = {_value(v)}")
    for entry in doc["joints"]:
        lines.append("")
        lines.append("[[joints]]")
        lines.extend(f"{_key(k)} = {_value(v)}" for k, v in entry.items())
    return "\n".join(lines) + "\n"


def save_puppet(puppet: Puppet, path: str | os.PathLike) -> None:
    """Write ``puppet`` as a version 2 puppet file, atomically.

    The text is checked to read back as exactly this puppet before anything is written; an existing file at
    ``path`` is replaced only by the complete new one (:func:`puppetcam.fileio.atomic_write_text`).

    Parameters
    ----------
    puppet : Puppet
    path : str or os.PathLike
        The TOML file to write; its folder must exist.

    Raises
    ------
    ValueError
        The puppet does not pass the file's own checks (the message names the joint and field).
    OSError
        The file cannot be written (the message names ``path``).

    Examples
    --------
    >>> import puppetcam
    >>> from puppetcam.model import save_puppet, load_puppet
    >>> puppet = puppetcam.default_puppet().with_marker_offsets({"l_elbow": [0.0, -0.01, 0.008]})
    >>> save_puppet(puppet, "measured.toml")
    >>> load_puppet("measured.toml").joints[puppet.index("l_elbow")].marker_offset_m.tolist()
    [0.0, -0.01, 0.008]
    """
    import tomllib

    from .. import FileFormatError

    text = puppet_toml(puppet_to_dict(puppet))
    try:
        puppet_from_dict(tomllib.loads(text), source=str(path))
    except FileFormatError as exc:
        raise ValueError(f"puppet {puppet.name!r} cannot be saved: {exc}") from None
    atomic_write_text(path, text)
