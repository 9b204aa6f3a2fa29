"""The controllers study's table, from its results.csv.

    marv-sim study controllers --out runs/sweeps/controllers
    python scripts/controllers_study.py runs/sweeps/controllers

One Markdown row per path, controller and backend: successes, the jackknife
rate, the path error (RMS over the run, and the mean final error), the worst
|gamma|, and the command effort, the RMS of the tractor's yaw-rate command.
For parking also the goal errors.
"""

from __future__ import annotations

import argparse
import csv
import statistics
from pathlib import Path

from marv_mujoco.sweep.spec import BASE_KEY


def _f(v):
    return None if v in ("", "None", "nan") else float(v)


def _mean(rows, key):
    vals = [_f(r[key]) for r in rows if _f(r.get(key, "")) is not None]
    return statistics.mean(vals) if vals else float("nan")


def table(rows) -> str:
    by = {}
    for r in rows:
        path = Path(r[BASE_KEY]).stem.removeprefix("open-")
        by.setdefault((path, r["controller.kind"], r["run.backend"]), []).append(r)
    lines = ["| path | controller | backend | success | jackknife | path error RMS (m) | "
             "final path error (m) | max \\|gamma\\| (deg) | yaw-rate command RMS (rad/s) | "
             "goal error (m, rad) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for (path, ctrl, backend), rs in sorted(by.items()):
        n = len(rs)
        ok = sum(r["success"] == "true" for r in rs)
        jk = sum(r["status"] == "jackknife" for r in rs)
        goal = ""
        if any(r.get("goal_position_error_m") for r in rs):
            goal = f"{_mean(rs, 'goal_position_error_m'):.3f}, " \
                   f"{_mean(rs, 'goal_heading_error_rad'):.3f}"
        lines.append(f"| {path} | {ctrl} | {backend} | {ok}/{n} | {jk}/{n} | "
                     f"{_mean(rs, 'path_error_rms_m'):.4f} | "
                     f"{_mean(rs, 'path_error_final_m'):.4f} | "
                     f"{max(_f(r['max_abs_gamma_deg']) for r in rs):.1f} | "
                     f"{_mean(rs, 'tractor_rate_command_rms_rad_s'):.3f} | {goal} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="the study's output folder (results.csv)")
    args = ap.parse_args()
    with open(args.folder / "results.csv", newline="") as f:
        print(table(list(csv.DictReader(f))))


if __name__ == "__main__":
    main()
