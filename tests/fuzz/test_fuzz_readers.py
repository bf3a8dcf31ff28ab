"""Fuzzing every file reader through its public loader and through the command that reads it.

Hypothesis drives seeded mutations (fuzz_mutate.py) of real files (fuzz_formats.py): structure-aware ones
(fields deleted, retyped, nested deeper, numbers made huge, NaN, infinite, strings long or non-ASCII; YAML keys
renamed, matrices cut) and byte-level ones (bit flips, truncation, random and non-UTF-8 bytes). A loader must
return a value that passes the format's checks or raise a FileFormatError naming the file on one line; nothing
else may escape. Through the command line, a refused file must end in exit code 2 and one line naming it.

Derandomized and bounded: PUPPETCAM_FUZZ_EXAMPLES files per format (default 300) and
PUPPETCAM_FUZZ_CLI_EXAMPLES command runs per format (default 15); raise them for a longer hunt, e.g.
``PUPPETCAM_FUZZ_EXAMPLES=5000 pytest tests/fuzz``.
"""

import io
import os
from contextlib import redirect_stderr, redirect_stdout

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from fuzz_formats import FORMATS, OWNED, mutated, outcome
from puppetcam.cli import main

EXAMPLES = int(os.environ.get("PUPPETCAM_FUZZ_EXAMPLES", "300"))
CLI_EXAMPLES = int(os.environ.get("PUPPETCAM_FUZZ_CLI_EXAMPLES", "15"))

# readers not yet hardened, with what the fuzzing finds there (none left: every reader is)
NOT_YET_HARDENED = {}


def _settings(name, examples):
    hardened = name not in NOT_YET_HARDENED
    return settings(max_examples=examples, derandomize=True, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck), report_multiple_bugs=False,
                    # a known-broken reader fails fast instead of shrinking its first fault
                    phases=list(Phase) if hardened else [Phase.explicit, Phase.generate])


def _params(names, *, strict=True):
    return [pytest.param(n, marks=pytest.mark.xfail(reason=NOT_YET_HARDENED[n], strict=strict))
            if n in NOT_YET_HARDENED else n for n in names]


@pytest.fixture(scope="module")
def seeds(tmp_path_factory, puppet):
    """Per format: (a folder to write mutated files in, the seed files' bytes)."""
    out = {}
    for name, fmt in FORMATS.items():
        folder = tmp_path_factory.mktemp(f"fuzz_{name}")
        out[name] = folder, fmt.seeds(folder, puppet)
    return out


def test_every_hardened_format_is_fuzzed():
    assert set(OWNED) <= set(FORMATS) and not set(OWNED) & set(NOT_YET_HARDENED)


@pytest.mark.parametrize("name", _params(FORMATS))
def test_a_mutated_file_loads_or_is_refused_by_name(name, seeds, puppet):
    fmt = FORMATS[name]
    folder, seed_files = seeds[name]
    path = folder / fmt.filename
    outcomes = []

    @_settings(name, EXAMPLES)
    @given(rnd=st.randoms(use_true_random=False), bytewise=st.integers(0, 2),
           which=st.integers(0, len(seed_files) - 1))
    def run(rnd, bytewise, which):
        path.write_bytes(mutated(fmt, seed_files[which], rnd, structure=bytewise != 0))
        kind, detail = outcome(fmt, path, puppet)
        outcomes.append(kind)
        assert kind != "fault", detail

    run()
    # the mutations reach both ends: some files still load, most are refused
    assert outcomes.count("refused") > len(outcomes) // 2, outcomes.count("refused")


# fewer runs: a known-broken reader's fault may or may not be among them
@pytest.mark.parametrize("name", _params([n for n, f in FORMATS.items() if f.cli is not None], strict=False))
def test_a_mutated_file_through_the_command_line(name, seeds, puppet, tmp_path_factory):
    fmt = FORMATS[name]
    folder, seed_files = seeds[name]
    path = folder / fmt.filename
    out = tmp_path_factory.mktemp(f"cli_{name}")

    @_settings(name, CLI_EXAMPLES)
    @given(rnd=st.randoms(use_true_random=False), bytewise=st.integers(0, 2),
           which=st.integers(0, len(seed_files) - 1))
    def run(rnd, bytewise, which):
        path.write_bytes(mutated(fmt, seed_files[which], rnd, structure=bytewise != 0))
        kind, detail = outcome(fmt, path, puppet)
        err = io.StringIO()
        with redirect_stdout(io.StringIO()), redirect_stderr(err):
            code = main(fmt.cli(path, out))  # anything but ValueError/OSError would escape here
        errors = [line for line in err.getvalue().splitlines() if line.startswith("puppetcam ")]
        assert "Traceback" not in err.getvalue()
        if kind != "ok":  # refused by the loader (or a fault of a reader not yet hardened)
            assert code == 2, (code, err.getvalue())
            assert len(errors) == 1 and str(path) in errors[0], err.getvalue()
            assert errors[0].startswith(f"puppetcam {fmt.cli(path, out)[0]}: error: ")
        else:
            assert code in (0, 1, 2) and len(errors) <= 1, (code, err.getvalue())

    run()
