"""The first-run note: whether numba's cache holds the kernels, read from numba's real cache files."""

import subprocess
import sys
import textwrap

from puppetcam import compiled
from puppetcam.cli import main

# in a child process, since numba reads NUMBA_CACHE_DIR when it is first imported
_CHILD = textwrap.dedent("""
    import numpy as np
    from puppetcam import compiled
    from puppetcam.markers import kernels

    before = compiled.uncached()
    kernels._solve3(np.eye(3), np.ones(3))  # compiles one small kernel, which numba's cache then holds
    after = compiled.uncached()
    print(len(before), "puppetcam.markers.kernels._solve3" in before, "puppetcam.markers.kernels._solve3" in after,
          set(after) < set(before), compiled.first_run_note() is not None)
""")


def test_an_empty_cache_lists_every_kernel_and_a_compiled_one_drops_out(tmp_path):
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}
    run = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    count, listed_before, listed_after, fewer, note = run.stdout.split()
    assert int(count) >= 20  # the detector's and the solver's kernels, all still to compile
    assert (listed_before, listed_after, fewer, note) == ("True", "False", "True", "True")


def test_commands_that_run_the_kernels_say_so_on_a_first_run(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(compiled, "first_run_note", lambda: "NOTE OF A FIRST RUN")
    assert main(["bench", "solver", "-n", "0"]) == 2  # the note comes before the command's own work
    err = capsys.readouterr().err
    assert err.index("puppetcam bench: NOTE OF A FIRST RUN") < err.index("--problems must be at least 1")
    assert main(["export", str(tmp_path / "missing.puppetcam"), "--bvh", str(tmp_path / "a.bvh")]) == 2
    err = capsys.readouterr().err  # a command without kernels: its error alone
    assert "missing.puppetcam" in err and "NOTE OF A FIRST RUN" not in err
    monkeypatch.setattr(compiled, "first_run_note", lambda: None)
    assert main(["bench", "solver", "-n", "0"]) == 2
    assert "NOTE" not in capsys.readouterr().err
