"""The perception study's table and figure, from its results.csv.

    marv-sim study perception --out runs/sweeps/perception
    python scripts/perception_study.py runs/sweeps/perception \
        [--figure docs/studies/perception_lead.png]

For each place of the UAV (alpha offset, beta at rho = 1.5 m) it pairs every
perceived run with the oracle run of the same draw and prints one Markdown
row: the UAV's lead ahead of the PoI along the direction of travel
(rho cos beta cos alpha, negative behind) and its offset to the side
(rho cos beta sin alpha), success and collisions of each, the paired
difference of the smallest PoI clearance and of max |gamma|, and how many
obstacles the map confirmed. The figure plots the success of the perceived
runs ahead of, beside and behind the PoI, and the oracle's, against the
UAV's horizontal distance from the PoI.
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
from pathlib import Path

DRAW_KEYS = ("control.path_speed", "marv.n_trailers", "obstacles[0].x", "obstacles[0].y",
             "obstacles[1].x", "obstacles[1].y", "seed")
RHO = 1.5


def _f(v):
    return None if v in ("", "None", "nan") else float(v)


def cells(rows):
    by = {}
    for r in rows:
        place = (float(r["shape.alpha_offset_deg"]), float(r["shape.beta_deg"]))
        draw = tuple(r[k] for k in DRAW_KEYS)
        by.setdefault(place, {}).setdefault(draw, {})[r["perception.obstacles"]] = r
    out = []
    for (alpha, beta), draws in sorted(by.items()):
        out_m = RHO * math.cos(math.radians(beta))
        lead = out_m * math.cos(math.radians(alpha))
        side = out_m * math.sin(math.radians(alpha))
        pairs = [(d["oracle"], d["perceived"]) for d in draws.values() if len(d) == 2]
        dclear = [_f(p["min_poi_obstacle_distance_m"]) - _f(o["min_poi_obstacle_distance_m"])
                  for o, p in pairs]
        # Hitch angles are compared where both runs went the whole way (a run
        # that stops at a collision has less time to swing).
        done = [(o, p) for o, p in pairs if o["status"] == p["status"] == "completed"]
        dgam = [_f(p["max_abs_gamma_deg"]) - _f(o["max_abs_gamma_deg"]) for o, p in done]
        out.append({
            "alpha": alpha, "beta": beta, "lead": lead, "side": side, "n": len(pairs),
            "success_o": sum(o["success"] == "true" for o, _ in pairs),
            "success_p": sum(p["success"] == "true" for _, p in pairs),
            "collision_o": sum(o["status"] == "collision" for o, _ in pairs),
            "collision_p": sum(p["status"] == "collision" for _, p in pairs),
            "dclear_mean": statistics.mean(dclear), "dclear_min": min(dclear),
            "dgam_mean": statistics.mean(dgam) if dgam else math.nan, "n_done": len(done),
            "confirmed": statistics.mean(int(p["perception_obstacles_confirmed"])
                                         for _, p in pairs),
        })
    return out


def table(cs) -> str:
    lines = ["| UAV lead, m | to the side, m | alpha offset, beta | success, oracle / "
             "perceived | collision, oracle / perceived | "
             "PoI clearance, perceived - oracle, m, mean (worst) | "
             "max abs gamma, perceived - oracle, deg (pairs both completed) | "
             "obstacles confirmed (of 2) |",
             "|---|---|---|---|---|---|---|---|"]
    for c in sorted(cs, key=lambda c: (c["lead"], c["side"])):
        lines.append(
            f"| {c['lead']:+.2f} | {abs(c['side']):.2f} | {c['alpha']:g}, {c['beta']:g} deg | "
            f"{c['success_o']} / "
            f"{c['success_p']} of {c['n']} | {c['collision_o']} / {c['collision_p']} | "
            f"{c['dclear_mean']:+.3f} ({c['dclear_min']:+.3f}) | "
            f"{'-' if math.isnan(c['dgam_mean']) else format(c['dgam_mean'], '+.1f')} "
            f"({c['n_done']}) | "
            f"{c['confirmed']:.2f} |")
    return "\n".join(lines)


def figure(cs, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=120)
    where = {0.0: ("ahead", "o"), 90.0: ("beside", "^"), 180.0: ("behind", "v")}
    for alpha, (name, marker) in where.items():
        cell = sorted((c for c in cs if c["alpha"] == alpha), key=lambda c: -c["beta"])
        if not cell:
            continue
        x = [abs(c["lead"]) + abs(c["side"]) for c in cell]  # rho cos beta
        ax.plot(x, [c["success_p"] / c["n"] for c in cell], marker + "-",
                label=f"perceived, UAV {name}: success")
    xs = sorted({abs(c["lead"]) + abs(c["side"]) for c in cs})
    ax.plot(xs, [min(c["success_o"] / c["n"] for c in cs)] * len(xs), "k--", lw=0.8,
            label="oracle, every place: success")
    ax.set_xlabel("UAV horizontal distance from the PoI (rho cos beta), m")
    ax.set_ylabel("success (whole lap, no contact)")
    ax.set_ylim(-0.03, 1.05)
    ax.legend(loc="center right", fontsize=7)
    ax.set_title("Perceived against oracle obstacles, 24 paired draws per point", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--figure", type=Path, default=None)
    args = ap.parse_args()
    with open(args.folder / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    cs = cells(rows)
    print(table(cs))
    if args.figure is not None:
        figure(cs, args.figure)
        print(f"figure: {args.figure}")


if __name__ == "__main__":
    main()
