"""Save and Use for Tools > Measure the puppet (app/dialogs/measure_puppet.py): the measurement's files written
(all or none, :mod:`app.measure_files`), the project's edit made from them (one undoable
:class:`puppetcam.project.measurement.UseMeasurement`), and the capture restarted with the new calibration files.
The keys' re-solve between the two runs in the dialog's thread."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from puppetcam.model import load_puppet
from puppetcam.project.measurement import UseMeasurement, measured_cameras

from ..measure_files import files_beside, write_measurement
from ..undo import push_project
from .sources_dialog import start_sources


def default_puppet_path(window, template):
    """``<project>.puppet.toml`` beside a saved project, else ``<template>-measured.toml``."""
    doc = window.document
    if doc.path is not None:
        return doc.path.with_name(f"{doc.path.stem}.puppet.toml")
    return Path(f"{template.name}-measured.toml")


def save_measurement(window, result, camera_ids, path):
    """Write ``result``'s files named after ``path``; (MeasurementFiles, the puppet as read back from its file),
    or None after telling the user why nothing was written."""
    files = files_beside(path, camera_ids)
    try:
        write_measurement(result, camera_ids, files)
        puppet = load_puppet(files.puppet)  # the project holds what the file holds
    except (OSError, ValueError) as exc:
        window.inform("Cannot save the measurement", f"Nothing was changed: {exc}")
        return None
    window.show_message("measured puppet saved: " + ", ".join(p.name for p in files.all))
    return files, puppet


def measured_setup(project, result, camera_ids, files):
    """(cameras, rig reference) of the project with the measured cameras, their rig poses and files."""
    cameras = measured_cameras(project, camera_ids, result.cameras, result.R_rig, result.t_rig,
                               [str(p.resolve()) for p in files.intrinsics])
    reference = camera_ids[0] if len(camera_ids) > 1 else project.rig_reference
    if reference is not None and reference not in [c.camera_id for c in cameras]:
        reference = None
    return cameras, reference


def use_measurement(window, puppet, result, camera_ids, files, resolved=None):
    """The project takes ``puppet``, the measured cameras and the ``resolved`` keys (a
    :class:`puppetcam.pipeline.remeasure.Resolved` or None) as one undoable edit, then the capture restarts with
    the new calibration files. Returns the message shown, or None (after telling the user) when the edit cannot
    apply."""
    project = window.document.project
    cameras, reference = measured_setup(project, result, camera_ids, files)
    command = UseMeasurement(puppet, cameras, reference, None if resolved is None else resolved.resolved)
    try:
        push_project(window.document.undo, project, command)
    except ValueError as exc:
        window.inform("Cannot use the measurement", f"The files are saved; the project is unchanged: {exc}")
        return None
    text = f"using the measured puppet {puppet.name}" + (f"; {resolved.summary()}" if resolved else "")
    window.show_message(text)
    spec = window.spec
    if spec is not None:  # track with the new intrinsics and puppet from now on
        calibrations = list(spec.calibrations) or [None] * len(camera_ids)
        if len(calibrations) == len(files.intrinsics):
            start_sources(window, dataclasses.replace(spec, calibrations=tuple(str(p) for p in files.intrinsics)))
    return text
