"""Cost of the controller interface on the paper scenario, both backends.

Usage: python scripts/bench_interface.py [--repeats 5] [--duration 110]

Runs paper-circle through the runner twice over, interleaved, in this one
process: once with the built-in ``paper`` controller (the interface's
dispatch: manoeuvre or not, forward or reverse, then ``stack.step``), and once
with a bare adapter whose ``step`` is ``stack.step`` itself. Both produce the
same trajectory (checked); the ratio of their best wall times, and the
median of the pairs' ratios, is the interface's cost. Last, the controller
call alone, on one run's recorded states: the dispatch's cost per period,
free of the plant's timing noise. Pins itself to one core.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from _bench import pin_to_one_core

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import ControllerMemory, stack
from marv_mujoco.controllers.paper import PAPER_SIGNALS
from marv_mujoco.runner import simulate


class Bare:
    """``stack.step`` with nothing around it."""

    name = "bare"
    signals = PAPER_SIGNALS

    def reset(self, config):
        return ControllerMemory(path_s=config.start_s)

    def step(self, state, memory, config):
        return stack.step(state, memory, config)


def timed(sc, bare: bool) -> tuple[float, np.ndarray]:
    t0 = time.perf_counter()
    res = simulate(sc, controller=Bare() if bare else None)
    return time.perf_counter() - t0, res.log.arrays()["tractor_pose"]


def per_call(repeats: int) -> tuple[float, float, int]:
    """Best time of one controller call, us, through the interface and bare, on one run's
    recorded states (kinematic paper-circle): the dispatch alone, without the plant's noise."""
    from marv_mujoco.controllers.paper import PaperController
    from marv_mujoco.runner import Plant

    sc = scn.load("paper-circle")
    sc = scn.with_run(sc, "bench_interface", backend="kinematic")
    plant = Plant(sc)
    mem = ControllerMemory(path_s=sc.initial.path_s)
    pairs = []
    for _ in range(plant.n_steps):
        state = plant.backend.observe()
        out = stack.step(state, mem, plant.config)
        pairs.append((state, mem))
        mem = out.memory
        plant.backend.advance(out.commands, plant.sample_time)
    best = {}
    for name, call in (("interface", PaperController().step), ("bare", stack.step)):
        t_best = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            for state, m in pairs:
                call(state, m, plant.config)
            t_best = min(t_best, time.perf_counter() - t0)
        best[name] = 1e6 * t_best / len(pairs)
    return best["interface"], best["bare"], len(pairs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration", type=float, default=110.0)
    args = ap.parse_args()
    pin_to_one_core()
    for backend in ("kinematic", "mujoco"):
        sc = scn.load("paper-circle")
        sc = scn.with_run(sc, "bench_interface", backend=backend, duration=args.duration)
        best = {True: float("inf"), False: float("inf")}
        poses, ratios = {}, []
        for r in range(args.repeats):
            walls = {}
            # ABBA order: a machine that speeds up or slows down during the
            # run favours neither.
            for bare in ((False, True) if r % 2 == 0 else (True, False)):
                walls[bare], poses[bare] = timed(sc, bare)
                best[bare] = min(best[bare], walls[bare])
            ratios.append(walls[False] / walls[True])
        same = np.array_equal(poses[True], poses[False])
        print(f"{backend:9s}  interface {best[False]:.3f} s  bare stack.step {best[True]:.3f} s"
              f"  ratio of bests {best[False] / best[True]:.4f}, median of pairs "
              f"{statistics.median(ratios):.4f}  ({args.repeats} pairs; "
              f"trajectories {'identical' if same else 'DIFFER'})")
    via, bare, n = per_call(args.repeats)
    print(f"one controller call, {n} recorded states (kinematic), best of {args.repeats}: "
          f"interface {via:.2f} us, bare {bare:.2f} us, dispatch {via - bare:+.2f} us")


if __name__ == "__main__":
    main()
