"""Measure: SIGKILL a process while it saves a project, over and over; is the project file ever corrupt, and does
the next save leave no temporary file behind?

    python tests/project/measure_save_kills.py --kills 200

Each round starts a child that saves a 900-key project to the same file in a loop and kills it after a random
0-400 ms (inside a save most of the time: a save takes a few tens of ms). Then the file must load (the old or the
new project, never a mix), and a save by this process must leave no ``.NAME.*.tmp`` beside it.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CHILD = r"""
import sys, numpy as np
from puppetcam.model import default_puppet
from puppetcam.project import Project, save_project
from puppetcam.synth.problems import random_pose
from puppetcam.timeline import Timeline, keyframe_from_pose
puppet = default_puppet()
rng = np.random.default_rng(int(sys.argv[2]))
keys = [keyframe_from_pose(n / 30.0, random_pose(puppet, rng)) for n in range(900)]
project = Project.for_puppet(puppet, timeline=Timeline(puppet, keys))
print("ready", flush=True)
while True:
    save_project(sys.argv[1], project)
"""


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--kills", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    from puppetcam import FileFormatError
    from puppetcam.project import load_project, save_project

    rng = np.random.default_rng(args.seed)
    folder = Path(tempfile.mkdtemp(prefix="save_kills_"))
    path = folder / "take.puppetcam"
    corrupt = left = killed_in_save = 0
    for k in range(args.kills):
        child = subprocess.Popen([sys.executable, "-c", CHILD, str(path), str(k)], stdout=subprocess.PIPE, text=True)
        child.stdout.readline()  # "ready": the project is built, the saves start now
        time.sleep(rng.uniform(0.0, 0.4))
        child.send_signal(signal.SIGKILL)
        child.wait()
        killed_in_save += any(p.name.endswith(".tmp") for p in folder.iterdir())
        if path.exists():
            try:
                project = load_project(path)
            except FileFormatError as exc:
                corrupt += 1
                print(f"round {k}: corrupt: {exc}", file=sys.stderr)
                continue
            save_project(path, project)
            left += sum(1 for p in folder.iterdir() if p.name.startswith(f".{path.name}.") and p.name.endswith(".tmp"))
    print(f"kills {args.kills}, killed with a temporary file present {killed_in_save}, corrupt project files "
          f"{corrupt}, temporary files left after the next save {left}")
    return 1 if corrupt or left else 0


if __name__ == "__main__":
    sys.exit(main())
