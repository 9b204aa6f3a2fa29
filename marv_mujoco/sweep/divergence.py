"""The report's part for ``compare_backends`` sweeps: where the ideal model stops predicting.

For every pair of numeric grid keys, a divergence map: the worst PoI
divergence (RMS over the run, between the kinematic and the MuJoCo run of a
job) and the worst hitch-angle divergence over the other keys, each cell
marked where it passes its threshold (``POI_LIMIT_M``, ``GAMMA_LIMIT_DEG``)
and where the two runs of a job ended with different statuses. A pair
agrees only with the same status and both divergences within their limits:
a run that ended early is compared over the common span alone, so its small
divergence is no agreement when the other run went on.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .spec import SweepSpec  # noqa: E402
from .stats import groups, value_label  # noqa: E402

POI_LIMIT_M = 0.10      # the PoI's RMS divergence beyond which the ideal model is not a prediction
GAMMA_LIMIT_DEG = 5.0   # the same for the hitch angles' largest divergence
DPI = 130
# (column, label, scale to the unit shown, threshold in that unit)
PANELS = (("poi_divergence_rms_m", "PoI divergence RMS, cm", 100.0, 100.0 * POI_LIMIT_M),
          ("gamma_divergence_max_deg", "hitch-angle divergence max, deg", 1.0, GAMMA_LIMIT_DEG))


def worst_grid(rows: list[dict], k1: str, k2: str, column: str) -> tuple[list, list, np.ndarray]:
    """The largest `column` per (k1, k2) cell over every other key (NaN: no finite value).

    Returns:
        (labels of k1, labels of k2, grid of shape (len k2, len k1)).
    """
    g1, g2 = groups(rows, k1, True), groups(rows, k2, True)
    grid = np.full((len(g2), len(g1)), np.nan)
    for (i, a), (j, b) in itertools.product(enumerate(g2), enumerate(g1)):
        vals = [r.get(column) for r in rows
                if value_label(r[k2]) == a.label and value_label(r[k1]) == b.label]
        vals = [v for v in vals if isinstance(v, (int, float)) and math.isfinite(v)]
        if vals:
            grid[i, j] = max(vals)
    return [g.label for g in g1], [g.label for g in g2], grid


def statuses_differ(row: dict) -> bool:
    """The two runs of a paired row ended differently (e.g. completed against tipped)."""
    return row.get("kinematic_status") != row.get("mujoco_status")


def agrees(row: dict) -> bool:
    """The same status, and the PoI and hitch-angle divergences within their limits."""
    poi, gamma = row.get("poi_divergence_rms_m"), row.get("gamma_divergence_max_deg")
    return (not statuses_differ(row) and isinstance(poi, (int, float)) and poi <= POI_LIMIT_M
            and isinstance(gamma, (int, float)) and gamma <= GAMMA_LIMIT_DEG)


def _map(rows, k1, k2, path: Path) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0))
    differ = worst_grid([{**r, "_differ": float(statuses_differ(r))} for r in rows],
                        k1, k2, "_differ")[2]
    for ax, (column, label, scale, limit) in zip(axes, PANELS, strict=True):
        l1, l2, grid = worst_grid(rows, k1, k2, column)
        grid = grid * scale
        im = ax.imshow(grid, origin="lower", cmap="magma_r", aspect="auto",
                       vmin=0.0, vmax=max(limit * 2.0, np.nanmax(grid, initial=0.0)))
        if min(grid.shape) >= 2 and np.isfinite(grid).all():
            ax.contour(grid, levels=[limit], colors="tab:cyan", linewidths=1.5)
        for i, j in itertools.product(range(grid.shape[0]), range(grid.shape[1])):
            if np.isfinite(grid[i, j]):
                over = grid[i, j] > limit
                mark = (" !" if over else "") + (" \u2260" if differ[i, j] > 0 else "")
                ax.text(j, i, f"{grid[i, j]:.1f}{mark}", ha="center",
                        va="center", fontsize=7, fontweight="bold" if over else "normal",
                        color="white" if grid[i, j] > limit * 1.2 else "black")
        ax.set_xticks(range(len(l1)), l1, fontsize=7)
        ax.set_yticks(range(len(l2)), l2, fontsize=7)
        ax.set_xlabel(k1)
        ax.set_ylabel(k2)
        ax.set_title(f"worst over the other keys; '!' past {limit:g}; "
                     "'\u2260' statuses differ", fontsize=8)
        fig.colorbar(im, ax=ax, label=label)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _fmt(v, scale=1.0, digits=1) -> str:
    return f"{v * scale:.{digits}f}" if isinstance(v, (int, float)) and math.isfinite(v) else ""


def sections(spec: SweepSpec, rows: list[dict], out: Path, table) -> list[str]:
    """The markdown of the divergence part (and its figures, written into `out`).

    Args:
        spec: the sweep (``compare_backends``).
        rows: its rows.
        out: the sweep's folder.
        table: the report's markdown table function (header, lines) -> text.
    """
    numeric = [k for k, v in spec.grid
               if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)]
    same = sum(agrees(r) for r in rows)
    differ = sum(statuses_differ(r) for r in rows)
    md = ["## Ideal kinematics against contact physics", "",
          f"Each job ran on both backends from the same start. {same} of {len(rows)} agree: "
          f"the same status, within {100 * POI_LIMIT_M:g} cm of PoI divergence (RMS) and "
          f"{GAMMA_LIMIT_DEG:g} deg of hitch-angle divergence (max). In {differ} the two runs "
          "ended with different statuses; a run that ended early is compared over the "
          "common span only.", ""]
    for k1, k2 in itertools.combinations(numeric, 2):
        fig = f"divergence_{k1}__{k2}.png".replace("[", "_").replace("]", "_")
        _map(rows, k1, k2, out / fig)
        md += [f"### Divergence over `{k1}` x `{k2}`", "", f"![divergence map]({fig})", ""]
    keys = list(spec.swept_keys)
    lines = [[*(value_label(r.get(k)) for k in keys),
              _fmt(r.get("poi_divergence_rms_m"), 100.0),
              _fmt(r.get("poi_divergence_max_m"), 100.0),
              _fmt(r.get("gamma_divergence_max_deg")),
              _fmt(r.get("mujoco_axle_slip_rms_m_s"), 1000.0),
              _fmt(r.get("kinematic_path_error_rms_m"), 100.0),
              _fmt(r.get("mujoco_path_error_rms_m"), 100.0),
              f"{r.get('kinematic_status', '')} / {r.get('mujoco_status', '')}"]
             for r in sorted(rows, key=lambda r: r["index"])]
    md += ["### Every job", "", table(
        [*keys, "PoI div. RMS, cm", "PoI div. max, cm", "gamma div. max, deg",
         "MuJoCo slip RMS, mm/s", "path error RMS kin., cm", "path error RMS MuJoCo, cm",
         "status kin. / MuJoCo"], lines), ""]
    return md
