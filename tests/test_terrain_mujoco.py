"""The MuJoCo backend on terrain: the chain starts on the surface, its 3-D pose reads back."""

import math
import tomllib

import mujoco
import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.backends.mujoco_backend import SETTLE_TIME, MujocoBackend
from marv_mujoco.models import robots
from marv_mujoco.terrain import Surface

DEG = math.pi / 180.0
ROUGH = {"noise_amplitude": 0.02, "noise_wavelength": 1.0, "slope_deg": 5.0,
         "slope_direction_deg": -60.0, "resolution": 0.05}


def scenario(terrain, gamma_deg=(20.0, -15.0), **tables):
    doc = tomllib.loads(scn.scenario_path("paper-circle").read_text())
    doc.pop("obstacles", None)
    doc["terrain"] = terrain
    doc["initial"] = {**doc.get("initial", {}), "gamma_deg": list(gamma_deg)}
    doc.update(tables)
    return scn.parse(doc, "terrain-mujoco-test")


def placed(sc):
    """A backend reset to its placed, unsettled start (contacts computed)."""
    ic = scn.initial_conditions(sc)
    be = MujocoBackend(sc, *ic)
    m, d = be.model, be.data
    mujoco.mj_resetData(m, d)
    be._place_on_terrain(ic[0], ic[1])
    b = be._uav_q
    d.qpos[b:b + 3] = ic[2]
    d.qpos[b + 3:b + 7] = [math.cos(ic[3] / 2), 0.0, 0.0, math.sin(ic[3] / 2)]
    mujoco.mj_forward(m, d)
    return be, ic


def projected_headings(be):
    """Each body's x axis projected on the ground plane, its heading (independent of the code)."""
    xs = be.data.xmat[be._bodies].reshape(-1, 3, 3)[:, :, 0]
    return np.arctan2(xs[:, 1], xs[:, 0])


@pytest.mark.parametrize("terrain", [{"slope_deg": 10.0, "slope_direction_deg": 30.0}, ROUGH])
def test_chain_starts_on_the_surface_and_settles_without_a_jump(terrain):
    sc = scenario(terrain)
    be, ic = placed(sc)
    m, d = be.model, be.data
    # On the ground: no wheel deeper than 1.5 mm (rough: the ground's curvature under a tyre).
    assert d.ncon > 0 and d.contact.dist[:d.ncon].min() > -1.5e-3
    p0 = be.pose3d()
    start = be.observe()
    z = []
    for _ in range(round(SETTLE_TIME / m.opt.timestep)):
        mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        z.append(be.pose3d().z)
    dz = np.array(z) - p0.z
    assert np.max(np.abs(dz)) < 2e-3  # no drop, no bounce
    assert np.all(be.pose3d().wheel_contact)
    end = be.observe()
    assert math.hypot(end.marv.x0 - start.marv.x0, end.marv.y0 - start.marv.y0) < 5e-3
    # The backend's own start is this placement, settled.
    assert np.allclose(MujocoBackend(sc, *ic).pose3d().z, be.pose3d().z, atol=1e-9)


def test_start_heights_and_uav_above_the_terrain():
    sc = scenario(ROUGH)
    s = Surface(sc.terrain)
    be, ic = placed(sc)
    st = be.observe()
    assert st.marv.x0 == pytest.approx(ic[0][0], abs=1e-9)
    assert st.marv.y0 == pytest.approx(ic[0][1], abs=1e-9)
    # The axle midpoint lies on the line between its wheels' ground points (on rough
    # ground not on the surface itself).
    half = 0.5 * robots.pioneer().track * be.data.xmat[be._bodies[0]].reshape(3, 3)[:, 1]
    feet = np.array([ic[0][:2] + half[:2], ic[0][:2] - half[:2]])
    assert be.pose3d().z[0] == pytest.approx(float(np.mean(s.height(feet[:, 0], feet[:, 1]))),
                                             abs=1.5e-3)
    flat = scn.initial_conditions(scenario({"slope_deg": 0.0}))
    poi = sc.path_geometry.at(sc.initial.path_s)
    assert ic[2][2] - flat[2][2] == pytest.approx(float(s.height(poi.x, poi.y)), abs=1e-12)


def test_heading_on_a_10_deg_slope_is_the_ground_plane_heading():
    """A bent chain on a tilted plane: psi is each body's x axis projected, not hinge sums."""
    sc = scenario({"slope_deg": 10.0, "slope_direction_deg": 75.0}, gamma_deg=(35.0, -30.0))
    be, ic = placed(sc)
    st = be.observe()
    proj = projected_headings(be)
    assert np.allclose(np.remainder(st.marv.psi - proj + np.pi, 2 * np.pi) - np.pi, 0.0,
                       atol=1e-9)
    # Placed at the requested ground-plane hitch angles (the hinges' own angles differ).
    gamma = -np.diff(st.marv.psi)
    assert np.allclose(gamma, ic[1], atol=1e-7)
    hinges = be.data.qpos[be._hitch_q]
    assert np.max(np.abs(hinges - ic[1])) > 1e-3


@pytest.mark.parametrize("heading_deg, roll_deg, pitch_deg",
                         [(0.0, 0.0, -10.0), (90.0, -10.0, 0.0), (180.0, 0.0, 10.0)])
def test_pose3d_roll_and_pitch_on_a_plane(heading_deg, roll_deg, pitch_deg):
    """A straight chain on a 10 deg slope rising along +x: nose up is pitch < 0, left up roll > 0."""
    # 20 s at 0.15 m/s: the line stays on the 12 m grid (a longer run would leave it).
    sc = scenario({"slope_deg": 10.0, "size": [12.0, 12.0]}, gamma_deg=(0.0, 0.0),
                  path={"kind": "line", "start": [0.0, 0.0], "heading_deg": heading_deg},
                  run={"name": "paper-circle", "jackknife_limit_deg": 95.0, "duration": 20.0})
    be, _ = placed(sc)
    p = be.pose3d()
    assert np.allclose(p.roll, roll_deg * DEG, atol=1e-6)
    assert np.allclose(p.pitch, pitch_deg * DEG, atol=1e-6)
    s = Surface(sc.terrain)
    ground = be.data.site_xpos[be._axle_sites] - be._radii[:, None] * be.data.xmat[
        be._bodies].reshape(-1, 3, 3)[:, :, 2]
    assert np.allclose(p.z, s.height(ground[:, 0], ground[:, 1]), atol=1e-7)
    settled = MujocoBackend(sc, *scn.initial_conditions(sc)).pose3d()  # contacts seated
    assert np.all(settled.wheel_contact)
    assert np.allclose(settled.pitch, pitch_deg * DEG, atol=2e-3)


def test_wheel_contact_reads_mujocos_contacts():
    sc = scenario({"slope_deg": 5.0})
    be, _ = placed(sc)
    m, d = be.model, be.data
    d.qpos[be._tractor_q + 2] += 0.05  # lift the tractor (and the chain) off the ground
    mujoco.mj_forward(m, d)
    contact = be.pose3d().wheel_contact
    assert not contact[0].any()


def test_export_model_of_a_terrain_scene_carries_the_heightfield(tmp_path):
    """marv-sim export-model: one self-contained file that MuJoCo loads, the hfield inside."""
    import subprocess
    import sys

    import tomli_w

    np.save(tmp_path / "field.npy", np.add.outer(np.linspace(0, 1, 40), np.sin(np.arange(50.0))))
    doc = tomllib.loads(scn.scenario_path("paper-circle").read_text())
    doc.pop("obstacles", None)
    doc["terrain"] = {"file": "field.npy", "file_height_range": [0.0, 0.06], "slope_deg": 4.0,
                      "kerbs": [{"center": [-2.8, 0.0], "size": [0.6, 0.6], "height": 0.03,
                                 "shape": "ramp"}]}
    doc["friction_patches"] = [{"center": [1.0, 1.0], "size": [1.0, 1.0], "friction": 0.3}]
    src = tmp_path / "field.toml"
    src.write_text(tomli_w.dumps(doc))
    out = tmp_path / "export" / "scene.xml"
    out.parent.mkdir()
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "export-model", str(src), "-o",
                        str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.parent.iterdir()) == ["scene.xml"]  # nothing beside it
    m = mujoco.MjModel.from_xml_path(str(out))
    sc = scn.load(str(src))
    grid = Surface(sc.terrain).grid
    hf = m.geom("floor").dataid[0]
    n = grid.data.size
    start = m.hfield_adr[hf]
    assert (m.hfield_nrow[hf], m.hfield_ncol[hf]) == grid.data.shape
    assert np.array_equal(m.hfield_data[start:start + n], grid.data.ravel())
    assert np.allclose(m.hfield_size[hf], [*grid.half_size, grid.span, m.hfield_size[hf][3]])
    # Its keyframe is the settled start on the terrain.
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("initial").id)
    mujoco.mj_forward(m, d)
    be = MujocoBackend(sc, *scn.initial_conditions(sc))
    assert np.allclose(d.qpos, be.data.qpos, atol=1e-12)
