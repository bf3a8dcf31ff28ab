"""The project document and its file: puppet, cameras and calibration, sources, and the keyframe timeline."""

from .autosave import recover_project, recovery_available, write_autosave
from .document import (DEFAULT_FPS, CameraEntry, Project, ProjectChange, SourceEntry, WorldFrame, cameras_from_rig,
                       definition_from_puppet)
from .fileformat import (FORMAT, SUFFIX, VERSION, autosave_path, discard_autosave, load_project, project_document,
                         project_from_document, same_project, save_project)

__all__ = [
    "autosave_path", "discard_autosave", "recover_project", "recovery_available", "write_autosave",
    "DEFAULT_FPS", "CameraEntry", "Project", "ProjectChange", "SourceEntry", "WorldFrame", "cameras_from_rig", "definition_from_puppet",
    "FORMAT", "SUFFIX", "VERSION", "load_project", "project_document", "project_from_document", "same_project",
    "save_project",
]
