"""Counting the frames of an AVI file from its chunk structure, without decoding: how many frames of a recording
reached the disk when its recorder was killed (the file then has no index and placeholder sizes in its headers,
so the chunks are walked up to the end of the data).

An AVI file is RIFF: chunks of ``id (4 bytes), size (4 bytes, little-endian), data (padded to an even size)``;
``RIFF`` and ``LIST`` chunks hold chunks, and the frames of stream 0 are the ``00dc`` (or ``00db``) chunks of
the ``movi`` list. A chunk counts when all its bytes are in the file; the walk stops at the first chunk that is
cut off or is not a chunk at all (damage), so the count is that of the frames before it.
"""

from __future__ import annotations

import struct
from pathlib import Path

_CONTAINERS = (b"RIFF", b"LIST")
_FRAME_IDS = (b"00dc", b"00db")
_MAX_CHUNKS = 1 << 26  # a walk never takes more steps than this (64 M chunks: days of video)


def _is_fourcc(tag):
    return len(tag) == 4 and all(32 <= c < 127 for c in tag)


def count_avi_frames(path):
    """The number of complete stream-0 frame chunks in the AVI file ``path``; None when it is not an AVI file
    (no ``RIFF....AVI `` header, or no ``movi`` list before the data ends), or when the walk met something that
    is not a chunk before the end of the file (damage: only decoding can tell what follows)."""
    path = Path(path)
    with open(path, "rb") as fh:
        size = fh.seek(0, 2)
        fh.seek(0)
        head = fh.read(12)
        if len(head) < 12 or head[:4] != b"RIFF" or head[8:12] != b"AVI ":
            return None
        pos, frames, in_movi = 12, 0, False
        for _ in range(_MAX_CHUNKS):
            if pos + 8 > size:
                break
            fh.seek(pos)
            tag, length = struct.unpack("<4sI", fh.read(8))
            if not _is_fourcc(tag):
                return None
            if tag in _CONTAINERS:
                kind = fh.read(4)
                if len(kind) < 4:
                    break
                in_movi = in_movi or kind == b"movi"
                pos += 12  # walk into the list; a killed writer left its size as a placeholder anyway
                continue
            end = pos + 8 + length + (length & 1)
            if pos + 8 + length > size:
                break  # cut off by the kill
            if in_movi and tag in _FRAME_IDS:
                frames += 1
            pos = end
        return frames if in_movi else None
