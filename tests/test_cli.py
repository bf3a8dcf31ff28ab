import json

import pytest

from puppetcam.cli import main


def test_help_everywhere(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    assert "bench" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["bench", "solver", "--help"])
    assert "--problems" in capsys.readouterr().out


def _subparsers(parser, path=()):
    import argparse

    yield path, parser
    for action in parser._actions:  # argparse keeps its subcommands only here
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _subparsers(sub, path + (name,))


def test_every_commands_help_reads_as_written():
    from puppetcam.cli import build_parser

    seen = 0
    for path, parser in _subparsers(build_parser()):
        text = parser.format_help()
        assert "%%" not in text, f"puppetcam {' '.join(path)} --help shows a doubled %"
        assert "%(" not in text, f"puppetcam {' '.join(path)} --help shows an unexpanded %(...)"
        seen += 1
    assert seen > 20  # every command and bench was walked


def test_bench_solver_writes_the_report(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "solver", "-n", "4", "--quiet", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "cold" in table and "scipy_warm" in table
    report = json.loads(out.read_text())
    for method in ("cold", "warm", "paper", "scipy_cold", "scipy_warm"):
        for key in ("success_rate", "success_rate_30_150", "median_ms", "p95_ms", "median_iterations",
                    "median_error_pct_height", "p95_error_pct_height"):
            assert key in report[method]
    assert report["config"]["problems"] == 4


def test_bench_single_writes_the_report(tmp_path, capsys):
    out = tmp_path / "single.json"
    assert main(["bench", "single", "-n", "2", "--quiet", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "held_out_real" in table and "uniform" in table and "flips" in table
    report = json.loads(out.read_text())
    assert [(r["population"], r["prior"]) for r in report["rows"]] == [
        ("held_out_real", False), ("held_out_real", True), ("uniform", False), ("uniform", True)]
    for row in report["rows"]:
        for key in ("ranked_first_right", "right_in_top4", "right_in_all", "flips_to_right", "flips_reached",
                    "median_ms", "p95_ms"):
            assert key in row
    assert report["config"]["held_out_clips"] == ["kick", "punch", "walk"]
    assert [r["weight_px"] for r in report["hidden_end_rows"]] == [0.0, 0.25]
    assert all("median_hidden_err_pct" in r for r in report["hidden_end_rows"]) and "hidden" in table
    assert main(["bench", "single", "-n", "0"]) == 2


def test_bad_option_is_a_one_line_error(capsys):
    assert main(["bench", "solver", "-n", "0"]) == 2
    assert "--problems must be at least 1" in capsys.readouterr().err


def test_solve_command_round_trips_a_problem_file(tmp_path, capsys):
    problem = tmp_path / "p.json"
    assert main(["solve", "--seed", "4", "--save-problem", str(problem), "--json", str(tmp_path / "r.json")]) == 0
    out = capsys.readouterr().out
    assert "mean 3D joint error" in out and "l_elbow" in out
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["success"] and report["mean_joint_error_pct_height"] < 1.0
    assert main(["solve", "--problem", str(problem)]) == 0
    problem.write_text("{}")
    assert main(["solve", "--problem", str(problem)]) == 2
    assert "format" in capsys.readouterr().err


def test_the_app_command_knows_when_no_window_can_open():
    from app.cli import display_problem

    def have(name):
        return f"lib{name}.so.0"

    def lack(name):
        return None
    assert display_problem({}, "linux", have).startswith("there is no display")
    assert display_problem({"DISPLAY": ":0"}, "linux", have) is None
    assert "libxcb-cursor0" in display_problem({"DISPLAY": ":0"}, "linux", lack)
    assert display_problem({"WAYLAND_DISPLAY": "wayland-0"}, "linux", lack) is None  # Qt's Wayland plugin
    assert display_problem({"QT_QPA_PLATFORM": "offscreen"}, "linux", lack) is None
    assert display_problem({}, "darwin", lack) is None


def test_the_app_without_a_display_runs_the_demo_instead_or_says_why(tmp_path):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    out = subprocess.run([sys.executable, "-m", "puppetcam", "app"], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "cannot open a window: there is no display" in out.stderr and "headless demo" in out.stderr
    assert (tmp_path / "out" / "demo" / "keyframes.bvh").is_file()
    out = subprocess.run([sys.executable, "-m", "puppetcam", "app", "--video", "cam0.avi"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "cannot open the app's window" in out.stderr and "Traceback" not in out.stderr
