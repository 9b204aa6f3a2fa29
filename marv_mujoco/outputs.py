"""Write a run's outputs: trajectory.npz, plans.npz, summary.json, scenario.toml, figures.

This module computes nothing: the summary comes from ``metrics.run_summary``.
"""

from __future__ import annotations

import math
from pathlib import Path

from marv_mujoco import atomic
from marv_mujoco import scenario as scn
from marv_mujoco.controllers.avoidance import influence_radius
from marv_mujoco.controllers.paths import path_polyline
from marv_mujoco.jsonio import json_text
from marv_mujoco.log import save_npz
from marv_mujoco.metrics import as_run, run_summary
from marv_mujoco.plan_file import PLANS_FILE, save_plans
from marv_mujoco.status import RunStatus

# Files a run may write besides summary.json (figure names come from plots).
_MODEL = "model.xml"
FIGURE_GLOB = "fig3?_*.png"


def write_run(result, sc, out_dir: Path, plots: bool = True) -> dict:
    """Write everything a run produced into out_dir (created if needed).

    A planned run's plans go to plans.npz (``plan_file``; an earlier run's is
    removed when this one made none). Every file is written atomically
    (``marv_mujoco.atomic``) and summary.json
    comes last: its presence marks a complete set of outputs, so a stale
    summary.json of an earlier run in the folder is removed first. A Ctrl-C
    while the figures are drawn stops the figures only: the summary still
    gets written, with status "interrupted" and the figures that were done.

    Args:
        result: runner.RunResult.
        sc: the scenario that was run.
        out_dir: output folder.
        plots: also write the Figure-3 PNGs.

    Returns:
        The summary dict written to summary.json.

    Raises:
        KeyboardInterrupt: when interrupted before the trajectory, scenario
            and model were written (no summary.json is written then).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").unlink(missing_ok=True)
    arrays = result.log.arrays()
    plans = tuple(getattr(result, "plans", ()))
    path = as_run(sc, plans).path_geometry  # a planned run's last plan
    summary = run_summary(result, sc, arrays)
    save_npz(out_dir / "trajectory.npz", arrays)
    if plans:
        save_plans(out_dir / PLANS_FILE, plans)
    else:
        (out_dir / PLANS_FILE).unlink(missing_ok=True)  # an earlier planned run's
    if hasattr(result.backend, "save_model"):
        result.backend.save_model(out_dir / _MODEL)
    else:
        (out_dir / _MODEL).unlink(missing_ok=True)  # an earlier MuJoCo run's, not this one's
    atomic.write_text(out_dir / "scenario.toml", scn.dumps(sc))
    done: list[Path] = []
    if plots and len(arrays["t"]):
        try:
            from marv_mujoco.plots import write_figures  # a Ctrl-C may land in the import too

            write_figures(arrays, out_dir, path_xy=path_polyline(path),
                          geometry=sc.controller.geometry,
                          influence_radius=influence_radius(sc.controller.potential),
                          jackknife_limit_deg=math.degrees(sc.run.jackknife_limit),
                          title=sc.run.name, written=done, terrain=sc.terrain,
                          plans=[r.plan for r in plans])
        except KeyboardInterrupt:
            summary["status"] = RunStatus.INTERRUPTED.value
            summary["reason"] = f"{summary['reason']}; interrupted while drawing the figures"
    summary["figures"] = [p.name for p in done]
    # Figures that an earlier run left and this one did not draw describe another run.
    for old in out_dir.glob(FIGURE_GLOB):
        if old.name not in summary["figures"]:
            old.unlink(missing_ok=True)
    atomic.write_text(out_dir / "summary.json", json_text(summary))
    return summary
