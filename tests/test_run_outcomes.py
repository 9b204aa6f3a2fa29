"""A run says how it really ended: collisions, stalls, the end of an open path, clamped commands."""

import json
import math

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.cli import main
from marv_mujoco.controllers import chain
from marv_mujoco.metrics import run_summary
from marv_mujoco.runner import simulate
from marv_mujoco.status import RunStatus
from marv_mujoco.sweep.execute import outcome


def paper(**settings):
    return scn.with_settings(scn.load("paper-circle"), settings, "the test")


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_driving_into_an_obstacle_is_a_collision_that_ends_the_run(backend):
    sc = paper(**{"run.backend": backend, "ablation.avoidance": False})
    res = simulate(sc)
    assert res.status is RunStatus.COLLISION, res.reason
    assert "touched obstacle 0" in res.reason and "at t = " in res.reason
    t_end = res.log.arrays()["t"][-1]
    assert 5.0 < t_end < 30.0  # stopped at the first contact (run.stop_on has collision)
    if backend == "mujoco":
        assert "pioneer3dx/" in res.reason  # a body of the MARV, by its geom's name
        assert res.log.arrays()["obstacle_contact"][-1, 0]


def test_the_kinematic_contact_is_the_hull_reaching_the_obstacle():
    """The first contact row is the first where a rectangle of the collision hull (the
    MJCF's collision geoms seen from above: chassis, box, tyres) reaches the obstacle."""
    sc = paper(**{"run.backend": "kinematic", "ablation.avoidance": False})
    log = simulate(sc).log.arrays()
    from marv_mujoco.models import robots
    hull = robots.chain_hull(2)
    elem, rects = [e for e, *_ in hull], [r for _, *r in hull]
    o = sc.obstacles[0]

    def gap(k):
        axles = np.vstack([log["tractor_pose"][k, :2], log["trailer_poses"][k, :, :2]])
        psi = np.concatenate([[log["tractor_pose"][k, 2]], log["trailer_poses"][k, :, 2]])
        return chain.footprint_distances(axles[elem], psi[elem], rects, (o.x, o.y)).min() \
            - o.radius

    assert gap(-1) < 0.0 < gap(-2)  # the last row is the first one touching


@pytest.mark.slow
def test_a_run_stuck_against_an_obstacle_stalls():
    """Contacts that do not stop the run (stop_on) leave the MARV pushing: it stalls.

    (With the paper's 95 deg limit the pushed chain jackknifes first, at t = 18 s.)
    """
    sc = paper(**{"run.backend": "mujoco", "ablation.avoidance": False,
                  "run.stop_on": ["stalled"], "run.jackknife_limit_deg": 170.0})
    res = simulate(sc)
    assert res.status is RunStatus.STALLED, res.reason
    assert "earlier, collision" in res.reason
    s = run_summary(res, sc)
    assert s["collisions"] >= 1 and res.log.arrays()["t"][-1] < sc.run.duration


@pytest.mark.slow
def test_stall_detection_counts_progress_over_the_window():
    """The paper run advances >= 1.4 m in every 20 s; demanding more than that stalls it."""
    assert simulate(paper(**{"run.backend": "kinematic"})).status is RunStatus.COMPLETED
    res = simulate(paper(**{"run.backend": "kinematic", "run.stall_fraction": 0.5}))
    assert res.status is RunStatus.STALLED and "less than 1.50 m" in res.reason, res.reason


def _polyline(path_s, speed=-0.15):
    doc = {"run": {"name": "open", "duration": 200.0, "backend": "kinematic"},
           "control": {"path_speed": speed},
           "path": {"kind": "polyline", "waypoints": [[0.0, 0.0], [6.0, 0.0]]},
           "initial": {"path_s": path_s}}
    return scn.parse(doc)


def test_reaching_the_end_of_an_open_path_completes_the_run():
    res = simulate(_polyline(6.0))
    assert res.status is RunStatus.COMPLETED and "reached the end of the path" in res.reason
    t = res.log.arrays()["t"][-1]
    assert 30.0 < t < 60.0  # 6 m at 0.15 m/s, not the whole 200 s


@pytest.mark.parametrize("path_s", [0.0, -1.0, 6.5])
def test_an_open_path_start_at_or_beyond_its_end_is_refused(path_s):
    with pytest.raises(scn.ScenarioError, match="initial.path_s"):
        _polyline(path_s)


def test_clamped_commands_are_logged_as_received_and_flagged():
    """A drive gain of 100 asks for > 9 m/s; the actuators receive their ctrlrange, flagged."""
    sc = paper(**{"run.backend": "mujoco", "pioneer_gains.ku": 100.0, "run.duration": 10.0,
                  "run.stop_on": []})
    log = simulate(sc).log.arrays()
    assert np.abs(log["tractor_command"][:, 0]).max() > 1.5
    assert np.abs(log["tractor_applied"][:, 0]).max() <= 1.5
    over = np.any(np.abs(log["tractor_command"]) > [1.5, 6.0], axis=1)
    assert over.any() and np.array_equal(log["tractor_saturated"], over)
    assert np.array_equal(log["tractor_applied"],
                          np.clip(log["tractor_command"], [-1.5, -6.0], [1.5, 6.0]))


def test_both_backends_clamp_alike():
    a = simulate(paper(**{"run.backend": "kinematic", "pioneer_gains.ku": 100.0,
                          "run.duration": 3.0, "run.stop_on": []})).log.arrays()
    assert np.abs(a["tractor_applied"][:, 0]).max() <= 1.5 and a["tractor_saturated"].any()


def test_the_sweep_success_rule_is_the_run_status():
    base = {"jackknife": False, "laps": 2.0}
    for status in RunStatus:
        got = outcome({**base, "collisions": 0}, status.value, closed_path=True)
        assert got["success"] == (status is RunStatus.COMPLETED)


def test_cli_exit_follows_the_status(tmp_path):
    rc = main(["run", "--backend", "kinematic", "--no-avoidance", "--no-plots", "--quiet",
               "--out", str(tmp_path / "o")])
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert rc == 1 and s["status"] == "collision"


def test_body_distance_is_the_true_distance_beyond_three_metres():
    import mujoco

    sc = paper(**{"run.duration": 1.0})
    res = simulate(sc)
    be = res.backend
    m, d = be.model, be.data
    for o in be._obs_geoms:
        brute = min(mujoco.mj_geomDistance(m, d, int(g), int(o), 100.0, None)
                    for g in be._marv_geoms)
        assert be._min_distance(be._marv_geoms, int(o)) == pytest.approx(brute, abs=1e-9)
    far = res.log.arrays()["uav_obstacle_distance"]
    assert far.max() > 3.0 and math.isfinite(far.max())
