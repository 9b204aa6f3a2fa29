"""Closed-loop wall time of this checkout against another one, alternating on one core.

Usage: python scripts/bench_against.py OTHER_CHECKOUT [--pairs 9] [--scenario paper-circle]
(or ``python scripts/bench_kinematic.py --against OTHER_CHECKOUT``).

Two worker processes, one per checkout, each import that checkout's
``marv_mujoco`` (its ``[tool.setuptools] package-dir`` read from its
pyproject.toml, so ``controllers/`` and ``models/`` land where the install puts
them) in place of the installed one. Both are pinned to the same core and warmed
up; then each pair runs the scenario once in each, in alternating order, and
the worker reports the loop's ``RunResult.wall_time``. On a shared machine the
pairs see the same load, so the median ratio is the number to read.

This file imports no ``marv_mujoco`` at its top: a worker must choose which
one it imports first.
"""

from __future__ import annotations

import argparse
import importlib.abc
import importlib.util
import os
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path


class _CheckoutFinder(importlib.abc.MetaPathFinder):
    """Finds a checkout's top-level packages where its package-dir maps them."""

    def __init__(self, mapping: dict[str, Path]):
        self.mapping = mapping

    def find_spec(self, fullname, path=None, target=None):
        where = self.mapping.get(fullname)
        if where is None:
            return None
        return importlib.util.spec_from_file_location(
            fullname, where / "__init__.py", submodule_search_locations=[str(where)])


def use_checkout(root: Path) -> None:
    """Make ``import marv_mujoco`` (and its mapped subpackages) load from `root`."""
    meta = tomllib.loads((root / "pyproject.toml").read_text())
    dirs = meta["tool"]["setuptools"]["package-dir"]
    sys.meta_path[:] = [f for f in sys.meta_path
                        if "__editable__" not in getattr(f, "__module__", "")]
    sys.meta_path.insert(0, _CheckoutFinder({k: root / v for k, v in dirs.items()}))


def worker(root: Path, scenario: str) -> None:
    """Answer each line on stdin with one closed-loop wall time, s."""
    use_checkout(root)
    import dataclasses

    import marv_mujoco
    from marv_mujoco import scenario as scn
    from marv_mujoco.runner import simulate

    assert Path(marv_mujoco.__file__).resolve().is_relative_to(root.resolve())
    sc = scn.load(scenario)
    sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, backend="kinematic"))
    simulate(sc)  # warm-up
    print(f"ready {marv_mujoco.__file__}", flush=True)
    for _ in sys.stdin:
        cpu = time.process_time()
        r = simulate(sc)
        print(f"{r.wall_time!r} {time.process_time() - cpu!r} {r.status.value}", flush=True)


def _start(root: Path, scenario: str, core: int) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, __file__, "--worker", str(root), "--scenario",
                          scenario], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(p.pid, {core})
    line = p.stdout.readline()
    if not line.startswith("ready"):
        raise SystemExit(f"worker for {root} did not start: {line!r}")
    print(f"worker {root}: {line.split(None, 1)[1].strip()}")
    return p


def _time(p: subprocess.Popen) -> tuple[float, float]:
    """One run's (loop wall time, whole-run CPU time of the worker), s."""
    p.stdin.write("run\n")
    p.stdin.flush()
    wall, cpu, _ = p.stdout.readline().split()
    return float(wall), float(cpu)


def compare(other: Path, pairs: int = 9, scenario: str = "paper-circle",
            core: int | None = None) -> float:
    """Print each pair's times and the median ratios other/this; return the wall-time one.

    Args:
        other: the other checkout's root.
        pairs: runs of each.
        scenario: a built-in scenario or a TOML path, run on the kinematic backend.
        core: the CPU both workers are pinned to (by default the last one allowed).
    """
    here = Path(__file__).resolve().parent.parent
    if core is None:
        core = sorted(os.sched_getaffinity(0))[-1] if hasattr(os, "sched_getaffinity") else 0
    workers = {"this": _start(here, scenario, core), "other": _start(other, scenario, core)}
    times = {"this": [], "other": []}
    for i in range(pairs):
        order = ("this", "other") if i % 2 == 0 else ("other", "this")
        for name in order:
            times[name].append(_time(workers[name]))
        (tw, tc), (ow, oc) = times["this"][-1], times["other"][-1]
        print(f"pair {i + 1}: loop this {tw:.3f} s, other {ow:.3f} s, other/this {ow / tw:.2f};"
              f" run CPU this {tc:.3f} s, other {oc:.3f} s, other/this {oc / tc:.2f}")
    for p in workers.values():
        p.stdin.close()
        p.wait()
    out = {}
    for j, what in enumerate(("loop wall time", "run CPU time")):
        mine = [t[j] for t in times["this"]]
        theirs = [t[j] for t in times["other"]]
        ratios = [o / t for o, t in zip(theirs, mine, strict=True)]
        out[what] = statistics.median(ratios)
        print(f"{scenario}, kinematic, {what}, core {core}: this median "
              f"{statistics.median(mine):.3f} s, other ({other}) median "
              f"{statistics.median(theirs):.3f} s; median ratio other/this {out[what]:.2f} "
              f"(min {min(ratios):.2f}, max {max(ratios):.2f}, {pairs} pairs)")
    return out["loop wall time"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("other", type=Path, nargs="?", help="the checkout to compare against")
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--pairs", type=int, default=9)
    ap.add_argument("--scenario", default="paper-circle")
    ap.add_argument("--core", type=int, help="CPU to pin both workers to (default: the last)")
    args = ap.parse_args()
    if args.worker is not None:
        worker(args.worker, args.scenario)
    elif args.other is None:
        ap.error("give the checkout to compare against")
    else:
        compare(args.other, args.pairs, args.scenario, args.core)


if __name__ == "__main__":
    main()
