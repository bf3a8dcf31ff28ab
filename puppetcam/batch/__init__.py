"""Batch replay: every session of a folder (or a list) replayed into its own output folder, on local processes
or a Dask cluster, resumable (complete takes are skipped) and atomic per take (a failing rerun never replaces
finished outputs). ``puppetcam batch`` is the command; docs/batch.md describes it. From Python::

    from puppetcam.batch import ProcessExecutor, ReplayOptions, format_summary, plan_batch, run_batch

    plan = plan_batch(["sessions"], "out/batch", ReplayOptions(keys="every"))
    with ProcessExecutor(jobs=2) as executor:
        print(format_summary(run_batch(plan, executor)))
"""

from .executors import ProcessExecutor, SequentialExecutor
from .find import Take, find_takes
from .run import BatchPlan, BatchReport, format_summary, plan_batch, run_batch
from .spec import ReplayOptions, TakeResult, TakeSpec
from .take import run_take

__all__ = ["BatchPlan", "BatchReport", "ProcessExecutor", "ReplayOptions", "SequentialExecutor", "Take",
           "TakeResult", "TakeSpec", "find_takes", "format_summary", "plan_batch", "run_batch", "run_take"]
