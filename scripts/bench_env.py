"""Speed of the Gymnasium environments, as ratios measured in this one process.

Usage: python scripts/bench_env.py [--repeats 3] [--batches 1,64,256,1024] [--no-async]

1. ``env.step`` against the runner's own control step (``marv-sim run``'s loop),
   on each backend, over the paper scenario driven by ``PaperPolicy``: the
   step alone and the step plus the policy (the same work as the runner's
   step). Pinned to one core.
2. The batched kinematic vector env at each B against one kinematic env, in
   environment steps per second. Pinned to one core.
3. The MuJoCo env under ``gymnasium.vector.AsyncVectorEnv`` with 2 workers
   against one env in this process (both cores).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from _bench import pin_to_one_core

from marv_mujoco import scenario as scn
from marv_mujoco.envs import MarvFormationEnv, PaperPolicy
from marv_mujoco.envs.vector import MarvFormationVectorEnv
from marv_mujoco.runner import simulate

REVERSE = np.array([-0.1, 0.0, 0.0, 0.0, 0.0, 0.0])  # slow straight reversing


def runner_step(sc) -> float:
    """s per control instant of ``simulate``."""
    r = simulate(sc)
    return r.wall_time / len(r.log.arrays()["t"])


def env_episode(backend: str) -> tuple[float, float]:
    """(s per env.step, s per policy call) over the paper episode."""
    env = MarvFormationEnv("paper-circle", backend=backend)
    obs, _ = env.reset(seed=0)
    policy = PaperPolicy(env)
    t_env = t_pol = 0.0
    n = 0
    while True:
        a = time.perf_counter()
        action = policy(obs)
        b = time.perf_counter()
        obs, _, term, trunc, _ = env.step(action)
        t_env += time.perf_counter() - b
        t_pol += b - a
        n += 1
        if term or trunc:
            return t_env / n, t_pol / n


def env_rate(backend: str, steps: int) -> float:
    """Steps per second of one env under a fixed action (reset by hand at an end)."""
    env = MarvFormationEnv("paper-circle", backend=backend)
    env.reset(seed=0)
    env.step(REVERSE)
    t = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(REVERSE)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t)


def vector_rate(venv, steps: int) -> float:
    """Environment steps per second of a vector env under a fixed action (it autoresets)."""
    venv.reset(seed=0)
    actions = np.tile(REVERSE, (venv.num_envs, 1))
    venv.step(actions)
    t = time.perf_counter()
    for _ in range(steps):
        venv.step(actions)
    return steps * venv.num_envs / (time.perf_counter() - t)


def async_rate(workers: int, steps: int) -> float:
    """Environment steps per second of MuJoCo envs in worker processes."""
    import gymnasium as gym
    venv = gym.vector.AsyncVectorEnv(
        [lambda: MarvFormationEnv("paper-circle", backend="mujoco")] * workers)
    try:
        return vector_rate(venv, steps)
    finally:
        venv.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--batches", default="1,64,256,1024")
    ap.add_argument("--no-async", action="store_true")
    args = ap.parse_args()
    cores = pin_to_one_core()

    print("1. env.step against the runner's control step (paper-circle, PaperPolicy, 1 core)")
    print(f"{'backend':10} {'runner ms':>10} {'step ms':>9} {'+policy ms':>11} "
          f"{'step/runner':>12} {'(step+policy)/runner':>21}")
    for backend in ("kinematic", "mujoco"):
        sc = scn.load("paper-circle")
        sc = scn.with_run(sc, "bench_env", backend=backend)
        runner_step(sc)  # warm-up
        env_episode(backend)
        run_s, env_s, pol_s = [], [], []
        for _ in range(args.repeats):  # interleaved, so drifts hit both alike
            run_s.append(runner_step(sc))
            e, p = env_episode(backend)
            env_s.append(e)
            pol_s.append(p)
        r, e, p = min(run_s), min(env_s), statistics.median(pol_s)
        print(f"{backend:10} {r * 1e3:10.3f} {e * 1e3:9.3f} {(e + p) * 1e3:11.3f} "
              f"{e / r:12.2f} {(e + p) / r:21.2f}")

    print("\n2. batched kinematic env against one kinematic env (steps/s, 1 core)")
    single = max(env_rate("kinematic", 1000) for _ in range(args.repeats))
    print(f"{'B':>6} {'steps/s':>10} {'x single':>9}   (single: {single:.0f} steps/s)")
    for B in (int(b) for b in args.batches.split(",")):
        steps = max(20, 4000 // B)
        rate = max(vector_rate(MarvFormationVectorEnv(B, "paper-circle"), steps)
                   for _ in range(args.repeats))
        print(f"{B:6d} {rate:10.0f} {rate / single:9.1f}")
    single_after = max(env_rate("kinematic", 1000) for _ in range(args.repeats))
    print(f"(single again at the end: {single_after:.0f} steps/s)")

    if not args.no_async:
        if cores:
            os.sched_setaffinity(0, set(cores))
        print("\n3. MuJoCo env: AsyncVectorEnv with 2 workers against one env (steps/s)")
        one = max(env_rate("mujoco", 300) for _ in range(args.repeats))
        two = max(async_rate(2, 300) for _ in range(args.repeats))
        print(f"one env {one:.0f}, 2 workers {two:.0f}: x{two / one:.2f} (cores: {len(cores)})")


if __name__ == "__main__":
    main()
