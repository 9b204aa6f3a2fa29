"""Speed of the MuJoCo backend on the paper scenario against bare mj_step.

Usage: python scripts/bench_mujoco.py [--repeats 3]
Pins itself to one core. In one process it times (a) the full closed-loop
run (controller, logging, distances, everything) and (b) a bare loop of
mj_step over the same number of physics steps on the same compiled model,
fed the run's own commands every period (so the contacts are the same),
and reports the real-time factor and the ratio (a)/(b).
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
from _bench import pin_to_one_core

from marv_mujoco import scenario as scn
from marv_mujoco.runner import make_backend, simulate


def bare_steps(sc, log: dict) -> float:
    """Replay the run's own commands through bare mj_step: the same steps, contacts and model."""
    be = make_backend(sc)
    m, d = be.model, be.data
    k = round(sc.controller.sample_time / m.opt.timestep)
    drive, uav = be.names.drive_actuators, be.names.uav_actuators
    ids_d = [m.actuator(a).id for a in drive]
    ids_u = [m.actuator(a).id for a in uav]
    cmds = list(zip(log["tractor_command"][:-1], log["uav_command"][:-1], strict=True))
    t0 = time.perf_counter()
    for tc, uc in cmds:
        d.ctrl[ids_d] = tc
        d.ctrl[ids_u] = uc
        mujoco.mj_step(m, d, k)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scenario", default="paper-circle")
    args = ap.parse_args()
    pin_to_one_core()
    sc = scn.load(args.scenario)
    sc = scn.with_run(sc, "bench_mujoco", backend="mujoco")
    n_steps = round(sc.run.duration / sc.run.mujoco_timestep)
    log = simulate(sc).log.arrays()  # warm-up, and the commands to replay
    runs, bares = [], []
    for _ in range(args.repeats):
        runs.append(simulate(sc).wall_time)
        bares.append(bare_steps(sc, log))
    run, bare = statistics.median(runs), statistics.median(bares)
    m = make_backend(sc).model
    print(f"scenario {args.scenario}: {sc.run.duration:g} s, timestep "
          f"{sc.run.mujoco_timestep * 1e3:g} ms ({n_steps} steps), nq {m.nq}, nv {m.nv}, 1 core")
    print(f"full run: {run:.3f} s -> {sc.run.duration / run:.0f}x real time (target >= 40x)")
    print(f"bare mj_step x {n_steps}, replaying the run's commands: {bare:.3f} s "
          f"({bare / n_steps * 1e6:.1f} us/step)")
    print(f"ratio full / bare: {run / bare:.3f} (target <= 1.3)")


if __name__ == "__main__":
    main()
