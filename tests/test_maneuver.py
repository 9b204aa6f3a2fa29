"""Manoeuvres with cusps: geometry, the speed ramp, the parking and k-turn scenarios."""

import math

import numpy as np
import pytest

from marv_mujoco import metrics
from marv_mujoco import scenario as scn
from marv_mujoco.controllers import maneuver
from marv_mujoco.controllers.params import CuspDesign
from marv_mujoco.runner import simulate

from .conftest import slow_fixture


def on(name, backend, **settings):
    return scn.with_settings(scn.load(name), {"run.backend": backend, **settings}, "test")


def test_legs_merge_same_direction_segments_and_orient_backward_legs():
    man = scn.load("parking").path_geometry
    assert [leg.sign for leg in man.legs] == [1, -1]
    fwd, back = man.legs
    assert fwd.length == pytest.approx(3.8) and back.start == pytest.approx(3.8)
    assert back.length == pytest.approx(2.3 + 1.5 * math.pi / 2 + 2.5, abs=1e-4)
    # A backward leg's path faces the chain's way: against travel, from the bay out.
    p0 = back.path.at(0.0)
    assert (p0.x, p0.y) == pytest.approx((0.0, -4.0)) and p0.phi == pytest.approx(math.pi / 2)
    assert man.segment_ends[-1] == man.length
    assert np.diff(man.segment_ends).min() > 0


@pytest.mark.parametrize("s", np.linspace(0.0, 10.0, 21))
def test_progress_round_trips_through_at_and_closest(s):
    man = scn.load("parking").path_geometry
    p = man.at(float(s))
    assert man.closest(p.x, p.y, float(s)).s == pytest.approx(min(s, man.length), abs=1e-9)
    assert man.direction_at(float(s)) == (1 if s < 3.8 else -1)


def test_segments_that_do_not_join_are_refused():
    doc = scn.read_toml(scn.scenario_path("parking"), "scenario")
    doc["path"]["segments"][1]["start"] = [3.7, 0.0]
    with pytest.raises(scn.ScenarioError, match=r"path.segments.*starts 0.100 m from the end"):
        scn.parse(doc, "test")


@pytest.mark.parametrize("key, value, needle", [
    ("control.path_speed", -0.15, "must be > 0 with path.kind = \"segments\""),
    ("path.kind", "circle", "only with path.kind = \"segments\""),
    ("run.goal", [1.0], "expected [x, y]"),
])
def test_bad_manoeuvre_settings_name_the_key(key, value, needle):
    with pytest.raises(scn.ScenarioError) as e:
        scn.with_settings(scn.load("parking"), {key: value}, "test")
    assert needle in str(e.value)


def test_the_speed_profile_never_steps_more_than_the_ramp():
    design, ts = CuspDesign(), 0.1
    step = design.acceleration * ts
    for length in (0.3, 1.0, 5.0):
        remaining, last, seen = length, 0.0, []
        while remaining > design.switch_distance:
            v = maneuver.speed_limit(0.15, last, remaining, design, ts)
            assert abs(v - last) <= step + 1e-15
            seen.append(v)
            remaining -= v * ts
            last = v
        # Down to the creep speed at the switch: the step to -v_c is a T_s.
        assert last == pytest.approx(0.5 * step, rel=1e-9)
        assert max(seen) <= 0.15 and remaining > -1e-12


@pytest.fixture(scope="module", params=["kinematic", "mujoco"])
@slow_fixture
def parking(request):
    sc = on("parking", request.param)
    res = simulate(sc)
    return sc, res, res.log.arrays()


@pytest.mark.slow
def test_parking_reaches_its_goal(parking):
    sc, res, a = parking
    assert res.status.value == "completed", res.reason
    assert ("qpos" in a) == (sc.run.backend == "mujoco")  # the backend asked for
    s = metrics.run_summary(res, sc, a)
    assert s["goal_reached"] and s["goal_position_error_m"] < 0.15
    assert s["goal_heading_error_rad"] < 0.1
    assert not s["jackknife"] and max(s["max_abs_gamma_deg"]) < 60.0
    assert s["segments_reached"] == 4 and len(s["segment_durations_s"]) == 4
    assert sum(s["segment_durations_s"]) == pytest.approx(a["t"][-1] - a["t"][0], abs=0.11)
    if sc.run.backend == "mujoco":
        assert not a["obstacle_contact"].any()
        assert a["marv_obstacle_distance"].min() > 0.03


def cusp_rows(sc, a):
    legs = sc.path_geometry.legs
    return [int(np.argmax(a["path_s"] >= leg.start - 1e-9)) for leg in legs[1:]]


@pytest.mark.slow
def test_speed_is_continuous_through_each_cusp(parking):
    sc, _res, a = parking
    u = a["tractor_kinematic_ref"][:, 0]
    step = sc.controller.cusp.acceleration * sc.controller.sample_time
    rows = cusp_rows(sc, a)
    assert rows, "no cusp reached"
    for k in rows:
        window = slice(max(k - 10, 0), k + 10)
        assert np.sign(u[k - 1]) > 0 > np.sign(u[k])  # forward, then reversing
        assert np.abs(np.diff(u[window])).max() <= step * (1 + 1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_k_turn_completes(backend):
    sc = on("k-turn", backend)
    res = simulate(sc)
    assert res.status.value == "completed", res.reason
    a = res.log.arrays()
    assert ("qpos" in a) == (backend == "mujoco")
    s = metrics.run_summary(res, sc, a)
    assert s["segments_reached"] == len(sc.path.segments)
    assert len(cusp_rows(sc, a)) == 2
    u = a["tractor_kinematic_ref"][:, 0]
    step = sc.controller.cusp.acceleration * sc.controller.sample_time
    for k in cusp_rows(sc, a):
        assert np.abs(np.diff(u[k - 10:k + 10])).max() <= step * (1 + 1e-9)
    # It leaves facing -x, the way it came, within the 4 m corridor.
    assert math.cos(a["tractor_pose"][-1, 2]) == pytest.approx(-1.0, abs=1e-3)
    y = np.concatenate([a["tractor_pose"][:, 1], a["poi"][:, 1]])
    assert y.min() > -0.5 and y.max() < 3.5


def test_a_run_that_ends_before_its_goal_missed_it():
    sc = on("parking", "kinematic", **{"run.duration": 30.0})
    res = simulate(sc)
    assert res.status.value == "missed_goal"
    assert "before the PoI reached the end of its path" in res.reason


def test_a_goal_off_the_path_end_is_missed():
    sc = on("parking", "kinematic", **{"run.goal": [0.3, -4.0]})
    res = simulate(sc)
    assert res.status.value == "missed_goal" and "missed its goal" in res.reason
    assert not metrics.run_summary(res, sc)["goal_reached"]
