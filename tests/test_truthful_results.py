"""A run's status, reason and summary say what happened, and the loader refuses what cannot be.

Issue 27, "Results that say something untrue" and "Nonsense accepted": goals
on paths without an end, end-of-path judged on a projection, an undocumented
goal heading, the sweep's count of failures, the start check against the
judge's own hull, and keys that make no sense.
"""

import dataclasses
import math
import tomllib

import numpy as np
import pytest

from marv_mujoco import metrics
from marv_mujoco import scenario as scn
from marv_mujoco.cli import main
from marv_mujoco.runner import make_backend, simulate
from marv_mujoco.status import RunStatus

from .test_input_guards import refused, write_doc


def paper_doc(**tables):
    doc = tomllib.loads(scn.scenario_path("paper-circle").read_text())
    for table, values in tables.items():
        doc.setdefault(table, {}).update(values)
    return doc


def kin(doc, duration):
    doc.setdefault("run", {}).update(backend="kinematic", duration=duration)
    return doc


def reversing_polyline(**run):
    """A 3 m reversing line down the y axis, without obstacles, that the PoI ends at (0, 0)."""
    doc = kin(paper_doc(run=run), 40.0)
    doc.pop("obstacles", None)
    doc["path"] = {"kind": "polyline", "waypoints": [[0.0, 0.0], [0.0, 3.0]]}
    doc["initial"] = {"path_s": 3.0}
    return doc


def summary_of(doc):
    sc = scn.parse(doc)
    res = simulate(sc)
    return res, metrics.run_summary(res, sc)


# --- 1. a goal is judged where a path ends; a goal not reached never completes ----------

@pytest.mark.parametrize("path", [
    {"kind": "circle"},
    {"kind": "figure-eight"},
    {"kind": "line"},
    {"kind": "polyline", "waypoints": [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]], "closed": True},
])
def test_a_goal_on_a_path_without_an_end_is_refused(path):
    doc = paper_doc(run={"goal": [1.0, 0.0]})
    doc["path"] = path
    doc.pop("obstacles", None)
    doc.pop("initial", None)
    with pytest.raises(scn.ScenarioError, match=r"run.goal = \[1.0, 0.0\]: needs a path with an "
                                                r"end"):
        scn.parse(doc)


def test_a_goal_that_was_not_reached_is_missed_whatever_the_path():
    """A scenario built around the loader (an environment's, say) still cannot 'complete'."""
    sc = scn.parse(kin(paper_doc(), 2.0))
    sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, goal=(1.0, 0.0)))
    res = simulate(sc)
    assert res.status is RunStatus.MISSED_GOAL, res.reason
    assert metrics.run_summary(res, sc)["goal_reached"] is False


def test_goal_reached_in_the_summary_agrees_with_the_status_on_a_reversing_path():
    """The PoI reverses to s = 0: the summary judged 'at the end' against s = length."""
    res, s = summary_of(reversing_polyline(goal=[0.0, 0.0], goal_heading_deg=90.0))
    assert res.status is RunStatus.COMPLETED, res.reason
    assert s["goal_reached"] is True and s["goal_position_error_m"] < 0.15


def test_the_batched_environment_takes_a_goal_and_judges_it():
    # It refused run.goal until its judge had a goal check (batch_judge._end_code); the
    # verdicts are compared with the single environment's in tests/test_env_inputs.py.
    pytest.importorskip("gymnasium")
    from marv_mujoco.envs.vector import MarvFormationVectorEnv
    sc = scn.parse(reversing_polyline(goal=[0.0, 0.0]))
    env = MarvFormationVectorEnv(2, sc)
    assert env.judge.goal


# --- 2. the end of a path is where the element drove to, not where it projects ---------

def short_cusp(back_to):
    doc = kin(paper_doc(control={"path_speed": 0.15}), 25.0)
    doc.pop("obstacles", None)
    # 5 cm forward: a leg no longer than [cusp] switch_distance (1 cm) is refused at load.
    doc["path"] = {"kind": "segments", "segments": [
        {"kind": "line", "direction": "forward", "start": [0.0, 0.0], "end": [0.05, 0.0]},
        {"kind": "line", "direction": "backward", "start": [0.05, 0.0], "end": back_to}]}
    return doc


@pytest.mark.parametrize("back_to", [[0.0, 0.0], [-0.5, 0.0]])
def test_a_last_leg_shorter_than_the_chain_is_not_reached_by_projection(back_to):
    """The PoI starts 1.7 m past the end of the reversing leg: it projects onto the end."""
    res, s = summary_of(short_cusp(back_to))
    assert res.status is not RunStatus.COMPLETED, res.reason
    assert "reached the end" not in res.reason
    assert s["segments_reached"] == 1  # the forward 5 cm, not the leg it never drove
    assert s["path_error_final_m"] > 1.0


def test_a_real_arrival_at_the_end_still_completes():
    res, s = summary_of(reversing_polyline())
    assert res.status is RunStatus.COMPLETED and "reached the end" in res.reason, res.reason
    assert s["path_error_final_m"] < 0.05


def test_end_arrivals_need_the_instant_before_short_of_the_end_on_the_last_leg():
    from marv_mujoco.controllers import maneuver
    sc = scn.parse(short_cusp([0.0, 0.0]))
    path, end = sc.path_geometry, sc.path_geometry.length
    leg1 = path.legs[-1].start
    arrivals = maneuver.end_arrivals(path, [0.0, 0.005, end, end], 0.15)
    assert not arrivals.any()  # from leg 0 straight onto the end: a jump, not a drive
    assert maneuver.end_arrivals(path, [0.0, leg1 + 0.001, end], 0.15).tolist() == \
        [False, False, True]


# --- 3. a goal without goal_heading judges the position only ------------------------------

def test_a_goal_without_a_heading_is_judged_on_its_position_only():
    res, s = summary_of(reversing_polyline(goal=[0.0, 0.0]))
    assert res.status is RunStatus.COMPLETED, res.reason
    assert "rad" not in res.reason and "no run.goal_heading" in res.reason
    assert s["goal_reached"] is True and s["goal_heading_error_rad"] is None


def test_a_goal_heading_still_judges_the_heading():
    res, _ = summary_of(reversing_polyline(goal=[0.0, 0.0], goal_heading_deg=0.0))
    assert res.status is RunStatus.MISSED_GOAL and "1.571 rad off" in res.reason, res.reason


def test_a_goal_heading_without_a_goal_is_refused():
    with pytest.raises(scn.ScenarioError, match="run.goal_heading = .*needs run.goal"):
        scn.parse(paper_doc(run={"goal_heading_deg": 90.0}))


# --- 4. the sweep's closing line counts every failure -----------------------------------------

def test_the_sweep_line_counts_jackknifes_as_failures(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text('[sweep]\nbase = "paper-circle"\n[set]\n"run.duration" = 1.0\n'
                 '"run.backend" = "kinematic"\n"initial.gamma_deg" = [2.0, 2.0]\n'
                 '[grid]\n"run.jackknife_limit_deg" = [95.0, 1.0]\n')
    assert main(["sweep", str(p), "--workers", "1", "--out", str(tmp_path / "o"),
                 "--no-report"]) == 0
    out = capsys.readouterr().out
    assert "1 succeeded, 1 failed (1 jackknife)" in out, out


# --- 5. the start check is the judge's contact check ------------------------------------------

def contacts_at_start(sc):
    return make_backend(dataclasses.replace(sc, run=dataclasses.replace(
        sc.run, backend="kinematic"))).obstacle_contacts()


def test_an_obstacle_beside_a_tyre_is_refused():
    """(2.30, 1.69): outside radius + 0.19 m of the centre line, inside the tyre's square."""
    with pytest.raises(scn.ScenarioError, match=r"obstacles\[0\].*overlaps the initial MARV "
                                                r"pose: it touches the tractor"):
        scn.parse(paper_doc() | {"obstacles": [{"x": 2.30, "y": 1.69, "radius": 0.1}]})


def test_the_loader_refuses_exactly_what_the_judge_finds_touching_at_the_start():
    """Obstacles on a grid over the chain's start: refused iff the kinematic judge sees contact."""
    base = scn.parse(paper_doc())
    base = dataclasses.replace(base, obstacles=())
    accepted = refused_n = 0
    for x in np.linspace(1.2, 3.0, 10):
        for y in np.linspace(-0.2, 2.3, 12):
            doc = paper_doc()
            doc["obstacles"] = [{"x": float(x), "y": float(y), "radius": 0.1}]
            try:
                sc = scn.parse(doc)
            except scn.ScenarioError as exc:
                assert "touches" in str(exc), exc
                refused_n += 1
                sc = dataclasses.replace(base, obstacles=(scn.Obstacle(x=float(x), y=float(y),
                                                                       radius=0.1),))
                assert contacts_at_start(sc), (x, y)
                continue
            accepted += 1
            assert not contacts_at_start(sc), (x, y)
    assert accepted and refused_n


def test_an_obstacle_under_the_uav_taller_than_its_altitude_is_refused():
    sc = scn.parse(paper_doc())
    uav = scn.initial_conditions(sc)[2]
    doc = paper_doc()
    doc["obstacles"] = [{"x": float(uav[0]), "y": float(uav[1]), "radius": 0.1,
                         "height": float(uav[2]) + 1.0}]
    with pytest.raises(scn.ScenarioError, match="overlaps the UAV's start") as err:
        scn.parse(doc)
    # The message names what decides it (the height) and the UAV's hull, not the chain's.
    msg = str(err.value)
    assert f"'height': {float(uav[2]) + 1.0}" in msg and "make it lower than" in msg
    assert "chain_hull" not in msg and "tyres" not in msg


# --- 6. nonsense accepted --------------------------------------------------------------------

@pytest.mark.parametrize("table,values,needle", [
    ("avoidance", {"hitch_hold_deg": 200.0}, "avoidance.hitch_hold_deg = 200.0"),
    ("avoidance", {"hitch_band_deg": 500.0}, "avoidance.hitch_band_deg = 500.0"),
    ("avoidance", {"hitch_hold_deg": 30.0, "hitch_band_deg": 40.0}, "hitch_band_deg = 40.0"),
    ("avoidance", {"elements": "all", "hitch_hold_deg": 96.0}, "below run.jackknife_limit"),
    ("run", {"jackknife_limit_deg": 181.0}, "run.jackknife_limit_deg = 181.0"),
    ("avoidance", {"steady_gamma_limit_deg": 90.0}, "steady_gamma_limit_deg = 90.0"),
    ("run", {"goal": [1.0, 0.0], "goal_heading_tolerance_deg": 200.0},
     "goal_heading_tolerance_deg = 200.0"),
])
def test_hitch_angles_beyond_what_a_hitch_can_take_are_refused(table, values, needle):
    with pytest.raises(scn.ScenarioError) as e:
        scn.parse(paper_doc(**{table: values}))
    assert needle in str(e.value)


def test_hitch_angles_within_range_are_accepted():
    sc = scn.parse(paper_doc(avoidance={"elements": "all", "hitch_hold_deg": 90.0,
                                        "hitch_band_deg": 90.0},
                             run={"jackknife_limit_deg": 180.0}))
    assert math.isclose(sc.controller.avoidance.hitch_band, math.pi / 2)


@pytest.mark.parametrize("table,plain,value", [
    ("perception", "hue", 0.0),
    ("run", "jackknife_limit", 1.0),
    ("avoidance", "hitch_hold", 1.0),
    ("initial", "heading_offset", 0.0),
    ("shape", "beta", 0.1),
])
def test_a_key_given_both_plain_and_in_degrees_is_refused(table, plain, value):
    for values in ({plain: value, f"{plain}_deg": 10.0}, {f"{plain}_deg": 10.0, plain: value}):
        with pytest.raises(scn.ScenarioError, match=f"{table}.{plain} is given twice"):
            scn.parse(paper_doc(**{table: values}))


def test_a_key_given_twice_in_an_obstacle_is_refused():
    doc = paper_doc()
    doc["obstacles"][0]["radius_deg"] = 10.0
    with pytest.raises(scn.ScenarioError, match=r"obstacles\[0\].radius is given twice"):
        scn.parse(doc)


@pytest.mark.parametrize("kind", ["", " ", "\t"])
def test_an_empty_controller_flag_is_refused(tmp_path, capsys, kind):
    p = write_doc(tmp_path, kin(paper_doc(), 1.0))
    refused(capsys, ["run", str(p), "--controller", kind, "--out", str(tmp_path / "o")],
            "controller.kind")
    assert not (tmp_path / "o").exists()
