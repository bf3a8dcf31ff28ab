"""The batch on a real ``dask.distributed.LocalCluster`` (2 worker processes, one thread each): the outputs are
the sequential replays', byte for byte, written by the workers or gathered back; a worker killed mid-take has its
take run again and the batch completes; a corrupt session among good ones is reported and the rest finish."""

import os

import pytest

distributed = pytest.importorskip("distributed")

import cloudpickle  # noqa: E402  (Dask's own dependency)

import batch_helpers  # noqa: E402
from puppetcam.batch import ReplayOptions, plan_batch, run_batch  # noqa: E402
from puppetcam.batch.dask_executor import DaskExecutor  # noqa: E402

TIMEOUT_S = 120  # for the workers to start on a loaded machine


@pytest.fixture(scope="module")
def client():
    # the workers unpickle the test's task by value: they cannot import this test folder
    cloudpickle.register_pickle_by_value(batch_helpers)
    # the nannies write their workers' variables (MALLOC_TRIM_THRESHOLD_, OMP_NUM_THREADS, ...) into this process:
    # the later tests' subprocesses would inherit them
    environ = dict(os.environ)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       silence_logs=40)
    client = distributed.Client(cluster, timeout=TIMEOUT_S)
    try:
        client.wait_for_workers(2, timeout=TIMEOUT_S)
        yield client
    finally:
        client.close()
        cluster.close()
        cloudpickle.unregister_pickle_by_value(batch_helpers)
        os.environ.clear()
        os.environ.update(environ)


def run(client, sources, out, *, gather=False, task=batch_helpers.run_take):
    plan = plan_batch(sources, out, ReplayOptions(keys="every"))
    bar = batch_helpers.Bar()
    with DaskExecutor(client=client, task=task) as executor:
        report = run_batch(plan, executor, gather=gather, progress=bar)
    assert bar.n == plan.frames and bar.texts[-1].startswith(f"takes {len(plan.names)}/{len(plan.names)}")
    return report


@pytest.mark.parametrize("gather", [False, True], ids=["workers write", "gathered"])
def test_the_outputs_are_the_sequential_replays(client, tiny_takes, replayed, tmp_path, gather):
    report = run(client, [tiny_takes], tmp_path / "out", gather=gather)
    assert [r.status for r in report.results] == ["done"] * 3, [r.error for r in report.results]
    batch_helpers.assert_same_as_replay(tmp_path / "out", replayed)


def test_a_worker_killed_mid_take_has_the_take_run_again(client, tiny_takes, replayed, tmp_path):
    report = run(client, [tiny_takes], tmp_path / "out", task=batch_helpers.crash_once_mid_take)
    assert [r.status for r in report.results] == ["done"] * 3, [r.error for r in report.results]
    assert (tmp_path / "out" / ".crashed-crash").is_file()  # its first attempt did kill its worker
    batch_helpers.assert_same_as_replay(tmp_path / "out", replayed)
    client.wait_for_workers(2, timeout=TIMEOUT_S)  # the nanny restarted it, for the next test


def test_takes_written_where_out_does_not_show_them_are_reported(client, tiny_takes, tmp_path):
    plan = plan_batch([tiny_takes], tmp_path / "out", ReplayOptions(), worker_out=tmp_path / "elsewhere")
    with DaskExecutor(client=client) as executor:
        report = run_batch(plan, executor)
    assert {r.status for r in report.results} == {"failed"}
    assert all("--worker-out" in r.error for r in report.results)
    assert (tmp_path / "elsewhere" / "day2" / "c" / "batch.json").is_file()


def test_the_command_on_its_own_local_cluster(tiny_takes, tmp_path, capsys):
    from puppetcam.cli import main

    assert main(["batch", str(tiny_takes), "--out", str(tmp_path / "out"), "--dask", "local", "-j", "2",
                 "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "Dask LocalCluster of 2 workers" in text and "3 takes: 3 done" in text


def test_a_corrupt_session_among_good_ones_is_reported(client, sessions, tmp_path):
    # a manifest that reads, videos that do not: it fails on the worker, not while planning
    for cam in ("cam0.avi", "cam1.avi"):
        (sessions / "day2" / "c" / cam).write_bytes(b"\x00garbage" * 500)
    report = run(client, [sessions], tmp_path / "out", gather=True)
    status = {r.name: r for r in report.results}
    assert status["a"].status == status["crash"].status == "done"
    assert status["day2/c"].status == "failed" and "cam0.avi" in status["day2/c"].error
    assert not (tmp_path / "out" / "day2" / "c").exists()


def test_our_local_cluster_runs_its_workers_with_the_usual_allocator_and_without_the_profiler(monkeypatch):
    import dask

    # a nanny also sets its workers' variables in its own process (the fixture's cluster did it in this one), and
    # a variable this process has wins over the configuration: as for a process started without it
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    before = dict(os.environ)
    with DaskExecutor("local", jobs=1, timeout_s=TIMEOUT_S) as executor:
        seen = executor.client.run(lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                            os.environ.get("OMP_NUM_THREADS"),
                                            dask.config.get("distributed.worker.profile.enabled"),
                                            dask.config.get("distributed.admin.tick.interval")))
        assert dict(os.environ) == before  # the nanny's variables went to its worker, not into this process
    assert list(seen.values()) == [(None, "1", False, "1s")]  # Dask's default would give the workers "65536"
    assert dict(os.environ) == before
    # this process's own configuration is as it was
    assert dask.config.get("distributed.worker.profile.enabled") is True
    assert dask.config.get("distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_") == 65536
