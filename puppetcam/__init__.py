"""puppetcam: keyframe 3D characters by posing a physical puppet in front of webcams.

Scripting in a few lines (docs/scripting.md has whole scripts)::

    import puppetcam
    puppet = puppetcam.default_puppet()
    report = puppetcam.replay(puppetcam.data.sample_session("keyframes"), puppet)
    puppetcam.save_project("take1.puppetcam", report.to_project(name="take1"))
    puppetcam.export.write_bvh("take1.bvh", report.timeline)

Entry points (each imported on first use, so ``import puppetcam`` stays cheap):

replay            a recorded session folder or videos -> ReplayReport (keys, per-frame fit, cameras)
ReplayReport      what replay returns; ``.to_project()`` makes the project, ``.summary()`` a table
solve             fit a puppet to marker pixels from one or more cameras -> SolveResult (a callable subpackage)
SolveResult       a solve's pose, views, ``rms_px``, ``success`` and ``message``
SolverOptions     the solver's settings
shots             one webcam, several shots of a held pose: ``shots.ShotSet``, ``shots.solve_shots`` (docs/shots.md)
default_puppet    the bundled 30 cm mannequin
load_puppet       a puppet definition TOML (calib/puppets/, docs/puppet-format.md) -> Puppet
Puppet            the puppet definition: joints, degrees of freedom, limits and markers
load_project      read a .puppetcam project file -> Project
save_project      write a Project atomically
Project           the document: puppet, cameras, sources, timeline; ``Project.for_puppet(puppet)``
Timeline          the keyframes; ``.sample(fps)`` interpolates them
Keyframe          one key: time, joint rotations, root placement
MarkerDetector    finds the coloured markers in a BGR image -> Detection
load_profile      a marker colour profile (``puppetcam colours learn``) -> ColourProfile
load_calibration  a camera's intrinsics YAML (ours or OpenCV's) -> CalibrationFile
Intrinsics        a camera's K, distortion and image size
default_intrinsics  the uncalibrated guess for an image size (60 degree field of view)
data              the bundled sample sessions by name: ``data.sample_session("keyframes")``
export            write_bvh, write_gltf, write_json, write_csv, overlays and plots
synth             synthetic problems and renders with known ground truth
FileFormatError   a file puppetcam reads is malformed (the message names the file and field)
PuppetcamWarning  warnings raised by puppetcam itself

Pipeline stages, each a subpackage, data flowing one way:
``capture`` -> ``markers`` -> ``model`` -> ``solve`` -> ``timeline`` -> ``export``,
plus ``synth`` (synthetic problems and renders with ground truth), ``bench`` and ``cli``.
The core never imports Qt; the GUI lives in the separate ``app`` package.
"""

import logging

from ._lazy import attach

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


__getattr__, __dir__, _lazy_names = attach(
    __name__,
    submodules=["data", "export", "shots", "solve", "synth"],  # solve: the subpackage, callable as the function
    names={
        ".pipeline.replay": ["ReplayReport", "replay"],
        ".solve.result": ["SolveResult", "SolverOptions"],
        ".model.puppet": ["Puppet", "default_puppet", "load_puppet"],
        ".model.camera": ["Intrinsics", "default_intrinsics"],
        ".project": ["Project", "load_project", "save_project"],
        ".timeline": ["Keyframe", "Timeline"],
        ".markers.detector": ["MarkerDetector"],
        ".markers.profile": ["load_profile"],
        ".calibration.yaml_io": ["load_calibration"],
    },
)
__all__ = sorted(_lazy_names + ["FileFormatError", "PuppetcamWarning"])
