"""The ranking diagnosis: every combination polished contains what the solver offers; its shares are consistent."""

import puppetcam
from puppetcam.bench.single_why import run


def test_every_combination_holds_what_the_solver_offers():
    summary, rows = run(puppetcam.default_puppet(), "held_out_real", problems=4, seed=3)
    assert summary["problems"] == 4 and summary["median_enumerated"] >= 8
    for r in rows:
        # the solver polishes a subset of the same starts with the same fitter: its right pose is among them
        assert not r["solver_all"] or r["right_in_enumerated"]
        assert not r["solver_first"] or r["solver_top4"]
        assert not r["prior_prefers_wrong"] or r["image_tie"]
