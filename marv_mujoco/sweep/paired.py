"""One job on both backends from the same start: the ideal model's prediction error.

With ``[sweep] compare_backends = true`` each job runs its scenario on the
kinematic backend (the paper's ideal model) and on MuJoCo, and its row
carries each backend's own numbers (``kinematic_*``, ``mujoco_*``) beside
how far the two trajectories part: the PoI's distance between the runs
(``poi_divergence_rms_m``, ``poi_divergence_max_m``, over their common time
span) and the largest hitch-angle difference (``gamma_divergence_max_deg``).
The row's status is the worse of the two runs' (``status.exit_code``; on a
tie the physics run's), and its reason names the backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from marv_mujoco import scenario as scn
from marv_mujoco.compare import BACKENDS, common_span, poi_difference
from marv_mujoco.status import RunStatus, exit_code

# Each backend's columns in a paired row, from its summary.
PER_BACKEND = ("path_error_rms_m", "max_abs_gamma_deg", "laps", "path_progress_m")


def gamma_divergence_deg(a: dict, b: dict) -> float:
    """Largest |gamma_a - gamma_b| over the common span and every hitch, deg (NaN: none).

    Args:
        a: trajectory arrays of one run (``t``, ``gamma``).
        b: trajectory arrays of the other; interpolated onto a's instants.
    """
    if not (len(a["t"]) and len(b["t"])) or a["gamma"].shape[1] == 0:
        return math.nan
    _t, mine, other = common_span(a, b, "gamma", range(a["gamma"].shape[1]))
    return float(np.degrees(np.abs(mine - other).max()))


def slip_rms(log: dict) -> float:
    """The worst axle's RMS lateral slip, m/s (0 where the backend logs none)."""
    s = np.asarray(log.get("axle_lateral_slip", np.zeros((0, 1))), float)
    return float(np.sqrt(np.mean(s ** 2, axis=0)).max()) if len(s) else 0.0


@dataclass(frozen=True)
class Pair:
    """Both runs of one job, reduced.

    Attributes:
        metrics: the row's columns (per-backend numbers and the divergence).
        status: the worse run's status value.
        reason: its reason, prefixed with its backend.
        ends: (summary, status value) of each run that finished, kinematic first.
    """

    metrics: dict[str, Any]
    status: str
    reason: str
    ends: tuple[tuple[dict, str], ...] = ()


def run_pair(sc: scn.Scenario, out: Path | None = None) -> Pair:
    """Run `sc` on both backends and reduce the pair to one row's metrics.

    Args:
        sc: the scenario (its run.backend is ignored).
        out: where to write each run's outputs (``out/<backend>``); None: nowhere.

    Returns:
        The pair; an interrupted run ends it at once (a rerun redoes the job).
    """
    from marv_mujoco.metrics import run_summary, scalars
    from marv_mujoco.outputs import write_run
    from marv_mujoco.runner import simulate

    logs, row, ends, done = {}, {}, [], []
    for backend in BACKENDS:
        sb = scn.with_run(sc, "compare_backends", backend=backend)
        result = simulate(sb)
        if result.status == RunStatus.INTERRUPTED:  # the row is redone by a rerun
            return Pair(row, result.status.value, f"{backend}: {result.reason}")
        summary = run_summary(result, sb) if out is None else \
            write_run(result, sb, out / backend, plots=False)
        logs[backend] = result.log.arrays()
        done.append((summary, result.status.value))
        row[f"{backend}_status"] = result.status.value
        numbers = scalars(summary)
        for key in PER_BACKEND:
            row[f"{backend}_{key}"] = numbers.get(key)
        row[f"{backend}_axle_slip_rms_m_s"] = slip_rms(logs[backend])
        ends.append((int(exit_code(result.status)), backend == "mujoco", backend, result))
    d = poi_difference(logs["kinematic"], logs["mujoco"])
    row.update(poi_divergence_rms_m=d["rms_m"], poi_divergence_max_m=d["max_m"],
               gamma_divergence_max_deg=gamma_divergence_deg(logs["kinematic"], logs["mujoco"]),
               common_span_s=d["common_span_s"])
    *_, backend, worst = max(ends, key=lambda e: e[:2])
    reason = "both completed" if worst.status == RunStatus.COMPLETED else \
        f"{backend}: {worst.reason}"
    return Pair(row, worst.status.value, reason, tuple(done))
