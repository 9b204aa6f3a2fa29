"""Planning time and success of the planner alone on the planning study's maps.

Usage: python scripts/bench_planning.py [--draws 30] [--trailers 1 2 3]
                                        [--densities low medium high] [--json OUT]

Pins itself to one core. For each N and density it makes ``--draws`` maps of
``planning.maps`` (draw seeds 0, 1, ...; solvable by construction), with the
chain, limits and [planner] table of the study's base scenario
(``studies/bases/open-planned.toml`` resized to N as ``marv.n_trailers`` does),
and times ``planning.plan`` from the start to the goal on each. A failed plan
counts with the time it took to fail (at most ``planner.budget``). It prints,
per N and density, the plans found, the median and 95th percentile of the
planning time (s of wall-clock time), and the median plan length and cusps.
"""

from __future__ import annotations

import argparse
import json
import time
from importlib import resources
from pathlib import Path

import numpy as np
from _bench import pin_to_one_core

from marv_mujoco import scenario as scn
from marv_mujoco.planning import NoPlanError, maps, plan
from marv_mujoco.planning.from_scenario import limits
from marv_mujoco.sweep.jobs import apply
from marv_mujoco.sweep.spec import N_TRAILERS_KEY

BASE = Path(str(resources.files("marv_mujoco") / "studies" / "bases" / "open-planned.toml"))


def base_scenario(n: int):
    """The study's base scenario with N trailers."""
    doc = scn.read_scenario(BASE)
    apply(doc, N_TRAILERS_KEY, n)
    return scn.parse(doc, str(BASE))


def one_cell(n: int, density: str, draws: int) -> dict:
    """Time the planner on `draws` maps of N trailers at a density."""
    sc = base_scenario(n)
    lim, geom, spec = limits(sc), sc.controller.geometry, sc.planner
    times, lengths, cusps, failures = [], [], [], []
    for seed in range(draws):
        d = maps.draw(seed, density, geom, lim, spec)
        t0 = time.perf_counter()
        try:
            p = plan(d.problem, spec)
        except NoPlanError as exc:
            times.append(time.perf_counter() - t0)
            failures.append({"seed": seed, "reason": str(exc)})
            continue
        times.append(time.perf_counter() - t0)
        lengths.append(p.length)
        cusps.append(p.cusps)
    return {"n_trailers": n, "density": density, "draws": draws,
            "planned": draws - len(failures), "time_median_s": float(np.median(times)),
            "time_p95_s": float(np.percentile(times, 95)), "time_max_s": float(max(times)),
            "length_median_m": float(np.median(lengths)) if lengths else None,
            "cusps_median": float(np.median(cusps)) if cusps else None,
            "failures": failures}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=30)
    ap.add_argument("--trailers", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--densities", nargs="+", default=list(maps.DENSITIES),
                    choices=list(maps.DENSITIES))
    ap.add_argument("--json", type=Path, help="also write the cells here")
    args = ap.parse_args()
    pin_to_one_core()
    cells = []
    print("N  density  planned  median s  p95 s  max s  length m  cusps")
    for n in args.trailers:
        for density in args.densities:
            c = one_cell(n, density, args.draws)
            cells.append(c)
            print(f"{n}  {density:7s}  {c['planned']:3d}/{c['draws']:<3d}  "
                  f"{c['time_median_s']:8.2f}  {c['time_p95_s']:5.2f}  {c['time_max_s']:5.2f}  "
                  f"{c['length_median_m'] or float('nan'):8.1f}  {c['cusps_median'] or 0:5.1f}",
                  flush=True)
            for f in c["failures"]:
                print(f"     draw {f['seed']}: {f['reason']}")
    if args.json:
        args.json.write_text(json.dumps(cells, indent=1))


if __name__ == "__main__":
    main()
