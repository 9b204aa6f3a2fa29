"""Hand-made mutants (small semantic bugs), each with the test aimed at it.

Usage: python scripts/mutants.py [NAME ...]
Applies each mutant (one small semantic bug) to the working tree, runs the
test that must kill it, restores the file, and prints the table of
docs/development.md. Exit 1 if any mutant survives. A file is restored even
when the run is interrupted.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    name: str
    path: str
    old: str
    new: str
    test: str


MUTANTS = (
    Mutant("no theta_3 w^2 in the Pioneer compensation", "controllers/compensation.py",
           "return t1 * d1 - t3 * w * w + t4 * u,", "return t1 * d1 + t4 * u,",
           "tests/test_compensation.py::"
           "test_pioneer_compensation_makes_the_plant_exactly_its_reference_dynamics"),
    Mutant("no mj_forward after the physics steps", "marv_mujoco/backends/mujoco_backend.py",
           "            n -= k\n        # Sensors and frames are computed at the start of a step;"
           " refresh them\n        # so that what the controller sees belongs to the current "
           "time.\n        mujoco.mj_forward(m, d)",
           "            n -= k",
           "tests/test_mujoco_scenario.py::"
           "test_observe_after_advance_is_mjdata_at_the_current_time"),
    Mutant("path-error RMS without its square root", "marv_mujoco/metrics.py",
           "return float(np.sqrt(np.mean(np.square(x)))) if len(x) else 0.0",
           "return float(np.mean(np.square(x))) if len(x) else 0.0",
           "tests/test_metrics.py::test_progress_laps_and_path_error"),
    Mutant("write_bytes straight onto the final name", "marv_mujoco/atomic.py",
           '    with atomic_path(final) as tmp, open(tmp, "wb") as f:',
           '    with open(final, "wb") as f:',
           "tests/test_run_safety.py::"
           "test_write_bytes_touches_the_final_name_only_when_the_file_is_whole"),
    Mutant("write_text bypassing the atomic write", "marv_mujoco/atomic.py",
           '    write_bytes(final, text.encode("utf-8"))',
           '    Path(final).write_text(text, encoding="utf-8")',
           "tests/test_run_safety.py::"
           "test_every_writer_keeps_the_old_file_when_its_write_fails"),
    Mutant("avoidance weight ending at 1.2 U_d", "controllers/avoidance.py",
           "    z = math.log(U / lo) / math.log(p.U_d / lo)",
           "    z = math.log(U / lo) / math.log(1.2 * p.U_d / lo)",
           "tests/test_avoidance.py::test_activation_weight_ends_exactly_at_the_band_edges"),
    Mutant("drive filter 5 % slower in pioneer3dx.xml", "models/pioneer3dx/pioneer3dx.xml",
           'dyntype="filterexact" dynprm="0.24033956"', 'dyntype="filterexact" dynprm="0.2523565"',
           "tests/test_mujoco_models.py::"
           "test_drive_step_reaches_63_percent_at_the_identified_time_constant"),
    Mutant("circulation side flipped", "controllers/avoidance.py",
           "            side = 1 if vt >= 0.0 else -1", "            side = -1 if vt >= 0.0 else 1",
           "tests/test_avoidance.py::"
           "test_the_committed_side_is_the_sign_of_the_paths_tangential_component"),
    Mutant("first video frame dropped", "marv_mujoco/video/writer.py",
           "            for spec in frame_specs(sc, log, opts, layout, plans):\n",
           "            for f_index, spec in enumerate(frame_specs(sc, log, opts, layout,\n"
           "                                                       plans)):\n"
           "                if f_index == 0:\n                    continue\n",
           "tests/test_video.py::test_clip_has_frame_count_resolution_and_codec"),
    Mutant("drop the compensation's dF/dt term", "controllers/compensation.py",
           "    r = v[3]  # yaw rate: dF/dt = r dF/dpsi", "    r = 0.0",
           "tests/test_compensation.py::"
           "test_uav_compensation_makes_eq8_exactly_its_reference_dynamics"),
)


def run(m: Mutant) -> bool:
    """Whether the aimed test kills the mutant (and passes without it)."""
    path = ROOT / m.path
    text = path.read_text()
    if text.count(m.old) != 1:
        sys.exit(f"{m.name}: the code it mutates has changed ({m.path}); update the mutant")
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", m.test]
    try:
        path.write_text(text.replace(m.old, m.new))
        mutated = subprocess.run(cmd, cwd=ROOT, capture_output=True).returncode
    finally:
        path.write_text(text)
    clean = subprocess.run(cmd, cwd=ROOT, capture_output=True).returncode
    return mutated != 0 and clean == 0


def main(names: list[str]) -> int:
    chosen = [m for m in MUTANTS if not names or m.name in names]
    print("| mutant | file | killed by | killed |")
    print("|---|---|---|---|")
    survivors = 0
    for m in chosen:
        ok = run(m)
        survivors += not ok
        print(f"| {m.name} | `{m.path}` | `{m.test.split('::')[1]}` | {'yes' if ok else 'NO'} |",
              flush=True)
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
