"""The autosave beside a project file (``name.puppetcam.autosave``), so the app can recover after a crash.

The app writes it every so often while there are unsaved changes (:func:`write_autosave`, atomic like a save);
:func:`save_project` removes it. On opening, :func:`recovery_available` says whether an autosave newer than the
project exists; :func:`recover_project` loads it (the project file itself is untouched until the user saves).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

from ..fileio import atomic_write_text
from .fileformat import autosave_path, load_project, project_text

log = logging.getLogger(__name__)


def write_autosave(project_path, project):
    """Write the autosave beside ``project_path`` atomically; returns its path."""
    target = autosave_path(project_path)
    atomic_write_text(target, project_text(project))
    log.debug("autosaved %s", target)
    return target


def recovery_available(project_path):
    """True when an autosave exists and is newer than the project file (or the project was never saved)."""
    auto = autosave_path(project_path)
    if not auto.is_file():
        return False
    main = Path(project_path)
    return not main.is_file() or os.stat(auto).st_mtime_ns >= os.stat(main).st_mtime_ns


def recover_project(project_path):
    """The project as last autosaved (errors name the autosave file)."""
    return load_project(autosave_path(project_path))
