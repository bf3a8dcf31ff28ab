"""A minimal progress bar on stderr, with no dependency::

    with Progress(len(items), desc="detecting") as bar:
        for item in items:
            ...
            bar.update(1)

It draws only when the stream is a terminal (``force=True`` draws anyway), at most every ``min_interval_s``,
and finishes the line on close. With ``total=None`` it shows a count and a rate instead of a bar.
"""

from __future__ import annotations

import sys
import time


def _clock(seconds):
    seconds = int(max(0, seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """total : number of steps (None or 0: unknown). desc : label. stream : where to draw (stderr).
    force : draw even when the stream is not a terminal. disable : never draw. width : bar width in characters."""

    def __init__(self, total=None, desc="", *, stream=None, force=False, disable=False, min_interval_s=0.1,
                 width=30):
        if total is not None and (not isinstance(total, (int, float)) or total < 0):
            raise ValueError(f"total must be a non-negative number or None, got {total!r}")
        self.total = total or None
        self.desc = str(desc)
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = not disable and bool(force or (isatty is not None and isatty()))
        self.min_interval_s = float(min_interval_s)
        self.width = int(width)
        self.n = 0
        self.postfix = ""
        self._start = time.monotonic()
        self._last_draw = -float("inf")
        self._last_len = 0
        self._closed = False

    def update(self, n=1, *, postfix=None):
        """Advance by ``n`` steps; ``postfix`` replaces the short text shown after the bar."""
        self.n += n
        if postfix is not None:
            self.postfix = str(postfix)
        now = time.monotonic()
        if self.enabled and (now - self._last_draw >= self.min_interval_s or
                             (self.total is not None and self.n >= self.total)):
            self._draw(now)

    def set_postfix(self, text):
        self.postfix = str(text)

    def render(self, now=None):
        """The current status line (without carriage return)."""
        now = time.monotonic() if now is None else now
        elapsed = now - self._start
        rate = self.n / elapsed if elapsed > 0 else 0.0
        head = f"{self.desc}: " if self.desc else ""
        if self.total is not None:
            frac = min(1.0, self.n / self.total)
            filled = int(round(frac * self.width))
            eta = (self.total - self.n) / rate if rate > 0 else 0.0
            line = (f"{head}{frac * 100:3.0f}% |{'#' * filled}{' ' * (self.width - filled)}| "
                    f"{self.n:g}/{self.total:g} [{_clock(elapsed)}<{_clock(eta)}, {rate:.1f}/s]")
        else:
            line = f"{head}{self.n:g} [{_clock(elapsed)}, {rate:.1f}/s]"
        return f"{line} {self.postfix}" if self.postfix else line

    def _draw(self, now):
        line = self.render(now)
        pad = " " * max(0, self._last_len - len(line))
        self.stream.write("\r" + line + pad)
        self.stream.flush()
        self._last_len = len(line)
        self._last_draw = now

    def close(self):
        if self._closed:
            return
        self._closed = True
        if self.enabled:
            self._draw(time.monotonic())
            self.stream.write("\n")
            self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False
