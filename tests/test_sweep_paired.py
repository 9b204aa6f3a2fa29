"""compare_backends sweeps: one job on both backends, and how far the two runs part."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.compare import poi_difference
from marv_mujoco.runner import simulate
from marv_mujoco.sweep import load, run_sweep
from marv_mujoco.sweep.execute import paired_outcome
from marv_mujoco.sweep.paired import Pair, gamma_divergence_deg, slip_rms


def _log(t, gamma):
    return {"t": np.asarray(t, float), "gamma": np.asarray(gamma, float)}


def test_gamma_divergence_is_the_largest_hitch_difference_on_a_common_span():
    t = np.linspace(0.0, 10.0, 101)
    a = _log(t, np.stack([np.sin(t), 0.1 * t], axis=1))
    # b: the second hitch 0.02 rad off, sampled twice as densely, and 5 s longer.
    tb = np.linspace(0.0, 15.0, 301)
    b = _log(tb, np.stack([np.sin(tb), 0.1 * tb + 0.02 * (tb > 4.0)], axis=1))
    assert gamma_divergence_deg(a, b) == pytest.approx(math.degrees(0.02), rel=1e-9)
    # Beyond a's end b is not compared: a jump after t = 10 s is not seen.
    b["gamma"][tb > 10.5, 0] += 1.0
    assert gamma_divergence_deg(a, b) == pytest.approx(math.degrees(0.02), rel=1e-9)
    # With b shorter, a's rows past b's end are not compared either.
    short = _log(t[:51], a["gamma"][:51])
    a["gamma"][60:, 1] += 0.5
    assert gamma_divergence_deg(a, short) == 0.0
    assert math.isnan(gamma_divergence_deg(a, _log([], np.zeros((0, 2)))))


def test_slip_rms_is_the_worst_axle():
    s = np.array([[0.0, 3.0], [0.0, -4.0]])
    assert slip_rms({"axle_lateral_slip": s}) == pytest.approx(math.sqrt(12.5))
    assert slip_rms({}) == 0.0


def test_a_pair_succeeds_only_when_both_runs_do():
    ok = ({"laps": 1.2}, "completed")
    jk = ({"laps": 0.3}, "jackknife")
    both = paired_outcome(Pair({}, "completed", "", (ok, ok)), closed_path=True)
    one = paired_outcome(Pair({}, "jackknife", "", (ok, jk)), closed_path=True)
    assert both == {"lap_completed": True, "collision": False, "success": True}
    assert one == {"lap_completed": False, "collision": False, "success": False}


def test_a_paired_row_is_both_runs_and_their_divergence(tmp_path):
    p = tmp_path / "pair.toml"
    p.write_text(textwrap.dedent("""
        [sweep]
        base = "paper-circle"
        compare_backends = true
        [set]
        "run.duration" = 3.0
        [grid]
        "control.path_speed" = [-0.3]
    """))
    res = run_sweep(load(p), tmp_path / "out", workers=1)
    (row,) = res.rows
    sc = scn.with_run(scn.load("paper-circle"), "test", duration=3.0)
    sc = scn.with_settings(sc, {"control.path_speed": -0.3}, "test")
    logs = {b: simulate(scn.with_run(sc, "test", backend=b)).log.arrays()
            for b in ("kinematic", "mujoco")}
    d = poi_difference(logs["kinematic"], logs["mujoco"])
    assert row["backend"] == "both" and row["status"] == "completed"
    assert row["kinematic_status"] == row["mujoco_status"] == "completed"
    assert row["poi_divergence_rms_m"] == d["rms_m"] and row["poi_divergence_max_m"] == d["max_m"]
    assert 0.0 < row["poi_divergence_rms_m"] < 0.05
    assert row["kinematic_axle_slip_rms_m_s"] == 0.0 < row["mujoco_axle_slip_rms_m_s"]
    assert row["gamma_divergence_max_deg"] == gamma_divergence_deg(logs["kinematic"],
                                                                    logs["mujoco"])
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Ideal kinematics against contact physics" in report


def test_a_pair_agrees_only_with_one_status_and_both_divergences_within_limits():
    from marv_mujoco.sweep.divergence import GAMMA_LIMIT_DEG, POI_LIMIT_M, agrees

    ok = {"kinematic_status": "completed", "mujoco_status": "completed",
          "poi_divergence_rms_m": POI_LIMIT_M, "gamma_divergence_max_deg": GAMMA_LIMIT_DEG}
    assert agrees(ok)
    # A physics run that tipped at once is close over its short span, but no agreement.
    assert not agrees({**ok, "mujoco_status": "tipped", "poi_divergence_rms_m": 0.001})
    assert not agrees({**ok, "poi_divergence_rms_m": POI_LIMIT_M * 1.001})
    assert not agrees({**ok, "gamma_divergence_max_deg": GAMMA_LIMIT_DEG * 1.001})
    assert not agrees({**ok, "poi_divergence_rms_m": math.nan})
