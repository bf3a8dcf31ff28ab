# The names puppetcam/__init__.py imports on first use (through puppetcam._lazy), for type checkers and IDEs.
# tests/test_public_api.py checks that this list and the package's __all__ agree.

from . import data as data, export as export, shots as shots, synth as synth
from .calibration.yaml_io import load_calibration as load_calibration
from .markers.detector import MarkerDetector as MarkerDetector
from .markers.profile import load_profile as load_profile
from .model.camera import Intrinsics as Intrinsics, default_intrinsics as default_intrinsics
from .model.puppet import Puppet as Puppet, default_puppet as default_puppet, load_puppet as load_puppet
from .pipeline.replay import ReplayReport as ReplayReport, replay as replay
from .project import Project as Project, load_project as load_project, save_project as save_project
from .solve.result import SolveResult as SolveResult, SolverOptions as SolverOptions
from .solve.solver import solve as solve
from .timeline import Keyframe as Keyframe, Timeline as Timeline

__version__: str

class PuppetcamWarning(UserWarning): ...

class FileFormatError(ValueError):
    MAX_PROBLEM: int
    MAX_FIELD: int
    path: str
    field: str
    problem: str
    def __init__(self, path: object, field: str, problem: object) -> None: ...

__all__: list[str]
