"""Closed-loop runs with faults: graceful degradation, determinism, a one-lap soak."""

import tomllib

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.runner import simulate
from marv_mujoco.status import RunStatus

from .conftest import paper_doc

MOCAP = {"preset": "optitrack", "delay_steps": 1}
EVERYTHING = {"sensing": {"preset": "optitrack", "delay_steps": 2, "drop_rate": 0.1,
                          "command_drop_rate": 0.05, "obstacle_position_std": 0.05},
              "limits": {"enabled": True}}
MUJOCO_ONLY = {"wind": {"velocity": [0.3, -0.2], "gust_std": 0.2, "gust_time_constant": 3.0},
               "friction_patches": [{"center": [0.0, -2.0], "size": [1.0, 1.0],
                                     "friction": 0.1}]}


def _scenario(backend: str, seed: int = 0, **tables) -> scn.Scenario:
    return scn.parse(paper_doc({"backend": backend, "seed": seed}, **tables))


def _assert_same_log(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert np.array_equal(a[k], b[k], equal_nan=True), k


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
@pytest.mark.slow
def test_mocap_noise_and_one_period_delay_degrade_gracefully(backend, request):
    clean_sc, clean = request.getfixturevalue(
        "paper_run" if backend == "kinematic" else "paper_run_mujoco")
    res = simulate(_scenario(backend, sensing=MOCAP))
    assert res.status is RunStatus.COMPLETED, res.reason
    log, ref = res.log.arrays(), clean.log.arrays()
    assert np.degrees(np.abs(log["gamma"])).max() < 95.0
    # The controller really saw a different state...
    assert not np.array_equal(log["measured_tractor_pose"], log["tractor_pose"])
    # ...and the true path error stays within a few cm of the fault-free run's.
    assert log["path_error"].max() < ref["path_error"].max() + 0.03
    rms, ref_rms = (np.sqrt(np.mean(x["path_error"] ** 2)) for x in (log, ref))
    assert rms < 1.1 * ref_rms
    assert log["path_error"][-1] < 0.05
    poi, obs = log["poi"][:, :2], log["obstacles"]
    clearance = np.hypot(poi[:, None, 0] - obs[:, 0], poi[:, None, 1] - obs[:, 1]) - obs[:, 2]
    assert clearance.min() > 0.3


@pytest.mark.slow
def test_faults_on_with_a_fixed_seed_are_bit_identical_kinematic():
    sc = _scenario("kinematic", seed=3, **EVERYTHING)
    a, b = simulate(sc).log.arrays(), simulate(sc).log.arrays()
    _assert_same_log(a, b)
    other = simulate(_scenario("kinematic", seed=4, **EVERYTHING)).log.arrays()
    assert not np.array_equal(a["measured_tractor_pose"], other["measured_tractor_pose"])
    assert not np.array_equal(a["obstacles_believed"], other["obstacles_believed"])


@pytest.mark.slow
def test_faults_on_with_a_fixed_seed_are_bit_identical_mujoco():
    # Every fault at once, the whole 110 s: on the 0.1-friction patch the wheels spin and
    # the MARV stalls (it advances 0.06 m in 20 s), which the run reports and goes past.
    sc = _scenario("mujoco", seed=3, **EVERYTHING, **MUJOCO_ONLY)
    sc = scn.with_settings(sc, {"run.stop_on": []}, "the test")
    first, second = simulate(sc), simulate(sc)
    assert first.status is second.status is RunStatus.STALLED, first.reason
    assert first.reason == second.reason and "ran the full 110 s" in first.reason
    _assert_same_log(first.log.arrays(), second.log.arrays())
    assert "wind_velocity" in first.log.arrays()


def test_one_fault_stream_does_not_move_another():
    base = _scenario("kinematic", sensing={"drop_rate": 0.2})
    more = _scenario("kinematic", sensing={"drop_rate": 0.2, "command_drop_rate": 0.2,
                                           "position_std": 0.001})
    a, b = simulate(base).log.arrays(), simulate(more).log.arrays()
    assert len(a["t"]) == len(b["t"])
    assert np.array_equal(a["measurement_fresh"], b["measurement_fresh"])


def test_one_lap_soak_has_no_mujoco_warning_and_bounded_error(paper_run_mujoco):
    _sc, res = paper_run_mujoco
    warnings = res.backend.data.warning.number
    assert not warnings.any(), warnings
    log = res.log.arrays()
    err = log["path_error"]
    # Off the two avoidance detours (and 20 s to settle after each: the second
    # one overshoots by 12 cm), the PoI stays within 1 cm of the path (the
    # steady error on the circle is 2 mm); the detours stay under 0.75 m.
    active = log["avoidance_active"].astype(float)
    near = np.convolve(active, np.ones(200), mode="full")[: len(active)] > 0
    assert err[~near].max() < 0.01
    assert err.max() < 0.75


def test_fault_tables_survive_the_resolved_scenario_round_trip():
    sc = _scenario("mujoco", **EVERYTHING, **MUJOCO_ONLY,
                   ground={"friction": 0.7})
    text = scn.dumps(sc)
    again = scn.parse(tomllib.loads(text))
    for table in ("sensing", "limits", "wind", "ground", "friction_patches"):
        assert getattr(again, table) == getattr(sc, table), table


def test_an_absurd_fault_level_ends_the_run_as_a_failure_not_with_a_traceback():
    # 1e6 rad/s of rate noise is allowed by the loader (finite, within its range): the
    # controller asks for absurd commands, the drive's input range clamps them (flagged),
    # and the chain jackknifes within a second; the run stops there, its log kept.
    import copy
    import dataclasses

    from marv_mujoco import scenario as scn
    from marv_mujoco.runner import simulate
    from marv_mujoco.status import RunStatus

    doc = copy.deepcopy(scn.load("paper-circle").raw)
    doc["sensing"] = {"rate_std": 1e6}
    doc["run"]["backend"] = "kinematic"
    sc = scn.parse(doc)
    sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, duration=2.0))
    res = simulate(sc)
    assert res.status is RunStatus.JACKKNIFE and "jackknife" in res.reason
    assert res.log.n >= 1
    log = res.log.arrays()
    assert np.abs(log["tractor_command"]).max() > 100.0
    assert np.all(np.abs(log["tractor_applied"]) <= [1.5, 6.0]) and log["tractor_saturated"].any()
