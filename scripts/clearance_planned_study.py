"""The clearance-planned study's table per N, from its results.csv and kept runs.

    marv-sim study clearance-planned --workers 1 --keep-outputs \
        --out runs/sweeps/clearance-planned
    python scripts/clearance_planned_study.py runs/sweeps/clearance-planned

The study's bases (``studies/bases/corner-planned-N.toml``) hold two obstacles:
the drawn pillar (``obstacles[0]``) and the wall across the circle's upper half
(``obstacles[1]``). A summary's ``min_hull_obstacle_distance_m`` is the least
over both, so the pillar's own gap is measured here from each kept trajectory
(``clearance.hull_obstacle_gaps``, whose least is the summaries' number).

For each N it prints one Markdown row: runs, the study's success
(``sweep.planning_report.study_success``), runs with a contact, ``no_plan``
runs, runs that replanned, the least hull gap to the pillar (median / min, m),
the least gap to the wall (m), the plan's length (median, m), plans with a cusp
(and the most cusps of one), the first plan's wall-clock time (median / 95th
percentile, s) and the successful runs' median time to the goal (s).
"""

from __future__ import annotations

import argparse
import csv
import tomllib
from pathlib import Path

import numpy as np

from marv_mujoco.clearance import hull_obstacle_gaps
from marv_mujoco.status import RunStatus
from marv_mujoco.sweep.planning_report import quantiles, study_success

PILLAR, WALL = 0, 1  # the bases' obstacle indices

HEAD = ["N", "runs", "success", "contact", "no_plan", "replanned",
        "pillar gap, m (median / min)", "wall gap, m (min)", "plan, m (median)",
        "plans with a cusp (most)", "first plan, s (median / p95)",
        "time to goal, s (median)"]


def _number(text: str) -> float | None:
    """A results.csv cell as a float (None when blank)."""
    return float(text) if text not in ("", "None") else None


def obstacle_gaps(run: Path) -> tuple[int, list[float]]:
    """N and each obstacle's least hull gap over a kept run, m (inf without a step).

    Args:
        run: the run's folder (``scenario.toml``, ``trajectory.npz``).
    """
    n = len(tomllib.loads((run / "scenario.toml").read_text())["marv"]["hitch_offsets"])
    with np.load(run / "trajectory.npz") as z:
        log = {k: z[k] for k in z.files}
    return n, hull_obstacle_gaps(log, n)


def load(out: Path) -> list[dict]:
    """The study's rows, each with ``n``, ``pillar_gap`` and ``wall_gap`` from its kept run.

    Args:
        out: the study's output folder, run with ``--keep-outputs``.
    """
    if not (out / "results.csv").is_file() or not (out / "runs").is_dir():
        raise SystemExit(f"{out}: no results.csv and runs/ here; run the study with "
                         "--keep-outputs --out " + str(out))
    runs = {p.name.split("-", 1)[0]: p for p in (out / "runs").iterdir()}
    rows = []
    with (out / "results.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            run = runs.get(f"{int(row['index']):05d}")
            if run is None:
                raise SystemExit(f"{out}: run {row['index']} was not kept; rerun the study "
                                 "with --keep-outputs")
            n, gaps = obstacle_gaps(run)
            rows.append({**row, "n": n, "pillar_gap": gaps[PILLAR], "wall_gap": gaps[WALL]})
    return rows


def table_row(n: int, rows: list[dict]) -> list[str]:
    """One N's cells (see the module's docstring)."""
    study = [{"status": r["status"], "collision": r["collision"] == "true",
              "max_abs_gamma_deg": _number(r["max_abs_gamma_deg"])} for r in rows]
    ok = [r for r, s in zip(rows, study, strict=True) if study_success(s)]
    planned = [r for r in rows if r["status"] != RunStatus.NO_PLAN.value]
    pillar = [r["pillar_gap"] for r in planned]
    cusps = [int(float(r["plan_cusps"])) for r in planned if _number(r["plan_cusps"]) is not None]
    length = [_number(r["plan_length_m"]) for r in planned]
    first = [_number(r["planning_time_first_s"]) for r in rows
             if _number(r["planning_time_first_s"]) is not None]
    return [str(n), str(len(rows)), f"{len(ok)} / {len(rows)}",
            str(sum(r["collision"] for r in study)),
            str(len(rows) - len(planned)),
            str(sum((_number(r["replans"]) or 0) > 0 for r in rows)),
            f"{np.median(pillar):.2f} / {min(pillar):.3f}" if pillar else "",
            f"{min(r['wall_gap'] for r in planned):.2f}" if planned else "",
            f"{np.median([v for v in length if v is not None]):.1f}" if planned else "",
            f"{sum(c > 0 for c in cusps)} ({max(cusps, default=0)})",
            quantiles(first),
            f"{np.median([float(r['sim_time_s']) for r in ok]):.0f}" if ok else ""]


def main() -> None:
    """Print the table of the study in the given folder."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the study's output folder (--keep-outputs)")
    rows = load(ap.parse_args().out)
    print("| " + " | ".join(HEAD) + " |")
    print("|" + "---|" * len(HEAD))
    for n in sorted({r["n"] for r in rows}):
        print("| " + " | ".join(table_row(n, [r for r in rows if r["n"] == n])) + " |")


if __name__ == "__main__":
    main()
