"""Cost of the controller interface on the paper scenario, both backends.

Usage: python scripts/bench_interface.py [--repeats 5] [--duration 110]

Runs paper-circle through the runner twice over, interleaved, in this one
process: once with the built-in ``paper`` controller (the interface's
dispatch: manoeuvre or not, forward or reverse, then ``stack.step``), and once
with a bare adapter whose ``step`` is ``stack.step`` itself. Both produce the
same trajectory (checked); the ratio of their best wall times is the
interface's cost. Pins itself to one core.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration", type=float, default=110.0)
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    for backend in ("kinematic", "mujoco"):
        sc = scn.load("paper-circle")
        sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, backend=backend,
                                                             duration=args.duration))
        best = {True: float("inf"), False: float("inf")}
        poses = {}
        for _ in range(args.repeats):
            for bare in (False, True):
                wall, poses[bare] = timed(sc, bare)
                best[bare] = min(best[bare], wall)
        same = np.array_equal(poses[True], poses[False])
        print(f"{backend:9s}  interface {best[False]:.3f} s  bare stack.step {best[True]:.3f} s"
              f"  ratio {best[False] / best[True]:.4f}  (best of {args.repeats}; "
              f"trajectories {'identical' if same else 'DIFFER'})")


if __name__ == "__main__":
    main()
