"""Every model and composed scene compiles and steps with quasi-random commands, warning-free."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.composer import compose, to_xml
from marv_mujoco.models import model_dir

ROBOTS = ("pioneer3dx", "trailer", "bebop")
MODEL_FILES = [*(f"{r}/{r}.xml" for r in ROBOTS), *(f"{r}/scene.xml" for r in ROBOTS),
               "arena.xml"]


def scenario_with(n, **geom):
    sc = scn.load("paper-circle")
    lengths = {"hitch_offsets": (0.30,) + (0.28,) * (n - 1), "trailer_lengths": (0.455,) * n}
    g = dataclasses.replace(sc.controller.geometry, **{**lengths, **geom})
    return dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, geometry=g))


def quasi_random_steps(m, d, seconds, hold=0.5):
    """Commands from an additive-recurrence (golden ratio) sequence inside ctrlrange."""
    alpha = np.array([(math.sqrt(5) - 1) / 2 * (k + 1) % 1 for k in range(m.nu)]) + 0.1
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    limited = m.actuator_ctrllimited.astype(bool)
    steps = round(hold / m.opt.timestep)
    for k in range(round(seconds / hold)):
        z = (0.5 + k * alpha) % 1.0
        d.ctrl[:] = np.where(limited, lo + z * (hi - lo), 0.0)
        mujoco.mj_step(m, d, steps)
    return [w.number for w in d.warning]


@pytest.mark.parametrize("name", MODEL_FILES)
def test_model_file_compiles_and_steps_without_warnings(name):
    m = mujoco.MjModel.from_xml_path(str(model_dir() / name))
    d = mujoco.MjData(m)
    if m.nkey:
        mujoco.mj_resetDataKeyframe(m, d, m.nkey - 1)
    warnings = quasi_random_steps(m, d, 10.0)
    assert sum(warnings) == 0, dict(zip([mujoco.mjtWarning(i).name for i in range(len(warnings))], warnings, strict=True))
    assert np.all(np.isfinite(d.qpos))


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_composed_scene_compiles_and_steps_without_warnings(n):
    root, names = compose(scenario_with(n))
    xml, assets = to_xml(root)
    m = mujoco.MjModel.from_xml_string(xml, assets)
    assert len(names.hitch_yaw_joints) == n and len(names.axle_sites) == n + 1
    d = mujoco.MjData(m)
    warnings = quasi_random_steps(m, d, 10.0)
    assert sum(warnings) == 0, warnings
    assert np.all(np.isfinite(d.qpos))


def test_drive_reproduces_eq6_on_flat_ground():
    """Composed tractor (its drive compensated for the servo lag) vs eq. (6), no trailers involved."""
    m = mujoco.MjModel.from_xml_path(str(model_dir() / "pioneer3dx" / "scene.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_step(m, d, 500)
    th = scn.load("paper-circle").controller.pioneer.theta
    d.ctrl[m.actuator("drive_u").id] = 0.3
    d.ctrl[m.actuator("drive_w").id] = 0.5
    mujoco.mj_step(m, d, 2000)
    mujoco.mj_forward(m, d)
    u, w = d.sensordata[m.sensor("axle_vel").adr[0]], d.sensordata[m.sensor("axle_gyro").adr[0] + 2]
    assert u == pytest.approx(0.3 / th[3], rel=0.01)  # steady state of eq. (6)
    assert w == pytest.approx(0.5 / th[5], rel=0.01)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_hitch_geometry_measured_from_mjdata(n):
    from marv_mujoco.backends.mujoco_backend import MujocoBackend
    from marv_mujoco.controllers.state import Commands

    sc = scenario_with(n)
    g = sc.controller.geometry
    be = MujocoBackend(sc, (0, 0, 0.3), (0.2,) * n, (0, 0, 1.3), 0.0)
    m, d = be.model, be.data
    for k in range(30):  # 3 s of reversing with a turn
        be.advance(Commands(np.array([-0.2, 0.3 * math.sin(0.3 * k)]), np.zeros(4)), 0.1)
    axles = [d.site_xpos[m.site(s).id] for s in be.names.axle_sites]
    hitches = [d.site_xpos[m.site(s.replace("axle", "hitch")).id] for s in be.names.axle_sites[:-1]]
    for i in range(n):
        lp = np.linalg.norm((axles[i] - hitches[i])[:2])
        li = np.linalg.norm((hitches[i] - axles[i + 1])[:2])
        assert lp == pytest.approx(g.hitch_offsets[i], abs=1e-3)
        assert li == pytest.approx(g.trailer_lengths[i], abs=1e-3)
    poi = d.site_xpos[m.site(be.names.poi_site).id]
    assert np.linalg.norm((poi - axles[-1])[:2]) == pytest.approx(g.poi_offset, abs=1e-3)


def test_unbuildable_lengths_are_rejected():
    with pytest.raises(scn.ScenarioError, match="trailer_lengths"):
        compose(scenario_with(2, trailer_lengths=(0.455, 0.15)))
    with pytest.raises(scn.ScenarioError, match="hitch_offsets"):
        compose(scenario_with(2, hitch_offsets=(0.1, 0.28)))


def test_free_joints_carry_the_bodies_without_offset():
    """The logged UAV position and tractor pose are those of the bodies themselves."""
    from marv_mujoco.backends.mujoco_backend import MujocoBackend
    sc = scenario_with(2)
    be = MujocoBackend(sc, *scn.initial_conditions(sc))
    m, d = be.model, be.data
    st = be.observe()
    assert np.allclose(d.xpos[m.body("bebop/bebop").id], st.uav.pos, atol=1e-12)
    assert st.uav.pos[2] == pytest.approx(1.5 * math.sin(math.radians(60)), abs=1e-3)
    axle = d.site_xpos[m.site("pioneer3dx/axle").id]
    assert axle[2] == pytest.approx(0.0975, abs=1e-3)  # resting on its tyres, not dropped


def test_each_robot_xml_holds_the_actuators_derived_for_the_paper_values():
    """The one Python place that derives the actuator numbers agrees with every XML copy."""
    from marv_mujoco.controllers.params import BebopModel, PioneerModel
    from marv_mujoco.models import robots

    m = mujoco.MjModel.from_xml_path(str(robots.PIONEER_XML))
    for name, act in zip(("drive_u", "drive_w"), robots.pioneer_drive(PioneerModel().theta),
                         strict=True):
        a = m.actuator(name)
        assert a.dynprm[0] == pytest.approx(act.time_constant, rel=1e-7)
        assert a.gainprm[0] == pytest.approx(act.gain, rel=1e-7)
        assert a.biasprm[2] == -act.kv
    dims = robots.pioneer()

    def coefs(name):
        adr = m.tendon_adr[m.tendon(name).id]
        return [m.wrap_prm[adr + k] for k in range(2)]

    assert coefs("forward") == pytest.approx([dims.wheel_radius / 2] * 2, rel=1e-15)
    assert coefs("turn") == pytest.approx([-dims.wheel_radius / dims.track,
                                           dims.wheel_radius / dims.track], rel=1e-15)
    b = mujoco.MjModel.from_xml_path(str(robots.BEBOP_XML))
    gains, drags = robots.bebop_actuators(BebopModel().K)
    for name, g in zip(("ux", "uy", "uz", "uyaw"), gains, strict=True):
        assert b.actuator(name).gainprm[0] == pytest.approx(g, rel=1e-7)
    for name, g in zip(("drag_x", "drag_y", "drag_z", "drag_yaw"), drags, strict=True):
        assert b.actuator(name).biasprm[2] == pytest.approx(-g, rel=1e-7)


def test_robot_numbers_are_read_from_the_models():
    """Dimensions other modules use come from the MJCF, checked against the compiled models."""
    from marv_mujoco.models import robots

    m = mujoco.MjModel.from_xml_path(str(robots.PIONEER_XML))
    p = robots.pioneer()
    assert p.wheel_radius == m.geom("left_tire").size[0]
    assert p.track == pytest.approx(m.body("left_wheel").pos[1] - m.body("right_wheel").pos[1])
    chassis = m.geom("chassis")
    assert p.footprint.rear == pytest.approx(chassis.pos[0] - chassis.size[0])
    assert p.footprint.front == pytest.approx(chassis.pos[0] + chassis.size[0])
    t = mujoco.MjModel.from_xml_path(str(robots.TRAILER_XML))
    tr = robots.trailer()
    assert tr.box_half_length == t.geom("box").size[0]
    assert tr.hitch_height == pytest.approx(tr.wheel_radius - t.site("axle").pos[2])
    b = mujoco.MjModel.from_xml_path(str(robots.BEBOP_XML))
    bb = robots.bebop()
    assert bb.mass == b.body("bebop").mass[0] and bb.izz == b.body("bebop").inertia[2]
    assert robots.chain_half_width() == max(p.footprint.half_width, tr.footprint.half_width)


@pytest.mark.parametrize("robot", ROBOTS)
def test_models_follow_menagerie_habits(robot):
    """Collision geoms in group 3 (and only they collide), visuals in 2, sites in 5, a home key."""
    m = mujoco.MjModel.from_xml_path(str(model_dir() / robot / f"{robot}.xml"))
    for g in range(m.ngeom):
        collides = m.geom_contype[g] != 0 or m.geom_conaffinity[g] != 0
        assert m.geom_group[g] == (3 if collides else 2), mujoco.mj_id2name(m, 5, g)
    assert m.nsite and all(m.site_group == 5)
    assert m.key("home").id == 0
    readme = (model_dir() / robot / "README.md").read_text()
    for needed in ("## Requirements", "## License", f"({robot}.png)"):
        assert needed in readme
    assert (model_dir() / robot / f"{robot}.png").is_file()


@pytest.mark.parametrize("act,axis,tau", [("drive_u", 0, "theta1/theta4"),
                                          ("drive_w", 1, "theta2/theta6")])
def test_drive_step_reaches_63_percent_at_the_identified_time_constant(act, axis, tau):
    """The transient, not only the steady state: 1 - 1/e of the step at theta1/theta4 (2 %)."""
    m = mujoco.MjModel.from_xml_path(str(model_dir() / "pioneer3dx" / "scene.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    th = scn.load("paper-circle").controller.pioneer.theta
    want = th[0] / th[3] if axis == 0 else th[1] / th[5]
    vel, gyro = m.sensor("axle_vel").adr[0], m.sensor("axle_gyro").adr[0] + 2
    d.ctrl[m.actuator(act).id] = 0.3
    ys = []
    for _ in range(3000):  # 3 s, sampled every physics step
        mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        ys.append(d.sensordata[vel if axis == 0 else gyro])
    ys = np.array(ys)
    final = ys[-1]
    k = int(np.argmax(ys >= (1 - math.exp(-1)) * final))
    t63 = (k + 1) * m.opt.timestep
    assert t63 == pytest.approx(want, rel=0.02), (tau, t63, want)


def test_terrain_scene_steps_without_warnings():
    """A rough field with ruts, a bump, both kinds of kerb, a patch and loaded trailers."""
    import tomllib

    from marv_mujoco.backends.mujoco_backend import MujocoBackend

    doc = tomllib.loads(scn.scenario_path("paper-circle").read_text())
    doc.pop("obstacles", None)
    doc["terrain"] = {"slope_deg": 6.0, "noise_amplitude": 0.02, "noise_wavelength": 0.8,
                      "rut_depth": 0.02, "rut_direction_deg": 30.0, "bumps": [[0.0, 1.5, 0.4, 0.05]],
                      "kerbs": [{"center": [0.0, -2.6], "size": [0.5, 1.0], "height": 0.03},
                                {"center": [-2.6, 0.0], "size": [1.0, 0.6], "height": 0.04,
                                 "shape": "ramp", "yaw_deg": 90.0}]}
    doc["friction_patches"] = [{"center": [-1.5, -1.5], "size": [1.0, 1.0], "friction": 0.3}]
    doc["trailers"] = [{"payload_mass": 3.0, "payload_com": [0.0, 0.1]},
                       {"payload_mass": 8.0, "payload_com": [0.05, 0.12]}]
    sc = scn.parse(doc, "terrain-scene")
    be = MujocoBackend(sc, *scn.initial_conditions(sc))  # settled on the surface
    m, d = be.model, be.data
    assert m.nhfield == 2 and m.nmesh >= 1
    warnings = quasi_random_steps(m, d, 10.0)
    assert sum(warnings) == 0, warnings
    assert np.all(np.isfinite(d.qpos))
