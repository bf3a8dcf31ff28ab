"""Finding a batch's takes: session folders below the folders given, listed in text files, or given themselves.

A session is a folder with ``session.json`` (as ``puppetcam record`` writes). A take's name is its folder's path
below the folder that was searched ("day1/take3"), or for a session given directly (on the command line or in a
list file) its folder's name; the name is also where its outputs go below ``--out``. A take may carry the puppet
it was recorded with as ``puppet.toml`` in its folder, replayed with unless ``--puppet`` names another for every take
(re-solving a shoot with a newly measured puppet); otherwise the bundled mannequin. One batch replays one puppet: takes of different puppets are refused with the groups named.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..capture.session import MANIFEST_NAME, session_puppet

MAX_DEPTH = 8  # folders searched below a root: deep enough for studio/day/scene/take layouts
MAX_TAKES = 100_000


@dataclass(frozen=True)
class Take:
    """A session found for a batch: name (its output folder below --out), its folder (absolute) and, when it
    carries one, its own puppet file."""

    name: str
    session: Path
    puppet: Path | None = None


def is_session(folder) -> bool:
    return (Path(folder) / MANIFEST_NAME).is_file()


def find_takes(sources, *, exclude=()) -> list[Take]:
    """The takes of ``sources``: each a session folder, a folder searched for sessions (not inside a session,
    nor in hidden folders, nor in the folders of ``exclude``: the batch's own output), or a text file listing
    session folders one a line (``#`` comments; relative paths are from the list's folder).

    Raises
    ------
    ValueError
        A source that does not exist, a list naming a folder that is not a session, no session at all, or two
        takes with the same name (their outputs would collide).
    """
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    exclude = {Path(p).resolve() for p in exclude}
    takes = []
    for source in sources:
        path = Path(source).expanduser()
        if not path.exists():
            raise ValueError(f"{path}: no such session folder, folder of sessions or list of sessions")
        if path.is_dir():
            if is_session(path):
                takes.append(_take(path.resolve().name, path))
            else:
                found = [_take(rel, path / rel) for rel in _search(path.resolve(), exclude)]
                if not found:
                    raise ValueError(f"{path}: no sessions found in this folder or below it (a session is a "
                                     f"folder with {MANIFEST_NAME}, as 'puppetcam record' writes)")
                takes += found
        else:
            takes += _listed(path)
    if not takes:
        raise ValueError("no sessions given")
    _check_names(takes)
    return takes


def _take(name, folder):
    folder = Path(folder).resolve()
    return Take(str(name), folder, session_puppet(folder))


def _search(root, exclude):
    """Session folders below ``root`` as POSIX paths relative to it, sorted."""
    out = []
    for dirpath, dirnames, _ in os.walk(root):
        here = Path(dirpath)
        depth = len(here.relative_to(root).parts)
        keep = []
        for d in sorted(dirnames):
            sub = here / d
            if d.startswith(".") or sub.resolve() in exclude:
                continue
            if is_session(sub):
                out.append(sub.relative_to(root).as_posix())
                if len(out) > MAX_TAKES:
                    raise ValueError(f"{root}: more than {MAX_TAKES:,} sessions below it; batch a part of it")
            elif depth < MAX_DEPTH:
                keep.append(d)
        dirnames[:] = keep
    return sorted(out)


def _listed(path):
    """The takes of a list file: one session folder a line."""
    from ..fileio import read_text

    text = read_text(path, what="list of sessions", max_bytes=16 * 2**20)
    takes = []
    for n, line in enumerate(text.splitlines(), start=1):
        entry = line.split("#", 1)[0].strip()
        if not entry:
            continue
        folder = Path(entry).expanduser()
        if not folder.is_absolute():
            folder = path.parent / folder
        if not is_session(folder):
            raise ValueError(f"{path}, line {n}: {entry} is not a session folder (no {MANIFEST_NAME})")
        try:  # a take below the list's folder keeps its path as its name ("day1/take1")
            name = folder.resolve().relative_to(path.parent.resolve()).as_posix()
        except ValueError:
            name = folder.resolve().name
        takes.append(_take(name, folder))
    if not takes:
        raise ValueError(f"{path}: lists no sessions (one session folder a line)")
    return takes


def _check_names(takes):
    seen = {}
    for t in takes:
        if t.name in seen and seen[t.name] != t.session:
            raise ValueError(f"two takes named {t.name!r}: {seen[t.name]} and {t.session}; their outputs would go "
                             f"to the same folder: give their parent folder instead, or batch them separately")
        seen[t.name] = t.session
    # the same session given twice is one take
    unique = {t.name: t for t in takes}
    takes[:] = list(unique.values())
    names = set(unique)
    for name in names:  # "a" and "a/b": b's outputs would land inside a's
        parent = name.rsplit("/", 1)[0] if "/" in name else None
        while parent:
            if parent in names:
                raise ValueError(f"take {name!r} is inside take {parent!r}: a session folder inside another "
                                 "session folder; move it out")
            parent = parent.rsplit("/", 1)[0] if "/" in parent else None


def puppet_of_takes(takes, default_path, *, given=None):
    """The one puppet file the takes are replayed with, per take: {take name: puppet path}: ``given`` (the
    ``--puppet`` option) for every take, else each take's own ``puppet.toml`` or ``default_path``. ValueError
    naming the groups when the takes are for different puppets (compared by content, not by file name)."""
    from ..model import load_puppet
    from ..model.puppet_writer import puppet_to_dict, puppet_toml

    files = {t.name: Path(given or t.puppet or default_path).resolve() for t in takes}
    texts, names, groups = {}, {}, {}
    for take_name, path in files.items():
        if path not in texts:
            puppet = load_puppet(path)
            texts[path] = puppet_toml(puppet_to_dict(puppet))
            names[path] = puppet.name
        groups.setdefault(texts[path], []).append((take_name, path))
    if len(groups) > 1:
        parts = []
        for members in groups.values():
            path = members[0][1]
            shown = ", ".join(m[0] for m in members[:4]) + (f" and {len(members) - 4} more" if len(members) > 4 else "")
            parts.append(f"{names[path]!r} ({path}) for {len(members)} take(s): {shown}")
        raise ValueError("sessions for different puppets in one batch: " + "; ".join(parts) + ". Run one batch per "
                         "puppet (list each puppet's takes in a file), or give --puppet FILE to replay every take with "
                         "that one")
    return files
