"""puppetcam: keyframe 3D characters by posing a physical puppet in front of webcams.

Pipeline stages, each a subpackage, data flowing one way:
``capture`` -> ``markers`` -> ``model`` -> ``solve`` -> ``timeline`` -> ``export``,
plus ``synth`` (synthetic problems and renders with ground truth), ``bench`` and ``cli``.
The core never imports Qt; the GUI lives in the separate ``app`` package.
"""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())


class PuppetcamWarning(UserWarning):
    """Warnings raised by puppetcam itself (turned into errors in the test suite)."""


class FileFormatError(ValueError):
    """A file puppetcam reads is malformed; the message names the file and the field.

    ``path``, ``field`` (empty when the problem is the whole file, ``"line 3"`` for a syntax error) and
    ``problem`` are kept as given; the message is always one short line (whitespace runs, newlines included,
    become one space, and an over-long problem is cut), so a command line tool can print it as it is.
    """

    MAX_PROBLEM = 240
    MAX_FIELD = 120

    def __init__(self, path, field, problem):
        self.path = str(path)
        self.field = field
        self.problem = problem
        shown = " ".join(self.path.split()) if any(c in self.path for c in "\n\r\t\v\f") else self.path
        where = f"{shown}: {_one_line(field, self.MAX_FIELD)}" if field else shown
        super().__init__(f"{where}: {_one_line(problem, self.MAX_PROBLEM)}")


def _one_line(text, limit):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 1] + "\u2026"
