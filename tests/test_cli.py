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
