"""The batch benchmark's scaling model (list scheduling of measured take costs) and its table."""

import pytest

from puppetcam.bench.batch import format_table, scaling_table, simulate


def test_list_scheduling_makespans():
    assert simulate([1.0] * 4, 1) == pytest.approx(4.0)
    assert simulate([1.0] * 4, 2) == pytest.approx(2.0)
    assert simulate([1.0] * 4, 2, overhead_s=0.1) == pytest.approx(2.2)
    assert simulate([3.0, 1.0, 1.0, 1.0], 2) == pytest.approx(3.0)  # the long take on one worker, the rest on the other
    # more workers than takes: the longest take; a slow scheduler: the last take starts at its turn
    assert simulate([1.0, 2.0], 64) == pytest.approx(2.0)
    assert simulate([1.0] * 10, 64, dispatch_s=0.5) == pytest.approx(9 * 0.5 + 1.0)
    with pytest.raises(ValueError, match="workers"):
        simulate([1.0], 0)


def test_the_scaling_table_never_beats_the_workers():
    rows = scaling_table([0.7, 0.65, 0.72], overhead_s=0.005, dispatch_s=0.001, workers=(1, 2, 8, 64),
                         sizes=(8, 64))
    assert [r["workers"] for r in rows] == [1, 2, 8, 64]
    for n in ("8", "64"):
        speedups = [r[n]["speedup"] for r in rows]
        assert speedups[0] == pytest.approx(1.0)
        assert all(b >= a - 1e-9 for a, b in zip(speedups, speedups[1:]))
        assert all(s <= r["workers"] + 1e-9 for s, r in zip(speedups, rows))
    assert rows[-1]["8"]["speedup"] <= 8.0  # 8 takes keep at most 8 workers busy


def test_the_table_names_every_executor_and_the_targets():
    row = {"startup_s": 0.5, "cold_round_s": 9.0, "median_s": 3.0, "frame_sets_per_s": 200.0, "rounds_s": []}
    report = {"config": {"takes": 8, "samples": ["keyframes", "walk"], "jobs": 2, "rounds": 3, "frame_sets": 704},
              "rows": [{**row, "executor": "sequential", "workers": 1, "speedup": 1.0, "target": None},
                       {**row, "executor": "processes", "workers": 2, "speedup": 1.9, "target": 1.8},
                       {**row, "executor": "dask", "workers": 2, "speedup": 1.6, "target": 1.7}],
              "take_seconds": {"take01": 0.7, "take02": 0.66},
              "dask_overhead": {"round_trip_s": 0.004, "dispatch_s": 0.001},
              "scaling": {"model": "list scheduling", "rows": scaling_table([0.7, 0.66], overhead_s=0.004,
                                                                             dispatch_s=0.001)}}
    text = format_table(report)
    assert "local processes (2)" in text and "1.90x" in text and ">= 1.8x met" in text
    assert "Dask LocalCluster (2)" in text and ">= 1.7x NOT met" in text
    assert "64 takes" in text and "within one take" not in text  # --within-rounds 0: no such part


def test_the_within_take_part_follows_with_its_target(monkeypatch):
    from puppetcam.bench import within_take

    monkeypatch.setattr(within_take, "format_table", lambda report: f"the within-take table of {report['session']}")
    report = {"config": {"takes": 1, "samples": ["walk"], "jobs": 2, "rounds": 2, "frame_sets": 86},
              "rows": [], "take_seconds": {"take01": 0.7}, "within_take": {"session": "walk"}}
    text = format_table(report)
    assert "within one take" in text and ">= 1.6x" in text and "the within-take table of walk" in text


def test_the_benchmark_runs_every_executor_beside_its_own_sequential_rounds():
    pytest.importorskip("distributed")
    from puppetcam.bench.batch import run

    report = run(takes=2, jobs=2, rounds=2, progress=False, within_rounds=0)
    rows = {r["executor"]: r for r in report["rows"]}
    assert list(rows) == ["sequential", "processes", "dask"]
    assert report["config"]["frame_sets"] == 176  # keyframes (90) and walk (86)
    for r in rows.values():
        assert len(r["rounds_s"]) == 2 and r["median_s"] == r["rounds_s"][1] and r["speedup"] > 0
        assert r["take_cpu_s"] > 0 and r["frame_sets_per_s"] == pytest.approx(176 / r["median_s"])
    assert rows["sequential"]["speedup"] == 1.0
    # each ratio over the sequential round beside the executor's own (one warm round each here)
    seq, procs, dask = rows["sequential"], rows["processes"], rows["dask"]
    assert procs["speedup"] == pytest.approx(seq["rounds_s"][1] / procs["rounds_s"][1])
    assert dask["speedup"] == pytest.approx(dask["sequential_median_s"] / dask["median_s"])
    assert report["dask_overhead"]["round_trip_s"] > 0 and len(report["scaling"]["rows"]) == 7
    assert "beside its own" in format_table(report)
