"""The jackknife-recovery map: (0, 0) recovers, the map is deterministic and equals re-runs."""

import csv
from pathlib import Path

import pytest

from marv_mujoco import metrics
from marv_mujoco import scenario as scn
from marv_mujoco.runner import simulate
from marv_mujoco.sweep import load, run_sweep
from marv_mujoco.sweep.spec import BASE_KEY

STUDIES = Path(__file__).resolve().parents[1] / "marv_mujoco" / "studies"


def test_the_study_is_the_grid_it_says():
    spec = load(STUDIES / "recovery.toml")
    grid = dict(spec.grid)
    assert grid[BASE_KEY] == ("bases/open-line.toml", "bases/open-circle.toml")
    assert grid["controller.kind"] == ("paper", "lq")
    assert grid["run.backend"] == ("kinematic", "mujoco")
    cells = grid["initial.gamma_deg"]
    assert len(cells) == 121 and (0.0, 0.0) in cells and (-90.0, 90.0) in cells
    assert dict(spec.fixed)["limits.enabled"] is True


def start(base: str, kind: str, backend: str, gamma) -> scn.Scenario:
    spec = load(STUDIES / "recovery.toml")
    sc = scn.load(str(STUDIES / base))
    settings = {**dict(spec.fixed), "run.backend": backend, "controller.kind": kind,
                "initial.gamma_deg": [float(g) for g in gamma]}
    return scn.with_settings(sc, settings, "test")


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
@pytest.mark.parametrize("kind", ["paper", "lq"])
@pytest.mark.parametrize("base", ["bases/open-line.toml", "bases/open-circle.toml"])
def test_both_controllers_recover_from_a_straight_chain(base, kind, backend):
    sc = start(base, kind, backend, (0.0, 0.0))
    res = simulate(sc)
    assert ("qpos" in res.log.arrays()) == (backend == "mujoco")  # the backend asked for
    assert metrics.recovered(metrics.run_summary(res, sc)), res.reason


MINI = """
[sweep]
name = "recovery-cells"
base = ["{line}", "{circle}"]
seed = 0

[set]
"run.duration" = 40.0
"limits.enabled" = true
"run.backend" = "kinematic"

[grid]
"controller.kind" = ["paper", "lq"]
"initial.gamma_deg" = [[0.0, 0.0], [54.0, -54.0], [-90.0, -90.0], [90.0, 72.0]]
"""


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_the_map_is_deterministic_and_equals_re_runs_of_its_cells(tmp_path):
    sweep = tmp_path / "cells.toml"
    sweep.write_text(MINI.format(line=STUDIES / "bases" / "open-line.toml",
                                 circle=STUDIES / "bases" / "open-circle.toml"))
    spec = load(sweep)
    run_sweep(spec, tmp_path / "a", workers=2, report=False)
    run_sweep(spec, tmp_path / "b", workers=1, report=False)
    a, b = read(tmp_path / "a" / "results.csv"), read(tmp_path / "b" / "results.csv")
    keep = [k for k in a[0] if k not in metrics.TIMING_KEYS]
    assert [[r[k] for k in keep] for r in a] == [[r[k] for k in keep] for r in b]
    outcomes = {r["status"] for r in a}
    assert "completed" in outcomes and "jackknife" in outcomes  # the cells are not all alike
    for row in a[::3]:  # re-run a few cells on their own
        base = Path(row[BASE_KEY]).name
        gamma = [float(v) for v in row["initial.gamma_deg"].strip("[]").split(",")]
        sc = start(f"bases/{base}", row["controller.kind"], "kinematic", gamma)
        s = metrics.run_summary(simulate(sc), sc)
        assert s["status"] == row["status"]
        assert repr(s["path_error_final_m"]) == row["path_error_final_m"]
        assert metrics.recovered(s) == metrics.recovered(row)
