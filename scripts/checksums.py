"""Behaviour checksums: the built-in scenarios on both backends, hashed.

Usage:
    python scripts/checksums.py [--record FILE] [--check FILE] [--keep DIR] [--against DIR]

Runs ``marv-sim run NAME --backend B --no-plots`` for every built-in
scenario (``marv_mujoco.scenario.BUILTIN``) on the kinematic and MuJoCo
backends, and prints, per run, the SHA-256 of

* the trajectory's content: every array of trajectory.npz, keys sorted, with
  its dtype and shape (the .npz file's own bytes also hold zip timestamps);
* summary.json without its wall-clock fields (``metrics.TIMING_KEYS``: the
  run's wall time and real-time factor, a planned run's planning times),
  keys sorted.

``--record`` writes them to a JSON file, ``--check`` compares with one
(exit 1 on any difference). ``--keep`` leaves the runs' folders in DIR;
``--against`` names such a folder from an earlier version and prints, for
every array that differs, its largest absolute difference.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from marv_mujoco.metrics import TIMING_KEYS
from marv_mujoco.scenario import BUILTIN

SCENARIOS = BUILTIN  # every built-in scenario, as the package lists them
BACKENDS = ("kinematic", "mujoco")
WALL_TIME_KEYS = TIMING_KEYS


def trajectory_digest(path: Path) -> str:
    """SHA-256 of the arrays of an .npz: names, dtypes, shapes and bytes, keys sorted."""
    h = hashlib.sha256()
    with np.load(path) as z:
        for k in sorted(z.files):
            a = np.ascontiguousarray(z[k])
            h.update(f"{k}|{a.dtype.str}|{a.shape}|".encode())
            h.update(a.tobytes())
    return h.hexdigest()


def summary_digest(path: Path) -> str:
    """SHA-256 of summary.json without its wall-time fields, keys sorted."""
    s = json.loads(path.read_text())
    for k in WALL_TIME_KEYS:
        s.pop(k, None)
    return hashlib.sha256(json.dumps(s, sort_keys=True).encode()).hexdigest()


def run(name: str, backend: str, out: Path) -> None:
    cmd = [sys.executable, "-m", "marv_mujoco.cli", "run", name, "--backend", backend,
           "--out", str(out), "--no-plots", "--quiet", "--force"]
    subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)
    if not (out / "summary.json").is_file():
        sys.exit(f"{' '.join(cmd)}: wrote no summary.json")


def max_differences(new: Path, old: Path) -> list[str]:
    lines = []
    with np.load(new) as a, np.load(old) as b:
        for k in sorted(set(a.files) | set(b.files)):
            if k not in a.files or k not in b.files:
                lines.append(f"    {k}: only in {'old' if k in b.files else 'new'}")
                continue
            x, y = a[k], b[k]
            if x.shape != y.shape or x.dtype != y.dtype:
                lines.append(f"    {k}: {x.dtype}{x.shape} vs {y.dtype}{y.shape}")
            elif not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
                d = np.nanmax(np.abs(x.astype(float) - y.astype(float)))
                lines.append(f"    {k}: max abs difference {d:.3g}")
    return lines


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--record", type=Path)
    p.add_argument("--check", type=Path)
    p.add_argument("--keep", type=Path)
    p.add_argument("--against", type=Path)
    args = p.parse_args()
    root = args.keep or Path(tempfile.mkdtemp(prefix="marv-checksums-"))
    sums = {}
    for name in SCENARIOS:
        for backend in BACKENDS:
            out = root / f"{name}-{backend}"
            run(name, backend, out)
            key = f"{name}/{backend}"
            sums[key] = {"trajectory": trajectory_digest(out / "trajectory.npz"),
                         "summary": summary_digest(out / "summary.json")}
            print(f"{key:<24} trajectory {sums[key]['trajectory'][:16]}  "
                  f"summary {sums[key]['summary'][:16]}", flush=True)
            if args.against:
                for line in max_differences(out / "trajectory.npz",
                                            args.against / f"{name}-{backend}" / "trajectory.npz"):
                    print(line)
    if args.record:
        args.record.write_text(json.dumps(sums, indent=2) + "\n")
    if args.check:
        want = json.loads(args.check.read_text())
        bad = [f"{k}: {part}" for k in sums for part in ("trajectory", "summary")
               if want.get(k, {}).get(part) != sums[k][part]]
        print("identical to " + str(args.check) if not bad else "differs: " + ", ".join(bad))
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
