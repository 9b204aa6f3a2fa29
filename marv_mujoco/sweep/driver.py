"""Run a sweep end to end: expand, skip what is done, execute, record, report."""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from marv_mujoco import atomic, outdir
from marv_mujoco.status import RunStatus

from . import engines
from .execute import RunContext, run_job
from .jobs import Job, expand
from .results import Journal, to_csv
from .spec import SweepError, SweepSpec


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep invocation did.

    Attributes:
        rows: every row of results.csv, sorted by index.
        executed: runs simulated by this invocation.
        skipped: runs found finished in the journal (resume).
        interrupted: Ctrl-C stopped it; the rows recorded so far are kept.
        wall_time: s of this invocation.
        out: the output folder.
    """

    rows: list[dict]
    executed: int
    skipped: int
    interrupted: bool
    wall_time: float
    out: Path


def _assemble(jobs: list[Job], done: dict[str, dict]) -> list[dict]:
    rows = []
    for job in jobs:
        if job.key in done:
            # Index and swept values come from this sweep file (it may have been reordered).
            rows.append({**done[job.key], "index": job.index, **dict(job.values)})
    return rows


# What a sweep writes into its folder (besides the report's figures).
OUTPUTS = ("journal.jsonl", "results.csv", "report.md", "sweep.toml", "sweep.json")
RUNS = "runs"


def _prepare_folder(spec: SweepSpec, out: Path, force: bool) -> None:
    """Resume this sweep's folder; refuse another's (or other files) unless forced.

    A folder is this sweep's when its ``sweep.json`` names this sweep (or, with
    no ``sweep.json``, when its ``sweep.toml`` is this sweep file, byte for byte). With
    force, another sweep's outputs are removed first, so that none of its
    results or figures are left to be mistaken for this one's.
    """
    files = [p for p in out.iterdir() if p.name != outdir.LOCK_NAME]
    if not files:
        return
    meta = out / "sweep.json"
    try:
        name = json.loads(meta.read_text()).get("name") if meta.is_file() else None
    except (OSError, ValueError, AttributeError):
        name = None
    if name == spec.name:
        return
    copy, source = out / "sweep.toml", Path(spec.source)
    if name is None and copy.is_file() and source.is_file() \
            and copy.read_bytes() == source.read_bytes():
        return  # a folder of this very sweep file, from before sweep.json was written
    from .report import report_figures  # matplotlib: only where a report is involved

    if not force:
        what = f"sweep {name!r}" if name else "files of something else"
        raise SweepError(f"--out = {str(out)!r}: holds {what}, not sweep {spec.name!r}; "
                         "pass --force to replace its outputs, or choose another --out")
    for f in OUTPUTS:
        (out / f).unlink(missing_ok=True)
    for f in report_figures(out):
        f.unlink(missing_ok=True)
    if (out / RUNS).is_dir():
        shutil.rmtree(out / RUNS)


def run_sweep(spec: SweepSpec, out: Path, engine: str = "local", workers: int = 1,
              address: str | None = None, report: bool = True,
              progress: Callable[[int, int], None] | None = None,
              force: bool = False) -> SweepOutcome:
    """Run every job of a sweep not already finished in ``out``.

    Args:
        spec: the sweep.
        out: output folder; rerunning into the same folder resumes.
        engine: ``local`` (process pool; 1 worker: in this process) or ``ray``.
        workers: processes (local) or CPUs of a local Ray cluster.
        address: Ray cluster to join (ray engine only).
        report: also write report.md and its figures.
        progress: called with (finished, total) after each run.
        force: replace the outputs of another sweep in ``out``.

    Returns:
        The outcome; results.csv (and report.md) are written even when interrupted.

    Raises:
        SweepError: unknown engine, Ray missing or unreachable, or ``out`` holding
            another sweep's outputs (without force).
        OSError: the folder cannot be written.
    """
    if engine not in engines.ENGINES:
        raise SweepError(f"--engine = {engine!r}: allowed: " + ", ".join(engines.ENGINES))
    if address is not None and engine != "ray":
        raise SweepError(f"--address = {address!r}: only with --engine ray")
    if engine == "ray":
        engines.import_ray()  # a missing extra is an error before anything is written
        if address:
            engines.check_reachable(address)
    with outdir.claim_folder(Path(out), force, reuse=True) as folder:
        _prepare_folder(spec, folder, force)
        return _run(spec, folder, engine, workers, address, report, progress)


def _run(spec: SweepSpec, out: Path, engine: str, workers: int, address: str | None,
         report: bool, progress: Callable[[int, int], None] | None) -> SweepOutcome:
    t0 = time.perf_counter()
    if Path(spec.source).is_file():
        atomic.write_bytes(out / "sweep.toml", Path(spec.source).read_bytes())
    atomic.write_text(out / "sweep.json", json.dumps({"name": spec.name,
                                                      "source": str(spec.source)}))
    jobs = expand(spec)
    journal = Journal(out / "journal.jsonl")
    done = {k: r for k, r in journal.load().items() if k in {j.key for j in jobs}}
    skipped = len({j.key for j in jobs if j.key in done})
    todo, seen = [], set(done)
    for job in jobs:
        if job.key not in seen:  # identical runs (same scenario and seed) run once
            todo.append(job)
            seen.add(job.key)
    executed = 0

    def sink(row: dict) -> None:
        nonlocal executed
        if row["status"] == RunStatus.INTERRUPTED.value:
            return  # not finished: a rerun does it again
        if row["key"] in done:
            return  # handed over twice around a Ctrl-C
        journal.append(row)
        done[row["key"]] = row
        executed += 1
        if progress is not None:
            progress(len(done), len(seen))

    ctx = RunContext(str(out), spec.keep_outputs, spec.compare_backends)
    interrupted = False
    try:
        if engine == "ray":
            engines.run_ray(todo, ctx, sink, workers, address)
        else:
            engines.run_local(todo, ctx, sink, workers)
    except KeyboardInterrupt:
        interrupted = True
    # The journal is the record: Ctrl-C may land between its write and `done`.
    rows = _assemble(jobs, journal.load())
    atomic.write_text(out / "results.csv", to_csv(rows, spec.swept_keys))
    if report and rows:
        from .report import write_report

        write_report(spec, rows, out)
    return SweepOutcome(rows, executed, skipped, interrupted, time.perf_counter() - t0, out)


__all__ = ["SweepOutcome", "run_sweep", "run_job"]
