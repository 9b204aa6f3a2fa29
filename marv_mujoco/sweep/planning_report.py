"""The planning study's section of report.md: success, contacts, planning time per cell.

A sweep with a ``map.method`` key (``sweep.mapdraw``) gets one table over the
chain's N, the density and the method: runs, the study's success (completed,
which with a goal means the PoI within ``run.goal_tolerance`` and
``run.goal_heading_tolerance`` of it; every |gamma| under ``GAMMA_LIMIT_DEG``;
no contact), runs with a contact, ``no_plan`` runs, the first plan's time
(median and 95th percentile, s of wall-clock time), replans and the time to
the goal of the successful runs.
"""

from __future__ import annotations

import itertools

import numpy as np

from marv_mujoco.status import RunStatus

from .mapdraw import DENSITY_KEY, METHOD_KEY
from .spec import N_TRAILERS_KEY, SweepSpec

GAMMA_LIMIT_DEG = 90.0  # deg, the study's largest |gamma| of a success


def study_success(row: dict) -> bool:
    """Completed at the goal, every |gamma| under GAMMA_LIMIT_DEG and no contact."""
    gamma = row.get("max_abs_gamma_deg")
    return row.get("status") == RunStatus.COMPLETED.value and not row.get("collision") \
        and gamma is not None and gamma < GAMMA_LIMIT_DEG


def quantiles(values: list[float]) -> str:
    """'median / p95' of a list (blank when empty)."""
    if not values:
        return ""
    return f"{np.median(values):.2f} / {np.percentile(values, 95):.2f}"


def cell(rows: list[dict]) -> dict:
    """The numbers of one cell of the table (rows of one N, density and method)."""
    ok = [r for r in rows if study_success(r)]
    first = [r["planning_time_first_s"] for r in rows
             if r.get("planning_time_first_s") is not None]
    replans = [r["replans"] for r in rows if r.get("replans") is not None]
    return {"runs": len(rows), "success": len(ok),
            "contact": sum(bool(r.get("collision")) for r in rows),
            "no_plan": sum(r.get("status") == RunStatus.NO_PLAN.value for r in rows),
            "planning": quantiles(first),
            "replans": f"{np.mean(replans):.2f}" if replans else "",
            "time_to_goal": f"{np.median([r['sim_time_s'] for r in ok]):.0f}" if ok else ""}


def section(spec: SweepSpec, rows: list[dict], table) -> list[str]:
    """The report's lines (empty where the sweep has no ``map.method`` key).

    Args:
        spec: the sweep.
        rows: its rows.
        table: the report's markdown table writer (header, lines) -> text.
    """
    keys = [k for k in (N_TRAILERS_KEY, DENSITY_KEY, METHOD_KEY) if k in spec.swept_keys]
    if METHOD_KEY not in keys:
        return []
    grid = dict(spec.grid)
    values = [list(grid[k]) if k in grid else sorted({r[k] for r in rows if k in r}, key=str)
              for k in keys]
    lines = []
    for combo in itertools.product(*values):
        sel = [r for r in rows if all(r.get(k) == v for k, v in zip(keys, combo, strict=True))]
        if not sel:
            continue
        c = cell(sel)
        lines.append([str(v) for v in combo] + [
            str(c["runs"]), f"{c['success']} ({100 * c['success'] / c['runs']:.0f} %)",
            str(c["contact"]), str(c["no_plan"]), c["planning"], c["replans"],
            c["time_to_goal"]])
    head = [*keys, "runs", "success", "contact", "no_plan", "first plan, s (median / p95)",
            "replans (mean)", "time to goal, s (median)"]
    return ["## Planning study", "",
            "Success: completed (the PoI at the goal within run.goal_tolerance and "
            f"run.goal_heading_tolerance), every |gamma| < {GAMMA_LIMIT_DEG:g} deg and no "
            "contact. Planning times are wall-clock.", "", table(head, lines), ""]
