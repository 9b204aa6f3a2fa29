"""Speed of the kinematic backend on the paper scenario, controller included.

Usage: python scripts/bench_kinematic.py [--repeats 5]
       python scripts/bench_kinematic.py --against /path/to/other/checkout [--pairs 9]
Pins itself to one core, runs the whole closed loop, and reports the
real-time factor and how the wall time splits between controller and plant,
all measured in this one process. It then times the controller step with
``[avoidance] elements = "all"`` against the paper's ``"poi"`` on the same
recorded states (N = 2, the scenario's two obstacles): over the whole run, and
over the steps where an element is in range of an obstacle or a hitch nears
its hold angle (the chain task's terms are built there).

With ``--against``, it instead times the closed loop (``RunResult.wall_time``)
of this checkout and of another one (a ``git worktree`` of an older commit,
say), each in a worker process of its own that imports that checkout's code
(``bench_against``), both pinned to the same core, alternating one run of
each per pair; it reports every pair and the median ratio.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import bench_against
from _bench import pin_to_one_core

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import ControllerConfig, ControllerMemory, chain_avoidance, step
from marv_mujoco.models import robots
from marv_mujoco.runner import make_backend, simulate


def split(sc):
    """Time controller and plant separately over one run (same steps)."""
    be = make_backend(sc)
    cfg = ControllerConfig(sc.controller, sc.path_geometry, sc.obstacles,
                           robots.chain_hull(sc.controller.geometry.n_trailers))
    mem = ControllerMemory()
    t_ctrl = t_plant = 0.0
    for _ in range(round(sc.run.duration / sc.controller.sample_time)):
        st = be.observe()
        a = time.perf_counter()
        out = step(st, mem, cfg)
        b = time.perf_counter()
        be.advance(out.commands, sc.controller.sample_time)
        t_plant += time.perf_counter() - b
        t_ctrl += b - a
        mem = out.memory
    return t_ctrl, t_plant


def element_cost(sc, repeats: int = 5):
    """Controller step time with elements = "all" against "poi", on one run's states, s."""
    sc = scn.with_settings(sc, {"avoidance.elements": "all"}, "bench")
    be = make_backend(sc)
    hull = robots.chain_hull(sc.controller.geometry.n_trailers)
    cfg_all = ControllerConfig(sc.controller, sc.path_geometry, sc.obstacles, hull)
    poi = dataclasses.replace(sc.controller, avoidance=dataclasses.replace(
        sc.controller.avoidance, elements="poi"))
    cfg_poi = ControllerConfig(poi, sc.path_geometry, sc.obstacles, hull)
    pairs, active = [], []
    mem = ControllerMemory()
    for _ in range(round(sc.run.duration / sc.controller.sample_time)):
        st = be.observe()
        m = st.marv
        task = chain_avoidance.chain_task(m.x0, m.y0, m.psi, sc.controller.geometry,
                                          cfg_all.hull_arrays,
                                          sc.obstacles, sc.controller.potential,
                                          sc.controller.avoidance)
        pairs.append((st, mem))
        active.append(task.terms > 0)
        out = step(st, mem, cfg_all)
        be.advance(out.commands, sc.controller.sample_time)
        mem = out.memory

    def per_step(cfg, rows):
        best = float("inf")
        for _ in range(repeats):
            a = time.perf_counter()
            for st, mm in rows:
                step(st, mm, cfg)
            best = min(best, (time.perf_counter() - a) / len(rows))
        return best

    busy = [p for p, on in zip(pairs, active, strict=True) if on]
    return (per_step(cfg_poi, pairs), per_step(cfg_all, pairs),
            per_step(cfg_poi, busy) if busy else float("nan"),
            per_step(cfg_all, busy) if busy else float("nan"), len(busy), len(pairs))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenario", default="paper-circle")
    ap.add_argument("--against", type=Path, help="another checkout: alternate its loop with "
                    "this one's (bench_against.py) instead")
    ap.add_argument("--pairs", type=int, default=9, help="with --against: runs of each")
    args = ap.parse_args()
    if args.against is not None:
        bench_against.compare(args.against, args.pairs, args.scenario)
        return
    pin_to_one_core()
    sc = scn.load(args.scenario)
    sc = scn.with_run(sc, "bench_kinematic", backend="kinematic")
    simulate(sc)  # warm-up
    walls = [simulate(sc).wall_time for _ in range(args.repeats)]
    wall = statistics.median(walls)
    tc, tp = split(sc)
    print(f"scenario {args.scenario}: {sc.run.duration:g} s simulated, "
          f"RK4 dt = {sc.run.dt * 1e3:g} ms, T_s = {sc.controller.sample_time * 1e3:g} ms, 1 core")
    print(f"closed loop wall time: median {wall:.3f} s of {args.repeats} "
          f"(min {min(walls):.3f}, max {max(walls):.3f})")
    print(f"real-time factor: {sc.run.duration / wall:.0f}x (target >= 300x)")
    print(f"split: controller {tc:.3f} s ({100 * tc / (tc + tp):.0f}%), "
          f"plant {tp:.3f} s ({100 * tp / (tc + tp):.0f}%); logging and checks: the rest")
    p_all, a_all, p_busy, a_busy, n_busy, n = element_cost(sc, args.repeats)
    print(f'controller step, elements = "all" against "poi" (N = '
          f"{sc.controller.geometry.n_trailers}, {len(sc.obstacles)} obstacles, best of "
          f"{args.repeats}): whole run {a_all * 1e6:.0f} us against {p_all * 1e6:.0f} us, "
          f"{a_all / p_all:.2f}x; the {n_busy} of {n} steps with chain terms in range "
          f"{a_busy * 1e6:.0f} us against {p_busy * 1e6:.0f} us, {a_busy / p_busy:.2f}x "
          f"(target <= 3x)")


if __name__ == "__main__":
    main()
