"""Wind on the UAV, ground friction and friction patches in the MuJoCo scene."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.backends.mujoco_backend import MujocoBackend
from marv_mujoco.controllers.state import Commands
from marv_mujoco.disturbances import GustProcess, WindSpec
from marv_mujoco.runner import make_backend, simulate
from tests.conftest import on_backend, paper_doc

G = 9.81
TS = 0.1


def _doc(**tables) -> dict:
    return paper_doc({"backend": tables.pop("backend", "mujoco")}, **tables)


def _backend(**tables) -> MujocoBackend:
    sc = scn.parse(_doc(**tables))
    return make_backend(sc)


def _hold(be: MujocoBackend, tractor, periods: int) -> list:
    cmd = Commands(np.asarray(tractor, float), np.zeros(4))
    states = [be.observe()]
    for _ in range(periods):
        be.advance(cmd, TS)
        states.append(be.observe())
    return states


def test_steady_wind_drifts_a_hovering_uav_as_eq8_predicts():
    w = np.array([0.6, -0.4])
    sc = scn.parse(_doc(wind={"velocity": w.tolist()}))
    be = make_backend(sc)
    K = sc.controller.bebop.K
    k_drag = np.array([K[1], K[3]])  # K2, K4 of Table 1, 1/s
    states = _hold(be, [0.0, 0.0], 200)
    t = np.array([s.t for s in states])
    v = np.array([s.uav.vel[:2] for s in states])
    p = np.array([s.uav.pos for s in states])
    # Zero command: x_ddot = -K_v (x_dot - w)  =>  v = w (1 - exp(-K t)).
    v_exact = w * (1 - np.exp(-np.outer(t, k_drag)))
    assert np.abs(v - v_exact).max() < 0.005 * np.abs(w).max()
    x_exact = w * (t[:, None] - (1 - np.exp(-np.outer(t, k_drag))) / k_drag)
    assert np.abs(p[:, :2] - p[0, :2] - x_exact).max() < 0.01
    assert np.abs(p[:, 2] - p[0, 2]).max() < 1e-3  # horizontal wind: the height holds
    # The force is the drag of eq. (8) at the wind speed: m K_v w.
    f = be.data.xfrc_applied[be.model.body(be.names.uav_body).id, :3]
    assert np.allclose(f[:2], 0.503 * k_drag * w) and f[2] == 0.0


def test_gusts_are_a_stationary_gauss_markov_process():
    spec = WindSpec(velocity=(1.0, 0.0), gust_std=0.5, gust_time_constant=2.0)
    proc = GustProcess(spec, TS, seed=4)
    g = []
    for _ in range(40000):
        g.append(proc.current())
        proc.step()
    g = np.array(g) - spec.velocity
    a = math.exp(-TS / spec.gust_time_constant)
    # Effective sample size of an AR(1) series: n (1 - a) / (1 + a).
    n_eff = len(g) * (1 - a) / (1 + a)
    assert np.all(np.abs(g.mean(0)) < 4 * spec.gust_std / math.sqrt(n_eff))
    assert np.all(np.abs(g.std(0) / spec.gust_std - 1) < 4 / math.sqrt(2 * n_eff))
    lag1 = [np.corrcoef(g[:-1, i], g[1:, i])[0, 1] for i in range(2)]
    assert np.allclose(lag1, a, atol=4 * math.sqrt((1 - a * a) / len(g)))


def test_low_friction_patch_makes_the_wheels_slip():
    mu = 0.02
    patch = [{"center": [0.0, 0.0], "size": [10.0, 10.0], "friction": mu}]
    runs = {}
    for name, tables in (("floor", {}), ("patch", {"friction_patches": patch})):
        be = _backend(**tables)
        states = _hold(be, [0.3, 0.0], 10)
        slip = [be.wheel_slip()]
        for _ in range(10):
            be.advance(Commands(np.array([0.3, 0.0]), np.zeros(4)), TS)
            slip.append(be.wheel_slip())
        runs[name] = (be, states, np.abs(slip).max())
    be, states, slip_patch = runs["patch"]
    _, floor_states, slip_floor = runs["floor"]
    assert slip_floor < 0.005 < 0.05 < slip_patch
    # Friction bounds the traction: mean acceleration over 0.5 s <= mu g on the
    # patch, while on the floor the drive's own lag allows far more.
    assert states[5].marv.u0 / 0.5 <= mu * G
    assert floor_states[5].marv.u0 / 0.5 > 2 * mu * G
    # And the wheel-patch contacts really carry the patch's friction; the
    # caster (priority 2) stays a frictionless condim-1 contact.
    d, m = be.data, be.model
    pid = m.geom(be.names.patch_geoms[0]).id
    on_patch = [i for i in range(d.ncon) if pid in (d.contact.geom1[i], d.contact.geom2[i])]
    frictional = [i for i in on_patch if d.contact.dim[i] == 3]
    assert len(frictional) >= 6  # two drive wheels and four trailer wheels
    assert all(d.contact.friction[i, 0] == mu for i in frictional)
    assert all(d.contact.dim[i] == 1 for i in on_patch if i not in frictional)
    assert not any(m.geom("floor").id in (d.contact.geom1[i], d.contact.geom2[i])
                   for i in range(d.ncon))


def test_ground_friction_key_sets_the_floor():
    be = _backend(ground={"friction": 0.4})
    assert be.model.geom_friction[be.model.geom("floor").id, 0] == 0.4
    default = _backend()
    assert default.model.geom_friction[default.model.geom("floor").id, 0] == 1.0
    with pytest.raises(scn.ScenarioError, match=r"ground.friction = -0.4.*> 0"):
        scn.parse(_doc(ground={"friction": -0.4}))


@pytest.mark.parametrize("tables, key", [
    ({"wind": {"velocity": [1.0, 0.0]}}, "wind.velocity"),
    ({"wind": {"gust_std": 0.3}}, "wind.velocity"),
    ({"ground": {"friction": 0.5}}, "ground.friction"),
    ({"friction_patches": [{"center": [0, 0], "size": [1, 1], "friction": 0.1}]},
     "friction_patches"),
])
def test_kinematic_backend_refuses_mujoco_only_disturbances(tables, key):
    with pytest.raises(scn.ScenarioError, match="MuJoCo backend only") as e:
        scn.parse(_doc(backend="kinematic", **tables))
    assert key in str(e.value)
    # Also when the backend is switched after parsing (as the CLI and tests do).
    sc = on_backend(scn.parse(_doc(**tables)), "kinematic")
    with pytest.raises(scn.ScenarioError, match=key):
        make_backend(sc)


def test_wind_and_patch_are_seeded_and_logged():
    tables = {"wind": {"velocity": [0.3, 0.0], "gust_std": 0.2},
              "friction_patches": [{"center": [0.7, -1.9], "size": [1.0, 1.0], "friction": 0.05}]}
    sc = scn.parse(_doc(**tables))
    be = make_backend(sc)
    ref = GustProcess(sc.wind, TS, sc.run.seed)
    for _ in range(5):
        assert np.array_equal(be.extra_log()["wind_velocity"], ref.current())
        be.advance(Commands(np.zeros(2), np.zeros(4)), TS)
        ref.step()
    other = make_backend(dataclasses.replace(sc, run=dataclasses.replace(sc.run, seed=1)))
    assert not np.array_equal(other.extra_log()["wind_velocity"], ref.current())
    assert mujoco.mj_name2id(be.model, mujoco.mjtObj.mjOBJ_GEOM, "friction_patch0") >= 0


@pytest.mark.slow
def test_closed_loop_wind_leaves_the_velocity_error_eq34_predicts():
    # Eq. (34) cancels the model's drag but not the wind's force m K_v w, so the
    # velocity error settles where K_d (v_ref - v) + K_v w = 0:
    # v - v_ref = K_v w / K_d, on the plain circle between the two detours.
    w = np.array([0.4, -0.3])
    doc = _doc(wind={"velocity": w.tolist()})
    doc["run"]["duration"] = 56.0
    sc = scn.parse(doc)
    log = simulate(sc).log.arrays()
    steady = (log["t"] >= 40.0) & (log["t"] <= 55.0)
    assert not log["avoidance_active"][steady].any()
    K, Kd = sc.controller.bebop.K, np.asarray(sc.controller.uav.Kd)
    expected = np.array([K[1], K[3]]) * w / Kd[:2]
    err = (log["uav_velocity"][:, :2] - log["uav_velocity_ref"][:, :2])[steady]
    assert np.allclose(err.mean(0), expected, rtol=0.02)
    assert np.abs(log["uav_velocity"][steady, 2] - log["uav_velocity_ref"][steady, 2]).max() < 1e-3
