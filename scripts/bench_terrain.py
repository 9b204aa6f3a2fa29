"""What a terrain costs: each backend's full run on slope-circle and rough-field against flat.

Usage: python scripts/bench_terrain.py [--repeats 3] [--duration 40]
Pins itself to one core. In one process, alternating the three scenarios
(paper-circle, and the same circle on a 10 deg slope and on rough-field's
ground), it times the whole closed-loop run on each backend (the run's own
wall time: controller, logging, judge and all) and reports the median of
each and its ratio to the flat run's.
"""

from __future__ import annotations

import argparse
import statistics

from _bench import pin_to_one_core

from marv_mujoco import scenario as scn
from marv_mujoco.runner import simulate

SCENARIOS = ("paper-circle", "slope-circle", "rough-field")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=40.0)
    args = ap.parse_args()
    pin_to_one_core()
    for backend in ("kinematic", "mujoco"):
        runs = {name: scn.with_run(scn.load(name), "bench_terrain", backend=backend,
                                   duration=args.duration) for name in SCENARIOS}
        times = {name: [] for name in SCENARIOS}
        for sc in runs.values():
            simulate(sc)  # warm-up: compiled kernels, caches
        for _ in range(args.repeats):
            for name, sc in runs.items():
                times[name].append(simulate(sc).wall_time)
        flat = statistics.median(times["paper-circle"])
        for name in SCENARIOS:
            t = statistics.median(times[name])
            print(f"{backend:<9} {name:<13} {args.duration:g} s simulated: {t:.3f} s "
                  f"({args.duration / t:.0f}x real time), {t / flat:.2f}x flat")


if __name__ == "__main__":
    main()
