"""The jackknife-recovery maps, from the recovery study's results.csv.

    marv-sim study recovery --out runs/sweeps/recovery
    python scripts/recovery_map.py runs/sweeps/recovery \
        [--figure docs/studies/recovery_map.png]

A cell recovers when its run completed and the PoI ended within
``metrics.RECOVERY_TOLERANCE`` of the path (``metrics.recovered``); a cell
that does not either jackknifed (|gamma| > 95 deg) or ended off the path. The
figure draws one map per path and controller, kinematic and MuJoCo side by
side, and the cells where the two backends disagree. The script prints, per
path and controller, the cells that recover on each backend and those where
they differ, as a Markdown table.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from marv_mujoco import metrics
from marv_mujoco.sweep.spec import BASE_KEY

# 0: jackknife, 1: other failure or off the path, 2: recovered
LABELS = ("jackknife", "not recovered", "recovered")


def _gamma(text: str) -> tuple[float, float]:
    g1, g2 = (float(v) for v in text.strip("[]").split(","))
    return g1, g2


def maps(rows):
    """{(path, controller, backend): (g1 values, g2 values, (n, n) codes)}."""
    by = {}
    for r in rows:
        key = (Path(r[BASE_KEY]).stem.removeprefix("open-"), r["controller.kind"],
               r["run.backend"])
        by.setdefault(key, {})[_gamma(r["initial.gamma_deg"])] = \
            2 if metrics.recovered(r) else (0 if r["status"] == "jackknife" else 1)
    out = {}
    for key, cells in by.items():
        g1 = sorted({a for a, _ in cells})
        g2 = sorted({b for _, b in cells})
        grid = np.full((len(g2), len(g1)), -1)
        for (a, b), code in cells.items():
            grid[g2.index(b), g1.index(a)] = code
        out[key] = (np.array(g1), np.array(g2), grid)
    return out


def table(by) -> str:
    lines = ["| path | controller | cells | recover, kinematic | recover, MuJoCo | differ | "
             "jackknife, kinematic | jackknife, MuJoCo |", "|---|---|---|---|---|---|---|---|"]
    for path, ctrl in sorted({(p, c) for p, c, _ in by}):
        k = by.get((path, ctrl, "kinematic"))
        m = by.get((path, ctrl, "mujoco"))
        if k is None or m is None:
            continue
        gk, gm = k[2], m[2]
        lines.append(f"| {path} | {ctrl} | {gk.size} | {np.sum(gk == 2)} | {np.sum(gm == 2)} | "
                     f"{np.sum((gk == 2) != (gm == 2))} | {np.sum(gk == 0)} | {np.sum(gm == 0)} |")
    return "\n".join(lines)


def figure(by, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    combos = sorted({(p, c) for p, c, _ in by})
    fig, axes = plt.subplots(len(combos), 3, figsize=(9.5, 2.9 * len(combos)), squeeze=False)
    cmap = ListedColormap(["#c0392b", "#f0b27a", "#27ae60"])
    for row, (p, c) in enumerate(combos):
        for col, backend in enumerate(("kinematic", "mujoco")):
            g1, g2, grid = by[(p, c, backend)]
            ax = axes[row, col]
            ax.imshow(grid, origin="lower", cmap=cmap, vmin=0, vmax=2,
                      extent=(g1[0] - 9, g1[-1] + 9, g2[0] - 9, g2[-1] + 9))
            ax.set(title=f"{p}, {c}, {backend}", xlabel=r"initial $\gamma_1$ (deg)",
                   ylabel=r"initial $\gamma_2$ (deg)")
        g1, g2, gk = by[(p, c, "kinematic")]
        gm = by[(p, c, "mujoco")][2]
        ax = axes[row, 2]
        ax.imshow(((gk == 2) != (gm == 2)).astype(int), origin="lower", cmap="Greys", vmin=0,
                  vmax=1, extent=(g1[0] - 9, g1[-1] + 9, g2[0] - 9, g2[-1] + 9))
        ax.set(title=f"{p}, {c}: backends differ (black)", xlabel=r"initial $\gamma_1$ (deg)")
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(i)) for i in range(3)]
    fig.legend(handles, LABELS, loc="lower center", ncol=3, frameon=False)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="the study's output folder (results.csv)")
    ap.add_argument("--figure", type=Path, default=None, help="PNG to write")
    args = ap.parse_args()
    with open(args.folder / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    by = maps(rows)
    print(table(by))
    if args.figure:
        figure(by, args.figure)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
