"""Where the jackknife-recovery region ends, to a fraction of a degree, on both backends.

    python scripts/recovery_boundary.py [--rays 8] [--steps 8] [--workers 2]

The recovery study's grid (18 deg) shows where each controller recovers; this
script finds the edge of that region along rays from gamma = (0, 0) in the
(gamma_1, gamma_2) plane, by bisection on the ray's length, for each path
(line, 2 m circle), controller (paper, lq) and backend, with the study's
settings (40 s, the Pioneer's limits). A start recovers as in the study
(``metrics.recovered``). It prints one Markdown row per path, controller and
ray: the largest recovering start on each backend (the larger hitch angle's
magnitude, deg) and their difference. Bisection assumes the region is
star-shaped about (0, 0) along each ray; a ray that recovers all the way to
the 95 deg box is reported as "> box".
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from marv_mujoco import metrics
from marv_mujoco import scenario as scn
from marv_mujoco.runner import simulate
from marv_mujoco.sweep import load

STUDIES = Path(__file__).resolve().parents[1] / "marv_mujoco" / "studies"
BOX = 94.0  # deg: the largest start component (the run's jackknife limit is 95)


def recovers(base: str, kind: str, backend: str, gamma: tuple[float, float]) -> bool:
    fixed = dict(load(STUDIES / "recovery.toml").fixed)
    sc = scn.load(str(STUDIES / "bases" / f"open-{base}.toml"))
    sc = scn.with_settings(sc, {**fixed, "run.backend": backend, "controller.kind": kind,
                                "initial.gamma_deg": [float(g) for g in gamma]}, "boundary")
    return metrics.recovered(metrics.run_summary(simulate(sc), sc))


def edge(args) -> tuple:
    base, kind, backend, angle, steps = args
    d = (math.cos(angle), math.sin(angle))
    far = BOX / max(abs(d[0]), abs(d[1]))
    lo, hi = 0.0, far
    if recovers(base, kind, backend, (far * d[0], far * d[1])):
        return base, kind, backend, angle, None
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if recovers(base, kind, backend, (mid * d[0], mid * d[1])):
            lo = mid
        else:
            hi = mid
    return base, kind, backend, angle, lo * max(abs(d[0]), abs(d[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=int, default=8)
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    angles = [2 * math.pi * i / args.rays for i in range(args.rays)]
    jobs = [(b, k, be, a, args.steps) for b in ("line", "circle") for k in ("paper", "lq")
            for a in angles for be in ("kinematic", "mujoco")]
    with ProcessPoolExecutor(args.workers) as pool:
        found = {(b, k, be, a): r for b, k, be, a, r in pool.map(edge, jobs)}
    res = BOX / 2 ** args.steps
    print(f"| path | controller | ray (deg) | edge, kinematic (deg) | edge, MuJoCo (deg) | "
          f"MuJoCo - kinematic (deg) |\n|---|---|---|---|---|---|  <!-- resolution "
          f"{res:.2f} deg -->")
    for b in ("line", "circle"):
        for k in ("paper", "lq"):
            for a in angles:
                rk, rm = found[(b, k, "kinematic", a)], found[(b, k, "mujoco", a)]
                diff = "" if rk is None or rm is None else f"{rm - rk:+.2f}"
                print(f"| {b} | {k} | {math.degrees(a):.0f} | "
                      f"{'> box' if rk is None else f'{rk:.2f}'} | "
                      f"{'> box' if rm is None else f'{rm:.2f}'} | {diff} |")


if __name__ == "__main__":
    main()
