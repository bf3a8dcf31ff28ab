"""Bundled sample data by name, the way ``skimage.data`` gives its images: the synthetic sample sessions and
the sample shot folder.

The samples live in ``sample_videos/`` at the top of the checkout (about 6.8 MB, not inside the package), so
they are there for an editable install (``pip install -e .``, as the README installs) and for the tests; a
wheel installed elsewhere has none, and :func:`sample_session` says so. ``puppetcam synth --samples``
regenerates them.

Examples
--------
>>> from puppetcam.data import sample_session, sample_sessions
>>> sample_sessions()
('keyframes', 'shots', 'walk')
>>> sample_session("keyframes").name
'keyframes'
"""

from __future__ import annotations

from pathlib import Path

# the checkout's folder (this file is puppetcam/data.py); read at call time, so a test can point it elsewhere
SAMPLES_DIR = Path(__file__).resolve().parents[1] / "sample_videos"

# name -> what it shows (sample_videos/README.md has the details; puppetcam.synth.samples renders them)
SAMPLE_SESSIONS = {
    "keyframes": "2 cameras, 90 frames: four held poses with short eased moves (key with keys='holds')",
    "walk": "2 cameras, 86 frames: the CMU walk on the spot (motion capture: keys='every')",
    "shots": "1 camera, 8 stills: three held poses, each shot from 2-3 places or on a turntable ('puppetcam shots')",
}
# the recorded sessions (what replay and the demo take); the others are shot folders (puppetcam.shots.folder)
VIDEO_SESSIONS = ("keyframes", "walk")


def sample_sessions(kind: str | None = None) -> tuple[str, ...]:
    """The names of the bundled samples: the recorded sessions and the shot folder ``"shots"``.

    Parameters
    ----------
    kind : {None, "recording", "shots"}, default None
        Only the recorded sessions (what :func:`puppetcam.replay` takes), only the shot folders (what
        ``puppetcam shots`` takes), or all.

    Returns
    -------
    tuple of str
        The names :func:`sample_session` takes, sorted.

    Examples
    --------
    >>> from puppetcam.data import sample_sessions
    >>> sample_sessions()
    ('keyframes', 'shots', 'walk')
    >>> sample_sessions("recording")
    ('keyframes', 'walk')
    """
    if kind not in (None, "recording", "shots"):
        raise ValueError(f"kind must be None, 'recording' or 'shots', got {kind!r}")
    return tuple(sorted(n for n in SAMPLE_SESSIONS
                        if kind is None or (n in VIDEO_SESSIONS) == (kind == "recording")))


def sample_session(name: str = "keyframes") -> Path:
    """The folder of a bundled sample session, ready for :func:`puppetcam.replay` (or for ``"shots"``, a shot
    folder for ``puppetcam shots``).

    Parameters
    ----------
    name : str, default "keyframes"
        One of :func:`sample_sessions`: ``"keyframes"`` (held poses), ``"walk"`` (motion capture) or
        ``"shots"`` (one camera, several stills of each held pose: ``shots.json``, a folder of JPEG shots and
        ``truth.json`` per pose, ``cam0.calib.yaml``).

    Returns
    -------
    pathlib.Path
        The session folder (``session.json``, one video and one calibration YAML per camera, ``truth.json``),
        or the shot folder.

    Raises
    ------
    ValueError
        ``name`` is not a bundled sample (the message names the known ones).
    FileNotFoundError
        The samples are not where the checkout keeps them (an install that is not editable).

    Examples
    --------
    >>> from puppetcam.data import sample_session
    >>> session = sample_session("keyframes")
    >>> sorted(p.name for p in session.iterdir())
    ['cam0.avi', 'cam0.calib.yaml', 'cam1.avi', 'cam1.calib.yaml', 'session.json', 'truth.json']
    >>> sample_session("dance")
    Traceback (most recent call last):
    ...
    ValueError: unknown sample session 'dance'; the bundled ones are keyframes, shots, walk
    """
    # (imported here: importing puppetcam.data stays cheap)
    from .capture.manifest import MANIFEST_NAME
    from .shots.folder import MANIFEST_NAME as SHOTS_MANIFEST

    if name not in SAMPLE_SESSIONS:
        raise ValueError(f"unknown sample session {name!r}; the bundled ones are {', '.join(sample_sessions())}")
    session = Path(SAMPLES_DIR) / name
    if not (session / (MANIFEST_NAME if name in VIDEO_SESSIONS else SHOTS_MANIFEST)).is_file():
        raise FileNotFoundError(f"{session}: the bundled sample is not there; the samples live in the checkout's "
                                "sample_videos/ (install with 'pip install -e .' from the checkout, or regenerate "
                                "them with 'puppetcam synth --samples')")
    return session
