"""What a replan costs against a first plan, on the planning study's maps.

Usage: python scripts/bench_replan.py [--draws 20] [--trailers 1 2 3] [--density medium]

Pins itself to one core. For each map (``planning.maps``, as
``bench_planning.py`` draws them) it plans from the start (the first plan),
then replans as a run does when the camera confirms a pillar on the plan:
from the planned chain 40 % of the way along, with a pillar of 0.2 m radius
on the planned PoI path 2 m further on. It prints, per N, the median and 95th
percentile of both times (s of wall-clock time) over the maps where both
were asked, their ratio of medians, and how many replans found no plan (a
pillar can close the corridor: those are reported, not hidden).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
from _bench import pin_to_one_core
from bench_planning import base_scenario

from marv_mujoco.controllers.params import Obstacle
from marv_mujoco.planning import ChainStart, NoPlanError, check, maps, plan
from marv_mujoco.planning.from_scenario import limits

ALONG = 0.4  # of the first plan's length: where the replan starts
AHEAD = 2.0  # m of progress from there to the new pillar
PILLAR = 0.2  # m, its radius


def replan_problem(problem, p):
    """The replan's problem: the planned chain ALONG the way, a pillar AHEAD on its PoI path."""
    k = int(np.searchsorted(p.s, ALONG * p.length))
    j = int(np.searchsorted(p.s, p.s[k] + AHEAD))
    if j >= len(p.s) - 1:
        return None
    start = ChainStart(float(p.axles[k, 0, 0]), float(p.axles[k, 0, 1]),
                       tuple(float(v) for v in p.psi[k]))
    pillar = Obstacle(float(p.poi[j, 0]), float(p.poi[j, 1]), PILLAR)
    out = replace(problem, start=start, obstacles=problem.obstacles + (pillar,))
    gap, _gam = check.margins(check.rollout_plan(out, [], 0.02), out)
    return out if gap[0] > 0.0 else None


def one_n(n: int, density: str, draws: int) -> dict:
    """First-plan and replan times over `draws` maps of N trailers."""
    sc = base_scenario(n)
    lim, geom, spec = limits(sc), sc.controller.geometry, sc.planner
    first, again, failed = [], [], 0
    for seed in range(draws):
        d = maps.draw(seed, density, geom, lim, spec)
        t0 = time.perf_counter()
        try:
            p = plan(d.problem, spec)
        except NoPlanError:
            continue
        t1 = time.perf_counter() - t0
        q = replan_problem(d.problem, p)
        if q is None:
            continue
        t0 = time.perf_counter()
        try:
            plan(q, spec)
        except NoPlanError:
            failed += 1
        first.append(t1)
        again.append(time.perf_counter() - t0)
    return {"n": n, "asked": len(first), "failed": failed,
            "first": (float(np.median(first)), float(np.percentile(first, 95))),
            "replan": (float(np.median(again)), float(np.percentile(again, 95)))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--trailers", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--density", default="medium", choices=list(maps.DENSITIES))
    args = ap.parse_args()
    pin_to_one_core()
    print("N  maps  first plan s (median / p95)  replan s (median / p95)  replan/first  "
          "no plan")
    for n in args.trailers:
        c = one_n(n, args.density, args.draws)
        print(f"{n}  {c['asked']:4d}  {c['first'][0]:12.2f} / {c['first'][1]:5.2f}  "
              f"{c['replan'][0]:13.2f} / {c['replan'][1]:5.2f}  "
              f"{c['replan'][0] / c['first'][0]:10.2f}  {c['failed']:7d}", flush=True)


if __name__ == "__main__":
    main()
