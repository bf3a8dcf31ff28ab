"""The values a batch passes around: the replay options of every take, one take's task, one take's result.

All three are frozen dataclasses of plain values (strings, numbers, tuples), so a task pickles to another process
or a Dask worker and back unchanged. Paths are absolute strings: every worker must see the sessions, the puppet,
the colour profiles and the calibrations at the same paths (shared storage, or this machine).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

KEY_MODES = ("holds", "every", "nth")
OUTPUT_NAME = "animation"  # the file names `puppetcam replay` writes: animation.puppetcam, animation.bvh, ...


@dataclass(frozen=True)
class ReplayOptions:
    """The options of ``puppetcam replay`` a batch passes to every take (``--keys``, ``--colours``, ...).

    calibrations : per camera an intrinsics YAML (None entries: the session's own), or None for every take's own
    colours : colour profile files, one for every camera or one per camera in camera order; None: the puppet's
    puppet : the puppet file for every take; None: each take's own (``puppet.toml`` in the session), else the
        bundled mannequin
    workers : replay's own parallelism within one take (1 in a batch, whose parallelism is across takes)
    """

    keys: str = "holds"
    nth: int = 10
    calibrations: tuple | None = None
    colours: tuple | None = None
    puppet: str | None = None
    overlay: bool = False
    fps: float = 30.0
    height_m: float | None = None
    bvh_names: str = "puppet"
    workers: int = 1

    def __post_init__(self):
        # paths as absolute strings: a task runs in another working directory (a worker process, another machine)
        def absolute(p):
            return None if p is None else str(Path(p).expanduser().resolve())
        if self.calibrations is not None:
            object.__setattr__(self, "calibrations", tuple(absolute(p) for p in self.calibrations))
        if self.colours is not None:
            object.__setattr__(self, "colours", tuple(absolute(p) for p in self.colours))
        if self.puppet is not None:
            object.__setattr__(self, "puppet", absolute(self.puppet))

    def check(self):
        """ValueError naming the option for a value out of range; the option names are the command's."""
        from ..export.common import check_fps, check_height_m
        from ..export.names import CONVENTIONS
        from ..pipeline.parallel import check_workers

        if self.keys not in KEY_MODES:
            raise ValueError(f"--keys must be one of {', '.join(KEY_MODES)}, got {self.keys!r}")
        if isinstance(self.nth, bool) or not isinstance(self.nth, int) or self.nth < 1:
            raise ValueError(f"--nth must be at least 1, got {self.nth}")
        check_fps(self.fps, name="--fps")
        check_height_m(self.height_m, name="--height-m")
        if self.bvh_names not in CONVENTIONS:
            raise ValueError(f"--bvh-names must be one of {', '.join(CONVENTIONS)}, got {self.bvh_names!r}")
        for option, paths in (("--calibration", self.calibrations or ()), ("--colours", self.colours or ())):
            for p in paths:
                if p is not None and not Path(p).is_file():
                    raise ValueError(f"{option} {p}: no such file")
        object.__setattr__(self, "workers", check_workers(self.workers))
        return self

    def load(self, puppet_path=None):
        """(puppet, colour profiles or None) for a take, read and checked: the puppet of ``puppet_path`` (else
        ``self.puppet``, else the bundled one), its export names, the profiles. FileFormatError / ValueError
        naming the file or option."""
        from ..export.names import joint_names
        from ..markers.profile import load_profile
        from ..model import default_puppet_path, load_puppet

        puppet = load_puppet(puppet_path or self.puppet or default_puppet_path())
        joint_names(puppet, self.bvh_names)  # a puppet the names do not cover: before any work
        profiles = [load_profile(p) for p in self.colours] if self.colours else None
        return puppet, profiles

    def replay_kwargs(self):
        """The keyword options of :func:`puppetcam.pipeline.replay` these options set (the profile apart: it is
        read by :meth:`load`). The one place a take's own ``workers`` reaches replay."""
        # workers: replay's threads within one take; a batch keeps 1, its parallelism being across takes
        return {"keys": self.keys, "nth": self.nth, "workers": self.workers,
                "calibrations": list(self.calibrations) if self.calibrations is not None else None}

    def identity(self):
        """What decides a take's outputs, as a JSON-ready dict (the completion marker compares it): every
        option but ``workers``, which changes the speed, not the files."""
        doc = dataclasses.asdict(self)
        doc.pop("workers")
        return {k: list(v) if isinstance(v, tuple) else v for k, v in doc.items()}


@dataclass(frozen=True)
class TakeSpec:
    """One take to replay: the task an executor runs (``run_take(spec)``).

    name : the take's name in the batch, also its output folder's path below ``--out`` ("day1/take3")
    session : the session folder (absolute)
    puppet : the puppet file it is replayed with (absolute)
    out_dir : the folder its outputs go to (absolute; as the worker sees it)
    options : the replay options
    """

    name: str
    session: str
    puppet: str
    out_dir: str
    options: ReplayOptions = field(default_factory=ReplayOptions)


@dataclass(frozen=True)
class TakeResult:
    """What became of one take.

    status : "done" (replayed now), "skipped" (its outputs were complete) or "failed"
    frames : frame-sets replayed; sets_listed : frame-sets its session.json lists
    seconds, cpu_seconds : the take's wall time and its process's CPU time (far apart: the cores were busy)
    warnings : what the take had to work around (a truncated video, a camera that fell out)
    error : why it failed, one line; traceback : the full one of an unexpected error
    files : with gathered outputs, {file name: bytes} as the worker wrote them (empty once written into --out)
    worker : "host:pid" of the process that replayed it
    """

    name: str
    status: str
    out_dir: str = ""
    frames: int = 0
    sets_listed: int = 0
    keys: int = 0
    failed_frames: int = 0
    fell_out_frames: int = 0
    mean_rms_px: float = math.nan
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    warnings: tuple = ()
    error: str = ""
    traceback: str = ""
    files: dict = field(default_factory=dict, compare=False, repr=False)
    worker: str = ""

    @property
    def ok(self):
        return self.status in ("done", "skipped")

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)
