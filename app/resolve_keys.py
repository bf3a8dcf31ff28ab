"""Key > Re-solve keys from their shots: after new colours, every key made from shots is detected afresh from its
frames (the videos, image files or live images its shot set keeps) with the project's colours, solved again in a
thread, and the new keys go in as one undoable edit (:class:`puppetcam.timeline.ReplaceKeys`). Keys of one live
frame keep no frames and stay as they are; a key whose frame is gone or whose new fit fails stays too, with the
reason told.
"""

from __future__ import annotations

from PyQt6.QtGui import QAction

from puppetcam.pipeline.reshoot import resolve_keys_from_frames
from puppetcam.timeline import ReplaceKeys

from .threads.selfcal_worker import JobThread
from .undo import push


def install_resolve_keys(window, menu):
    """Add Key > Re-solve keys from their shots to ``menu`` and ``window.actions["resolve_shots"]``."""
    action = QAction("Re-solve keys from their &shots (current colours)", window)
    action.setToolTip("detect the markers of every key made from shots again in its frames, with the project's "
                      "colours, and solve it again (undoable)")
    action.triggered.connect(lambda checked=False: resolve_keys_from_shots(window))
    menu.addAction(action)
    window.actions["resolve_shots"] = action
    return action


def resolve_keys_from_shots(window):
    """Start the re-solve in a thread; returns the JobThread (kept as ``window.resolve_job`` until it ends), or None
    when there is nothing to do or one is already running (the user is told which)."""
    if window.resolve_job is not None:
        window.show_message("the keys are already being solved again")
        return None
    project = window.document.project
    keys = project.timeline.keys  # a snapshot: the thread never reads the timeline being edited
    if not any(k.shots is not None for k in keys):
        window.inform("Re-solve keys from their shots", "No key was made from shots (Key > Add shot, Shift+Space), so "
                      "there are no frames to detect again: a key of one live frame keeps only its pose.")
        return None
    # each shot's camera: the colours learned for it, else the project's (None: the puppet's own)
    ids = {s.camera_id for k in keys if k.shots is not None for s in k.shots}
    profiles = {cid: project.camera_colour_profiles.get(cid, project.colour_profile) for cid in ids}
    base = None if window.document.path is None else window.document.path.parent
    puppet, world = project.puppet, project.world

    def job(progress):
        return resolve_keys_from_frames(puppet, keys, world, profiles=profiles, base=base,
                                        progress=lambda done, total: progress("re-solving keys", done, total))

    window.resolve_job = thread = JobThread(job)
    thread.progress.connect(lambda stage, done, total: window.show_message(f"{stage}: {done} of {total}"))
    thread.succeeded.connect(lambda out: use_resolved(window, out))
    thread.failed.connect(lambda text: window.inform("Cannot re-solve the keys", text))
    thread.finished.connect(lambda: _ended(window, thread))
    thread.start()
    return thread


def use_resolved(window, out):
    """Put ``out`` (a :class:`puppetcam.pipeline.remeasure.Resolved`) into the timeline as one undoable edit and say
    what happened; returns the message."""
    text = out.summary()
    if out.resolved:
        try:
            push(window.document.undo, window.document.project.timeline, ReplaceKeys(out.resolved))
        except ValueError as exc:  # the timeline changed while the keys were being solved
            window.inform("Cannot re-solve the keys", f"The keys are unchanged: {exc}")
            return None
    if out.failed:
        window.inform("Some keys were not solved again", text)
    window.show_message(text)
    return text


def _ended(window, thread):
    thread.wait()
    if window.resolve_job is thread:
        window.resolve_job = None
