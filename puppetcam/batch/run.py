"""A batch from start to end: plan it (find the takes, check the inputs and ``--out``, skip complete takes), run
the rest on an executor with one progress bar over the frames, and sum it up in a table."""

from __future__ import annotations

import math
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..capture.session import load_session
from ..fields import error_line
from .find import find_takes, puppet_of_takes
from .marker import MARKER_NAME, check_complete, inputs_fingerprint
from .spec import ReplayOptions, TakeResult, TakeSpec
from .take import place_gathered, skipped_result


@dataclass(frozen=True)
class BatchPlan:
    """out : the output folder (absolute); specs : the takes to run, in order; known : the results known
    without running (skipped: complete; failed: a session that does not load, a folder that is not ours);
    names : every take, in order; sets : {name: frame-sets its session lists} of the takes to run; reasons :
    {name: why it runs} of the takes to run ("not replayed yet", "replayed with other inputs (options changed)")."""

    out: Path
    specs: tuple
    known: tuple
    names: tuple
    sets: dict
    worker_out: Path | None = None
    reasons: dict = field(default_factory=dict)

    @property
    def frames(self):
        """The frame-sets of the takes to run: the progress bar's total."""
        return sum(self.sets.values())


@dataclass(frozen=True)
class BatchReport:
    results: tuple
    seconds: float

    def count(self, status):
        return sum(r.status == status for r in self.results)

    @property
    def failed(self):
        return tuple(r for r in self.results if r.status == "failed")


def check_writable(out: Path):
    """Create ``out`` and write a file into it, or ValueError saying it cannot be written."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".puppetcam-write-check-"):
            pass
    except OSError as exc:
        raise ValueError(f"--out {out}: cannot write there ({exc.strerror or exc}); choose a folder you can write "
                         "to") from None


def plan_batch(sources, out, options: ReplayOptions = ReplayOptions(), *, force=False, worker_out=None) -> BatchPlan:
    """Find the takes of ``sources`` (:func:`~puppetcam.batch.find.find_takes`) and decide what to run.

    A take is skipped when its folder below ``out`` holds complete outputs of the same inputs (its
    ``batch.json`` agrees), unless ``force``. ``worker_out``: where the workers write the takes (the same
    storage as ``out``, as the workers see it); default ``out``.

    Raises
    ------
    ValueError
        Bad options, an output folder that cannot be written, no sessions, takes for different puppets, colour
        profiles that do not read.
    """
    from ..model import default_puppet_path

    options.check()
    out = Path(out).expanduser().resolve()
    check_writable(out)
    takes = find_takes(sources, exclude=[out] + ([Path(worker_out)] if worker_out is not None else []))
    puppets = puppet_of_takes(takes, default_puppet_path(), given=options.puppet)
    options.load(next(iter(puppets.values())))  # the profiles and export names, before any take runs
    specs, known, sets, reasons = [], [], {}, {}
    for take in takes:
        final = out / take.name
        target = (Path(worker_out) if worker_out is not None else out) / take.name
        spec = TakeSpec(take.name, str(take.session), str(puppets[take.name]), str(target), options)
        try:
            listed = load_session(take.session).sets
        except (OSError, ValueError) as exc:
            known.append(TakeResult(take.name, "failed", out_dir=str(final), error=error_line(exc)))
            continue
        complete, why, doc = check_complete(final, inputs_fingerprint(spec))
        if complete and not force:
            known.append(skipped_result(take.name, final, doc))
        elif final.exists() and not (final / MARKER_NAME).exists() and any(final.iterdir()) and not force:
            known.append(TakeResult(take.name, "failed", out_dir=str(final),
                                    error=f"{final} holds files puppetcam batch did not write (no {MARKER_NAME}): "
                                          "move them away, or give --force to replace the folder"))
        else:
            specs.append(spec)
            sets[take.name] = listed
            reasons[take.name] = "--force" if complete else why
    return BatchPlan(out, tuple(specs), tuple(known), tuple(t.name for t in takes), sets,
                     None if worker_out is None else Path(worker_out), reasons)


def run_batch(plan: BatchPlan, executor, *, progress=None, gather=False, on_result=None) -> BatchReport:
    """Run the plan's takes on ``executor`` (entered); ``progress`` (a :class:`~puppetcam.progress.Progress`
    over ``plan.frames``) advances with every frame-set, its text counts the takes. ``gather``: the workers send
    the files back and they are written into ``plan.out`` here. ``on_result(result)`` is called as each take
    ends. Returns the report with every take of the plan, in the plan's order."""
    start = time.perf_counter()
    results = {r.name: r for r in plan.known}
    seen = {}
    lock = threading.Lock()
    total = len(plan.names)

    def postfix():
        failed = sum(r.status == "failed" for r in results.values())
        return f"takes {len(results)}/{total}" + (f", {failed} failed" if failed else "")

    def advance(name, count):  # (under the lock)
        step = count - seen.get(name, 0)
        if step > 0:  # a retried take counts from 0 again: only new frames move the bar
            seen[name] = count
            if progress is not None:
                progress.update(step, postfix=postfix())

    def frames(name, count):
        with lock:
            if name not in results:  # (a worker's last count may come after its take's result)
                advance(name, count)

    def finished(result):
        result = _settle(plan, result, gather)
        with lock:
            results[result.name] = result
            advance(result.name, plan.sets.get(result.name, 0))  # its share of the bar, also for a short take
            if progress is not None:
                progress.update(0, postfix=postfix())
        if on_result is not None:
            on_result(result)

    if progress is not None:
        progress.update(0, postfix=postfix())
    if plan.specs:
        executor.run(plan.specs, frames, finished, gather=gather)
    return BatchReport(tuple(results[n] for n in plan.names), time.perf_counter() - start)


def _settle(plan, result, gather):
    """A take's result once its outputs are in ``--out``: gathered files written, a worker's writes checked."""
    final = plan.out / result.name
    if result.status != "done":
        return result.replace(files={})
    if gather:
        try:
            return place_gathered(result, final)
        except OSError as exc:
            return result.replace(status="failed", files={}, error=f"could not write its outputs into {final}: {exc}")
    if not (final / MARKER_NAME).is_file():
        return result.replace(status="failed", error=f"the worker wrote it to {result.out_dir}, which is not {final} "
                                                     "here: --worker-out must be the storage of --out as the "
                                                     "workers see it")
    return result


# --- the summary table ---------------------------------------------------------------------------------------

def format_summary(report: BatchReport) -> str:
    """The batch as a table: per take its status, frame-sets, keys, failed frames, mean RMS and time, a total
    line; then why each failed take failed and what the others had to work around."""
    rows = report.results
    width = max([4] + [len(r.name) for r in rows])
    head = f"{'take':<{width}}  {'status':<8}{'frames':>7}{'keys':>6}{'failed':>8}{'rms px':>8}{'seconds':>9}"
    lines = [head, "-" * len(head)]
    for r in rows:
        rms = "" if math.isnan(r.mean_rms_px) else f"{r.mean_rms_px:.3f}"
        secs = f"{r.seconds:.1f}" if r.status != "skipped" else ""
        flag = "*" if r.warnings else ""
        lines.append(f"{r.name:<{width}}  {r.status + flag:<8}{r.frames:>7}{r.keys:>6}{r.failed_frames:>8}{rms:>8}"
                     f"{secs:>9}")
    lines.append("-" * len(head))
    counts = ", ".join(f"{report.count(s)} {s}" for s in ("done", "skipped", "failed") if report.count(s))
    lines.append(f"{'total':<{width}}  {len(rows):<8}{sum(r.frames for r in rows):>7}{sum(r.keys for r in rows):>6}"
                 f"{sum(r.failed_frames for r in rows):>8}{'':>8}{report.seconds:>9.1f}")
    lines.append(f"{len(rows)} takes: {counts or 'none'}")
    failed = report.failed
    if failed:
        lines.append("")
        lines.append("failed takes (their earlier outputs, if any, are untouched):")
        lines += [f"  {r.name}: {r.error}" for r in failed]
    warned = [r for r in rows if r.warnings]
    if warned:
        lines.append("")
        lines.append("* warnings:")
        lines += [f"  {r.name}: {w}" for r in warned for w in r.warnings]
    return "\n".join(lines)
