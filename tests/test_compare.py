"""marv-sim compare: both backends on one scenario, the figures and the comparison files."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.compare import poi_difference, run_compare

from .conftest import slow_fixture

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
BACKEND_KEYS = {"status", "reason", "max_abs_gamma_deg", "path_error_rms_m", "axle_slip",
                "min_body_obstacle_distance_m", "body_distance_measures",
                "min_poi_obstacle_distance_m", "element_inside_obstacle", "obstacle_contact"}
# Measured 0.0130 m RMS (max 0.024 m) over the first 20 s of paper-circle.
POI_RMS_BOUND_M = 0.05


@pytest.fixture(scope="module")
@slow_fixture
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    sc = scn.with_run(scn.load("paper-circle"), "test", duration=20.0)
    rc = run_compare(sc, out)
    return rc, out, json.loads((out / "comparison.json").read_text())


def test_both_runs_complete_and_write_their_outputs(compared):
    rc, out, rep = compared
    assert rc == 0 and rep["both_completed"] is True
    for backend in ("kinematic", "mujoco"):
        assert (out / backend / "trajectory.npz").is_file()
        assert json.loads((out / backend / "summary.json").read_text())["backend"] == backend
        assert rep["backends"][backend]["status"] == "completed"
    for name in ("comparison.md", "comparison.json", "compare_xy.png", "compare_gamma.png"):
        assert (out / name).is_file(), name


def test_comparison_has_the_fields(compared):
    _, out, rep = compared
    assert {"scenario", "poi_difference", "backends", "both_completed"} <= rep.keys()
    assert {"rms_m", "max_m", "common_span_s", "samples"} <= rep["poi_difference"].keys()
    for b in ("kinematic", "mujoco"):
        r = rep["backends"][b]
        assert BACKEND_KEYS <= r.keys(), b
        assert len(r["max_abs_gamma_deg"]) == 2
        assert len(r["axle_slip"]["rms_m_s"]) == len(r["axle_slip"]["max_abs_m_s"]) == 3
        assert r["element_inside_obstacle"] is False
    md = (out / "comparison.md").read_text()
    assert "| quantity | kinematic | mujoco |" in md and "PoI difference" in md


def test_backends_agree_on_the_poi_path(compared):
    d = compared[2]["poi_difference"]
    assert d["samples"] == 201 and d["common_span_s"] == pytest.approx(20.0)
    assert math.isfinite(d["rms_m"]) and 0.0 < d["rms_m"] < POI_RMS_BOUND_M
    assert d["rms_m"] <= d["max_m"] < 2 * POI_RMS_BOUND_M


def test_slip_is_zero_kinematic_and_small_in_mujoco(compared):
    b = compared[2]["backends"]
    assert b["kinematic"]["axle_slip"]["rms_m_s"] == [0.0, 0.0, 0.0]
    assert b["kinematic"]["axle_slip"]["max_abs_m_s"] == [0.0, 0.0, 0.0]
    rms = b["mujoco"]["axle_slip"]["rms_m_s"]
    assert all(0.0 <= v < 0.01 for v in rms), rms


def test_body_distance_is_physical(compared):
    b = compared[2]["backends"]
    for r in b.values():
        assert 0.0 < r["min_body_obstacle_distance_m"] < 5.0
    # The MuJoCo bodies have width: they come closer than the kinematic centre line.
    assert (b["mujoco"]["min_body_obstacle_distance_m"]
            <= b["kinematic"]["min_body_obstacle_distance_m"])
    assert b["mujoco"]["obstacle_contact"] is False


@pytest.mark.parametrize("name", ["compare_xy.png", "compare_gamma.png"])
def test_figures_are_png(compared, name):
    data = (compared[1] / name).read_bytes()
    assert data[:8] == PNG_SIGNATURE and len(data) > 10_000


@pytest.mark.slow
def test_cli_compare(tmp_path):
    out = tmp_path / "cmp"
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "compare", "--duration", "5",
                        "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "| quantity | kinematic | mujoco |" in r.stdout
    assert "axle lateral slip" in r.stdout
    rep = json.loads((out / "comparison.json").read_text())
    assert rep["poi_difference"]["common_span_s"] == pytest.approx(5.0)


def test_poi_difference_uses_the_common_prefix():
    t = np.arange(0.0, 5.05, 0.1)
    a = {"t": t, "poi": np.zeros((len(t), 3))}
    b = {"t": t[:21], "poi": np.column_stack([np.full(21, 0.03), np.zeros((21, 2))])}
    d = poi_difference(a, b)
    assert d["samples"] == 21 and d["common_span_s"] == pytest.approx(2.0)
    assert d["rms_m"] == pytest.approx(0.03) and d["max_m"] == pytest.approx(0.03)


@pytest.mark.slow
def test_returns_1_when_a_run_stops_early(tmp_path):
    sc = scn.with_run(scn.load("paper-circle"), "test", duration=20.0,
                      jackknife_limit=math.radians(30))
    assert run_compare(sc, tmp_path) == 1
    rep = json.loads((tmp_path / "comparison.json").read_text())
    assert rep["both_completed"] is False
    assert {r["status"] for r in rep["backends"].values()} == {"jackknife"}
    assert (tmp_path / "compare_gamma.png").read_bytes()[:8] == PNG_SIGNATURE


@pytest.mark.slow
def test_a_controller_error_exits_3_as_run_does(tmp_path):
    # A controller that raises is status error on both backends: the exit table's 3.
    doc = {"run": {"name": "cmp-error", "duration": 1.5}, "control": {"path_speed": 0.15},
           "path": {"kind": "line"},
           "controller": {"kind": "tests.test_controller_faults:Raises"}}
    sc = scn.parse(doc, "test")
    assert run_compare(sc, tmp_path) == 3
    rep = json.loads((tmp_path / "comparison.json").read_text())
    assert {r["status"] for r in rep["backends"].values()} == {"error"}


def test_a_controller_failing_at_its_first_step_is_compared_without_a_traceback(tmp_path):
    # Neither log has an instant, so the MuJoCo log lacks its backend's own keys.
    doc = {"run": {"name": "cmp-none", "duration": 1.0}, "control": {"path_speed": 0.15},
           "path": {"kind": "line"},
           "controller": {"kind": "tests.test_controller_odd_faults:FailsAtOnce"}}
    assert run_compare(scn.parse(doc, "test"), tmp_path) == 3
    rep = json.loads((tmp_path / "comparison.json").read_text())
    assert rep["poi_difference"]["samples"] == 0
    assert rep["backends"]["mujoco"]["obstacle_contact"] is False
