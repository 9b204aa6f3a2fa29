"""A sweep's lap column on an open path says whether the run reached its end."""

import csv

from marv_mujoco.cli import main

BASE = """
[run]
name = "open-mid"
backend = "kinematic"
duration = 15.0
[control]
path_speed = 0.15
[path]
kind = "polyline"
waypoints = [[0.0, 0.0], [3.0, 0.0]]
[initial]
path_s = 1.5
"""

SWEEP = """
[sweep]
name = "open-mid"
base = "base.toml"
[grid]
"run.seed" = [0]
"""


def test_an_open_path_started_midway_that_completes_has_no_missing_lap(tmp_path):
    # Started half way along the finite open path, the run covers half its length:
    # laps = 0.5 read as "no lap" although the run reached the end and completed.
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(SWEEP)
    out = tmp_path / "o"
    assert main(["sweep", str(tmp_path / "s.toml"), "--workers", "1", "--out", str(out)]) == 0
    (row,) = list(csv.DictReader((out / "results.csv").open()))
    assert row["status"] == "completed", row["reason"]
    assert row["lap_completed"] == "true" and row["success"] == "true"
