"""``puppetcam batch``: replay every session of a folder (or a list) into its own output folder, in parallel."""

from __future__ import annotations

import argparse

from .options import add_replay_arguments, replay_options

DESCRIPTION = """\
Finds the session folders (session.json inside, as 'puppetcam record' writes) in the folders given (searched
below them), in list files (one session folder a line) or given themselves, and replays each like 'puppetcam
replay' with the same options, into its own folder below --out. Runs the takes in local worker processes
(--jobs) or on Dask (--dask), shows one progress bar over the takes' frames and ends with a table: per take its
status, frame-sets, keys, failed frames, mean RMS. All takes of a batch are for one puppet: --puppet for every
take, else the puppet.toml a take carries in its folder (or the bundled mannequin)."""

EPILOG = """\
examples:
  puppetcam batch sessions --out out/batch                     # every session below sessions/, local processes
  puppetcam batch takes.txt --out out/batch --keys every       # the sessions listed in takes.txt, one a line
  puppetcam batch sessions --out out/batch --force             # replay every take again
  puppetcam batch sessions --out out/batch --dask local        # the same on a Dask LocalCluster
  puppetcam batch /mnt/studio/sessions --out /mnt/studio/out --dask tcp://render1:8786 \\
      --worker-out /shared/studio/out                          # workers write straight to shared storage
  puppetcam batch /mnt/studio/sessions --out out/batch --dask tcp://render1:8786
                                                               # outputs sent back and written to --out here

Each take goes to OUT/NAME (NAME: its folder's path below the folder searched), with the files 'puppetcam
replay' writes and batch.json, the marker that says they are complete. A take whose outputs are complete for
the same inputs and options is skipped; a take that fails is reported and the others go on; a failing rerun
never replaces finished outputs. Exit status: 0 when every take is done or skipped, 1 when a take failed, 2 on
bad input. docs/batch.md has the details and the Dask cluster setup."""


class _Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """The description and examples as written, the options with their defaults."""


def register(sub):
    p = sub.add_parser(
        "batch", help="replay every session of a folder or list into its own output folder, in parallel",
        formatter_class=_Formatter, description=DESCRIPTION, epilog=EPILOG)
    p.add_argument("sources", nargs="+", metavar="SESSIONS_DIR_OR_LIST",
                   help="a folder searched for sessions, a session folder, or a text file listing session folders")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder: one folder per take inside (created)")
    g = p.add_argument_group("replay options (as 'puppetcam replay', for every take)")
    add_replay_arguments(g)
    g = p.add_argument_group("batch")
    g.add_argument("--force", action="store_true",
                   help="replay takes whose outputs are complete too (and replace a folder batch did not write)")
    g.add_argument("-j", "--jobs", type=int, default=None, metavar="N",
                   help="takes at once: local worker processes (default: the cores, at most the takes; 1 runs "
                        "them in this process), or with --dask local the LocalCluster's workers")
    g.add_argument("--list", action="store_true", help="only list the takes found and what would be done")
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("Dask (pip install 'puppetcam[dask]')")
    g.add_argument("--dask", metavar="ADDRESS",
                   help="run the takes on Dask: a scheduler's address (tcp://HOST:8786) or 'local' for a "
                        "LocalCluster of --jobs worker processes on this machine. Every worker must see the "
                        "sessions (and --puppet, --colours, --calibration) at the same paths as here")
    g.add_argument("--worker-out", metavar="DIR",
                   help="with --dask: the workers write each take themselves, into this folder: the storage of "
                        "--out as the workers see it (shared storage). Default with a scheduler: each take's files "
                        "are sent back and written into --out here; with 'local': the workers write into --out")
    g.add_argument("--gather", action="store_true",
                   help="with --dask local: send the files back and write them here too (as with a scheduler)")
    g.add_argument("--dask-timeout", type=float, default=5.0, metavar="S",
                   help="seconds to wait for the scheduler to answer before giving up")
    g.add_argument("--retries", type=int, default=2, metavar="N",
                   help="local processes: times a take whose worker process died is run again. Dask: its retries= "
                        "for a task that raised (a take whose worker died is run again by the scheduler itself, up "
                        "to distributed.scheduler.allowed-failures)")
    p.set_defaults(func=run, compiles=True)


def run(args):
    from ..batch import format_summary, plan_batch, run_batch
    from ..pipeline.parallel import cpu_count
    from ..progress import Progress

    options = replay_options(args)
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    if args.retries < 0:
        raise ValueError(f"--retries must be 0 or more, got {args.retries}")
    if args.dask is None and (args.worker_out or args.gather):
        raise ValueError("--worker-out and --gather are for --dask; local processes write into --out")
    if args.worker_out and args.gather:
        raise ValueError("--worker-out (the workers write) and --gather (the files are sent back) exclude each other")
    remote = args.dask is not None and args.dask.strip() != "local"
    gather = args.gather or (remote and not args.worker_out)
    plan = plan_batch(args.sources, args.out, options, force=args.force, worker_out=args.worker_out)
    if args.list:
        print(_listing(plan))
        return 0
    executor = _executor(args, plan, cpu_count())
    print(f"{len(plan.names)} takes: {len(plan.specs)} to replay ({plan.frames} frame-sets), "
          f"{sum(r.status == 'skipped' for r in plan.known)} complete, "
          f"{sum(r.status == 'failed' for r in plan.known)} that cannot be replayed; {_where(args, executor)}",
          flush=True)
    with Progress(plan.frames, desc="batch") as bar:
        bar.enabled = bar.enabled and not args.quiet
        if plan.specs:
            with executor:
                report = run_batch(plan, executor, progress=bar, gather=gather)
        else:
            report = run_batch(plan, executor, progress=bar)
    print(format_summary(report))
    for r in report.failed:
        if r.traceback:  # an unexpected error (a bug): its traceback with -v
            import logging

            logging.getLogger(__name__).info("%s:\n%s", r.name, r.traceback)
    print(f"outputs in {plan.out}")
    return 1 if report.failed else 0


def _executor(args, plan, cores):
    from ..batch.executors import ProcessExecutor, SequentialExecutor

    jobs = args.jobs or max(1, min(cores, len(plan.specs)))
    if args.dask is not None:
        from ..batch.dask_executor import DaskExecutor

        return DaskExecutor(args.dask, jobs=jobs, timeout_s=args.dask_timeout, retries=args.retries,
                            quiet=args.verbose == 0)  # -v shows Dask's own start and stop lines
    if jobs == 1:
        return SequentialExecutor()
    return ProcessExecutor(jobs, retries=args.retries)


def _where(args, executor):
    if args.dask is None:
        return "in this process" if executor.jobs == 1 else f"on {executor.jobs} local worker processes"
    if args.dask.strip() == "local":
        return f"on a Dask LocalCluster of {executor.jobs} workers"
    return f"on the Dask scheduler {args.dask}"


def _listing(plan):
    known = {r.name: r for r in plan.known}
    lines = []
    for name in plan.names:
        r = known.get(name)
        what = f"replay ({plan.reasons.get(name, '')})" if r is None else ("complete, skip" if r.status == "skipped" else f"cannot: {r.error}")
        lines.append(f"{name:<30} {what}")
    return "\n".join(lines)
