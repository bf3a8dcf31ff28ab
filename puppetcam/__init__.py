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
    """A file puppetcam reads is malformed; the message names the file and the field."""

    def __init__(self, path, field, problem):
        self.path = str(path)
        self.field = field
        self.problem = problem
        where = f"{self.path}: {field}" if field else self.path
        super().__init__(f"{where}: {problem}")
