"""Run one job and reduce it to a results row (this is what a worker executes)."""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from marv_mujoco import scenario as scn
from marv_mujoco.status import RunStatus

from .jobs import Job
from .paired import Pair, run_pair

PLANNING_TIMES = ("planning_time_first_s", "planning_time_total_s")  # s, summary keys


@dataclass(frozen=True)
class RunContext:
    """What every job of a sweep shares.

    Attributes:
        out_root: the sweep's output folder (per-run folders go under runs/).
        keep_outputs: write each run's trajectory and summary.
        compare_backends: run each job on both backends (``paired.run_pair``).
    """

    out_root: str
    keep_outputs: bool = False
    compare_backends: bool = False


def outcome(summary: dict, status: str, closed_path: bool) -> dict[str, bool]:
    """A run's outcome columns; ``success`` is the run's status, as the CLI's exit is.

    - ``success``: the status is ``completed`` (no jackknife, divergence, collision
      or stall; ``judge.py`` decides, on either backend);
    - ``collision``: a vehicle touched an obstacle at some point (the status, or
      MuJoCo's contact episodes where a run went on past a contact);
    - ``lap_completed``: at least one lap of a closed path (an open path: the
      PoI reached its end, or the run completed).
    """
    laps = summary.get("laps")
    lap = (laps is not None and laps >= 1.0) if closed_path else status == RunStatus.COMPLETED.value
    collision = status == RunStatus.COLLISION.value or summary.get("collisions", 0) > 0 \
        or "collision:" in str(summary.get("reason", ""))
    return {"lap_completed": lap, "collision": collision,
            "success": status == RunStatus.COMPLETED.value}


def paired_outcome(pair: Pair, closed_path: bool) -> dict[str, bool]:
    """A pair's outcome: a success and a lap when both runs have them, a collision if either."""
    each = [outcome(summary, status, closed_path) for summary, status in pair.ends]
    if len(each) < 2:   # interrupted: the row is not kept
        return {}
    return {"lap_completed": all(o["lap_completed"] for o in each),
            "collision": any(o["collision"] for o in each),
            "success": all(o["success"] for o in each)}


def run_job(job: Job, ctx: RunContext) -> dict[str, Any]:
    """Simulate one job; never raises for the run's own failures.

    Args:
        job: the job (its scenario document and seed).
        ctx: the sweep's shared settings.

    Returns:
        The row: index, key, seed, backend, metrics, outcome, status, reason and
        wall_time_s. An exception inside the run gives status ``error`` with the
        exception and where it was raised as the reason.
    """
    from marv_mujoco.metrics import run_summary, scalars
    from marv_mujoco.outputs import write_run
    from marv_mujoco.runner import simulate

    t0 = time.perf_counter()
    head = {"index": job.index, "key": job.key, "seed": job.seed}
    if job.doc is None:
        return {**head, "backend": None, "status": RunStatus.INVALID.value, "reason": job.invalid,
                "wall_time_s": 0.0}
    sc = None
    try:
        sc = scn.parse(job.doc, f"run {job.index}")
        if ctx.compare_backends:
            kept = Path(ctx.out_root) / "runs" / run_folder(job) if ctx.keep_outputs else None
            pair = run_pair(sc, kept)
            return {**head, "backend": "both", **pair.metrics,
                    **paired_outcome(pair, sc.path_geometry.closed), "status": pair.status,
                    "reason": pair.reason, "wall_time_s": time.perf_counter() - t0}
        result = simulate(sc)
        if ctx.keep_outputs:
            summary = write_run(result, sc, Path(ctx.out_root) / "runs" / run_folder(job),
                                plots=False)
        else:
            summary = run_summary(result, sc)
    except Exception as exc:  # a failed run is a row, never the end of the sweep
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return {**head, "backend": sc.run.backend if sc else None,
                "status": RunStatus.ERROR.value,
                "reason": f"{type(exc).__name__}: {exc} (at {Path(where.filename).name}:"
                          f"{where.lineno})", "wall_time_s": time.perf_counter() - t0}
    row = {**head, "backend": sc.run.backend, **scalars(summary)}
    # A planned run's planner times: wall-clock, like wall_time_s, so they vary between reruns.
    row.update({k: summary[k] for k in PLANNING_TIMES if summary.get(k) is not None})
    # An open path has an end, not laps, whatever its length (a finite one is not closed).
    row.update(outcome(summary, result.status.value, sc.path_geometry.closed))
    row.update(status=result.status.value, reason=result.reason,
               wall_time_s=time.perf_counter() - t0)
    return row


def run_folder(job: Job) -> str:
    """Folder name of a job's kept outputs."""
    return f"{job.index:05d}-{job.key}"
