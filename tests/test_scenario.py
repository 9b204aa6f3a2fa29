"""Scenario loading: the built-ins resolve, bad input is named precisely, copies round-trip."""

import subprocess
import sys
import tomllib

import pytest
import tomli_w

from marv_mujoco import scenario as scn
from marv_mujoco.controllers.params import ControllerParams


@pytest.mark.parametrize("name", scn.BUILTIN)
def test_builtins_load(name):
    sc = scn.load(name)
    assert sc.run.name == name


def test_paper_scenario_has_the_section4_values():
    c = scn.load("paper-circle").controller
    d = ControllerParams()
    assert c.path_speed == -0.15 and c.sample_time == 0.1
    assert c.geometry.hitch_offsets == (0.30, 0.28) and c.geometry.trailer_lengths == (0.455, 0.455)
    assert c.geometry.poi_offset == 0.20
    assert c.pioneer == d.pioneer and c.bebop == d.bebop and c.formation == d.formation
    assert c.potential == d.potential and c.gain_adjustment == d.gain_adjustment
    assert (c.pioneer_gains.ku, c.pioneer_gains.kw) == (4.0, 4.0)


def base_doc():
    return tomllib.loads(scn.scenario_path("paper-circle").read_text())


def write(tmp_path, doc):
    p = tmp_path / "bad.toml"
    p.write_text(tomli_w.dumps(doc))
    return p


CASES = {
    "unknown key": (lambda d: d["potential"].update(K_obz=1.0), ["potential.K_obz", "K_obs"]),
    "unknown table": (lambda d: d.update(wheels={"r": 1.0}), ["wheels", "allowed"]),
    "wrong type": (lambda d: d["pioneer_gains"].update(ku="four"), ["pioneer_gains.ku", "'four'", "number"]),
    "non-positive gain": (lambda d: d["pioneer_gains"].update(kw=-1.0), ["pioneer_gains.kw", "-1.0", "> 0"]),
    "zero gain list": (lambda d: d["formation"].update(K2f=[1, 1, 0, 2, 2, 2]), ["formation.K2f", "> 0"]),
    "non-positive length": (lambda d: d["marv"].update(trailer_lengths=[0.455, 0.0]), ["marv.trailer_lengths", "> 0"]),
    "wrong count": (lambda d: d.setdefault("pioneer", {}).update(theta=[1.0, 2.0]), ["pioneer.theta", "exactly 6"]),
    "bool for number": (lambda d: d["potential"].update(U_d=True), ["potential.U_d", "True"]),
    "obstacle on the MARV": (lambda d: d["obstacles"].append({"x": 2.0, "y": 0.5, "radius": 0.2}),
                             ["obstacles[2]", "overlaps the initial MARV pose"]),
    "too few waypoints": (lambda d: d.update(path={"kind": "polyline", "waypoints": [[0.0, 0.0]]}),
                          ["path.waypoints", "at least 2"]),
    "bad path kind": (lambda d: d["path"].update(kind="spiral"), ["path.kind", "circle, line"]),
    "singular beta": (lambda d: d.setdefault("shape", {}).update(beta_deg=90.0), ["shape.beta", "undefined"]),
    "zero speed": (lambda d: d["control"].update(path_speed=0.0), ["control.path_speed", "non-zero"]),
    "odd exponent": (lambda d: d["potential"].update(n=3), ["potential.n", "even"]),
    "coarse dt": (lambda d: d["run"].update(dt=0.05), ["run.dt", "0.01"]),
    "tip angle of 90 deg": (lambda d: d["run"].update(tip_angle_deg=90.0),
                            ["run.tip_angle_deg", "90.0", "0..90 deg", "pitch"]),
    "zero tip angle": (lambda d: d["run"].update(tip_angle_deg=0.0), ["run.tip_angle", "> 0"]),
    "negative wheel-off time": (lambda d: d["run"].update(wheel_off_time=-0.1),
                                ["run.wheel_off_time", "-0.1", ">= 0"]),
    "negative UAV clearance": (lambda d: d["run"].update(uav_clearance=-0.01),
                               ["run.uav_clearance", "-0.01", ">= 0"]),
    "UAV starting on the floor": (lambda d: d.setdefault("shape", {}).update(beta_deg=2.0),
                                  ["run.uav_clearance", "0.05", "0.022 m above the ground",
                                   "raise shape.beta"]),
    "unknown elements": (lambda d: d.update(avoidance={"elements": "body"}),
                         ["avoidance.elements", "'body'", "poi, all"]),
    "zero clearance": (lambda d: d.update(avoidance={"element_clearance": 0.0}),
                       ["avoidance.element_clearance", "> 0"]),
    "unknown goal element": (lambda d: d["run"].update(goal_element="uav"),
                             ["run.goal_element = 'uav'", "allowed: poi, tractor"]),
    "goal element without a goal": (lambda d: d["run"].update(goal_element="tractor"),
                                    ["run.goal_element = 'tractor'", "needs run.goal"]),
}


@pytest.mark.parametrize("case", CASES)
def test_bad_scenarios_name_file_key_value_and_rule(tmp_path, case):
    mutate, needles = CASES[case]
    doc = base_doc()
    mutate(doc)
    p = write(tmp_path, doc)
    with pytest.raises(scn.ScenarioError) as exc:
        scn.load(str(p))
    msg = str(exc.value)
    assert str(p) in msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"


@pytest.mark.parametrize("case", ["unknown key", "wrong type", "obstacle on the MARV", "too few waypoints"])
def test_cli_exits_2_without_traceback(tmp_path, case):
    mutate, needles = CASES[case]
    doc = base_doc()
    mutate(doc)
    p = write(tmp_path, doc)
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", str(p), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and needles[0] in r.stderr
    assert not (tmp_path / "o").exists()


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(scn.ScenarioError, match="no such scenario"):
        scn.load(str(tmp_path / "nope.toml"))
    p = tmp_path / "x.toml"
    p.write_text("[path\nkind=1")
    with pytest.raises(scn.ScenarioError, match="not valid TOML"):
        scn.load(str(p))


@pytest.mark.parametrize("name", scn.BUILTIN)
def test_resolved_copy_round_trips(tmp_path, name):
    sc = scn.load(name)
    p = tmp_path / "resolved.toml"
    p.write_text(scn.dumps(sc))
    back = scn.load(str(p))
    assert back.controller == sc.controller and back.run == sc.run
    assert back.path == sc.path and back.initial == sc.initial and back.obstacles == sc.obstacles


def test_initial_pose_puts_poi_on_path_facing_away_from_travel():
    import math

    from marv_mujoco.controllers import chain
    sc = scn.load("paper-circle")
    tractor, gamma, uav, yaw = scn.initial_conditions(sc)
    psi = [tractor[2], tractor[2] - gamma[0], tractor[2] - gamma[0] - gamma[1]]
    axles = chain.axle_positions(tractor[0], tractor[1], psi, sc.controller.geometry)
    poi = chain.poi_position(*axles[-1], psi[-1], 0.2)
    assert poi == pytest.approx((2.0, 0.0), abs=1e-12)
    assert psi[-1] == pytest.approx(math.pi / 2)  # reversing clockwise faces +y
    assert uav[2] == pytest.approx(1.5 * math.sin(math.radians(60)))


def test_scenario_carries_its_built_path_and_it_follows_replace():
    import dataclasses

    from marv_mujoco.controllers.paths import CirclePath
    sc = scn.load("paper-circle")
    assert sc.path_geometry == CirclePath(0.0, 0.0, 2.0)
    assert sc.path_geometry is sc.path_geometry  # built once, not per access
    moved = dataclasses.replace(sc, path=dataclasses.replace(sc.path, radius=3.0))
    assert moved.path_geometry.radius == 3.0 and sc.path_geometry.radius == 2.0


def test_with_run_switches_and_validates():
    sc = scn.load("paper-circle")
    k = scn.with_run(sc, "--backend", backend="kinematic", duration=5.0)
    assert (k.run.backend, k.run.duration) == ("kinematic", 5.0)
    assert k.controller == sc.controller and k.obstacles == sc.obstacles
    with pytest.raises(scn.ScenarioError, match=r"--backend.*run\.backend.*'physx'.*mujoco, kinematic"):
        scn.with_run(sc, "--backend", backend="physx")
    with pytest.raises(scn.ScenarioError, match=r"run\.duration"):
        scn.with_run(sc, "--duration", duration=-1.0)


def test_with_settings_keeps_a_change_made_behind_the_document():
    """A replaced run is re-resolved from what it is, not silently undone by its file."""
    import dataclasses
    sc = scn.load("paper-circle")
    edited = dataclasses.replace(sc, run=dataclasses.replace(sc.run, duration=20.0),
                                 obstacles=())
    k = scn.with_run(edited, "--backend", backend="kinematic")
    assert (k.run.duration, k.obstacles, k.run.backend) == (20.0, (), "kinematic")
    assert k.controller == sc.controller and k.path == sc.path
    with pytest.raises(scn.ScenarioError, match=r"run\.duration"):  # and still validated
        scn.with_run(dataclasses.replace(sc, run=dataclasses.replace(sc.run, duration=0.01)),
                     "--backend", backend="kinematic")


def test_every_builtin_parses_back_from_its_resolved_document():
    for name in scn.BUILTIN:
        sc = scn.load(name)
        assert scn.parse(tomllib.loads(scn.dumps(sc)), sc.source) == sc, name


def test_the_camera_rate_binds_only_a_camera_that_runs():
    doc = {"path": {"kind": "circle"}, "control": {"sample_time": 1.0}}
    assert scn.parse(doc).controller.sample_time == 1.0
    with pytest.raises(scn.ScenarioError, match=r"perception\.rate_hz = 5\.0: must divide"):
        scn.parse({**doc, "perception": {"enabled": True}})
