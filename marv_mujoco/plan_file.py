"""A planned run's plans on disk, ``plans.npz``: written with the run, read back to render it.

Plans differ in size, so each per-sample or per-segment quantity is one flat
array over every plan, and offsets say which rows are whose (plan ``p``'s
samples are rows ``sample_start[p]:sample_start[p + 1]``, its segments
``segment_start[p]:segment_start[p + 1]``, segment ``j``'s points
``point_start[j]:point_start[j + 1]``). Every value comes from the plans
(``planned_run.PlanRecord``); only the offsets are counted here. The keys are
listed in docs/outputs.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from marv_mujoco.controllers import maneuver
from marv_mujoco.log import save_npz
from marv_mujoco.planned_run import PlanRecord
from marv_mujoco.planning.problem import Plan

PLANS_FILE = "plans.npz"


def _offsets(sizes) -> np.ndarray:
    """(len(sizes) + 1,) int64 starts of consecutive blocks of these sizes."""
    return np.concatenate([[0], np.cumsum(np.asarray(list(sizes), np.int64))]).astype(np.int64)


def plan_arrays(records) -> dict[str, np.ndarray]:
    """The arrays of ``plans.npz`` for a run's plans (at least one), in order.

    Args:
        records: ``planned_run.PlanRecord`` s, in version order.

    Returns:
        Per plan: version, t (s), row, why, length (m), cusps, planning_time (s),
        expansions. Per sample (offsets ``sample_start``): s (m), direction
        (+1 / -1), axles (m, world, tractor first), psi (rad), poi (m, world).
        Per segment (offsets ``segment_start``): segment_direction ("forward" /
        "backward"), segment_kind; its reference polyline ``points`` (m, world,
        offsets ``point_start``).
    """
    plans = [r.plan for r in records]
    segments = [seg for p in plans for seg in p.segments]
    return {
        "version": np.array([r.version for r in records], np.int64),
        "t": np.array([r.t for r in records], float),
        "row": np.array([r.row for r in records], np.int64),
        "why": np.array([r.why for r in records], str),
        "length": np.array([p.length for p in plans], float),
        "cusps": np.array([p.cusps for p in plans], np.int64),
        "planning_time": np.array([p.planning_time for p in plans], float),
        "expansions": np.array([p.expansions for p in plans], np.int64),
        "sample_start": _offsets(len(p.s) for p in plans),
        "s": np.concatenate([p.s for p in plans]),
        "direction": np.concatenate([p.direction for p in plans]),
        "axles": np.concatenate([p.axles for p in plans]),
        "psi": np.concatenate([p.psi for p in plans]),
        "poi": np.concatenate([p.poi for p in plans]),
        "segment_start": _offsets(len(p.segments) for p in plans),
        "segment_direction": np.array([seg.direction for seg in segments], str),
        "segment_kind": np.array([seg.kind for seg in segments], str),
        "point_start": _offsets(len(seg.points) for seg in segments),
        "points": np.concatenate([seg.points for seg in segments]),
    }


def save_plans(path, records) -> None:
    """Write a run's plans (at least one) to `path`, atomically (``log.save_npz``)."""
    save_npz(path, plan_arrays(records))


def load_plans(path) -> tuple[PlanRecord, ...]:
    """The plans of ``plans.npz``, as the run made them (``planned_run.PlanRecord`` s).

    Args:
        path: the file.

    Returns:
        The records in version order; each plan's arrays equal the run's bit for bit.
    """
    with np.load(Path(path), allow_pickle=False) as z:
        a = {k: z[k] for k in z.files}
    ss, gs, ps = a["sample_start"], a["segment_start"], a["point_start"]
    segs = [maneuver.Segment(a["points"][ps[j]:ps[j + 1]], str(a["segment_direction"][j]),
                             str(a["segment_kind"][j])) for j in range(len(ps) - 1)]
    out = []
    for p in range(len(a["version"])):
        rows = slice(int(ss[p]), int(ss[p + 1]))
        plan = Plan(tuple(segs[gs[p]:gs[p + 1]]), a["s"][rows], a["direction"][rows],
                    a["axles"][rows], a["psi"][rows], a["poi"][rows],
                    planning_time=float(a["planning_time"][p]),
                    expansions=int(a["expansions"][p]))
        out.append(PlanRecord(int(a["version"][p]), float(a["t"][p]), int(a["row"][p]), plan,
                              str(a["why"][p])))
    return tuple(out)
