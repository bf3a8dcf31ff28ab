"""One camera: ranked distinct hypotheses instead of a silent pick."""

import numpy as np

from puppetcam.solve import SolverOptions, solve
from puppetcam.synth.problems import make_problem

from solve_helpers import max_error_pct


def test_hypotheses_are_distinct_ranked_and_fit_the_image(puppet):
    rng = np.random.default_rng(21)
    for _ in range(5):
        pr = make_problem(puppet, rng, n_cameras=1)
        result = solve(puppet, pr.points_px, pr.cameras)
        hyps = result.hypotheses
        assert result and 2 <= len(hyps) <= SolverOptions().n_hypotheses
        assert "hypotheses" in result.message
        for h in hyps:
            assert h.rms_px < 1.5  # mirror twins fit the image equally well
        for a in range(len(hyps)):
            for b in range(a):
                assert max_error_pct(puppet, hyps[a].pose, hyps[b].pose) > 2.0


def test_truth_is_among_the_hypotheses(puppet):
    """Every limb's depth choice is enumerated: with enough hypotheses kept the truth is always there (up to
    the 2 %-of-height resolution below which two hypotheses count as the same)."""
    rng = np.random.default_rng(5)
    found = 0
    n = 12
    for _ in range(n):
        pr = make_problem(puppet, rng, n_cameras=1, noise_px=0.0)
        result = solve(puppet, pr.points_px, pr.cameras, options=SolverOptions(n_hypotheses=256))
        found += min(max_error_pct(puppet, h.pose, pr.pose) for h in result.hypotheses) < 2.0
    assert found == n


def test_too_few_torso_markers(puppet, rng):
    pr = make_problem(puppet, rng, n_cameras=1)
    pts = pr.points_px.copy()
    for name in ("pelvis", "chest", "head", "l_hip"):
        pts[0, puppet.marker_names.index(name)] = np.nan
    result = solve(puppet, pts, pr.cameras)
    assert not result and "torso markers" in result.message
