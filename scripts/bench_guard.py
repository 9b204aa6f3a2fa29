"""Cost of the runner's controller guard (``marv_mujoco.guard``) on the kinematic paper run.

Usage: python scripts/bench_guard.py [--repeats 7] [--duration 110]

The plant flags each sensed state's arrays read-only (``Plant.sense``) and the
guard checks each controller output against the interface. Its cost is measured two ways, on
one core:

1. its two parts alone, best of the repeats (``timeit``): flagging a state
   read-only, and checking a paper output; each over one kinematic control
   period of the whole loop (the guarded run's best wall time over its
   periods) is its share of a period;
2. whole runs, in alternating pairs (ABBA): ``simulate`` as it is, and with
   ``runner.Guard`` replaced by a pass-through (no output check; the
   read-only flags, set in ``runner.Plant.sense``, stay); the median of the
   pairs' ratios (noisier: the difference is below the machine's jitter).

Both runs give the same trajectory (checked bit for bit). Times are the
process's CPU time (``time.process_time``), which a machine shared with other
work disturbs less than wall time.
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit

import numpy as np
from _bench import pin_to_one_core

from marv_mujoco import runner
from marv_mujoco import scenario as scn
from marv_mujoco.controllers.paper import PaperController
from marv_mujoco.guard import Guard, read_only


class PassThrough:
    """``Guard`` without the checks: the controller called as the runner did before."""

    def __init__(self, controller, shapes):
        self.controller = controller

    def reset(self, config):
        return self.controller.reset(config)

    def step(self, state, memory, config):
        return self.controller.step(state, memory, config)


def whole_run(sc, guarded: bool) -> tuple[float, np.ndarray, int]:
    runner.Guard = Guard if guarded else PassThrough
    t0 = time.process_time()
    try:
        res = runner.simulate(sc)
    finally:
        runner.Guard = Guard
    cpu = time.process_time() - t0
    a = res.log.arrays()
    return cpu, np.column_stack([a["tractor_pose"], a["uav_pos"]]), len(a["t"])


def components(sc, repeats: int) -> tuple[float, float]:
    """Best us of the guard's two parts on a paper output: read_only(state), the output check."""
    plant = runner.Plant(sc)
    ctrl = PaperController()
    log = runner.TrajectoryLog(1, sc.controller.geometry, sc.obstacles, signals=ctrl.signals)
    guard = Guard(ctrl, log.signal_shapes())
    memory = guard.reset(plant.config)
    state = plant.backend.observe()
    out = ctrl.step(state, memory, plant.config)
    n = 20000
    best = [min(timeit.repeat(f, number=n, repeat=repeats, timer=time.process_time)) / n * 1e6
            for f in (lambda: read_only(state), lambda: guard._problem(out))]
    return best[0], best[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--duration", type=float, default=110.0)
    args = ap.parse_args()
    pin_to_one_core()
    sc = scn.with_settings(scn.load("paper-circle"), {"run.backend": "kinematic",
                                                      "run.duration": args.duration}, "bench")
    walls = {True: [], False: []}
    ratios, poses = [], {}
    for r in range(args.repeats):
        pair = {}
        for guarded in ((True, False) if r % 2 == 0 else (False, True)):
            pair[guarded], poses[guarded], rows = whole_run(sc, guarded)
            walls[guarded].append(pair[guarded])
        ratios.append(pair[True] / pair[False])
    same = np.array_equal(poses[True], poses[False])
    period = 1e6 * min(walls[True]) / rows
    frozen_us, check_us = components(sc, args.repeats)
    print(f"kinematic paper-circle, {args.duration:g} s ({rows} control periods), "
          f"{args.repeats} ABBA pairs, one core")
    print(f"  whole run, CPU time: guarded best {min(walls[True]):.3f} s, pass-through best "
          f"{min(walls[False]):.3f} s; median ratio of pairs {statistics.median(ratios):.4f} "
          f"(trajectories {'identical' if same else 'DIFFER'})")
    print(f"  one control period of the loop (guarded best CPU time / periods): {period:.1f} us")
    for what, us in (("read-only state (read_only)", frozen_us),
                     ("output check (Guard._problem)", check_us),
                     ("guard in all", frozen_us + check_us)):
        print(f"  {what:30s} {us:6.2f} us = {100 * us / period:5.2f} % of a period")


if __name__ == "__main__":
    main()
