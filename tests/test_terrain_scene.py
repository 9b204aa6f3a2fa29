"""The terrain and payloads in the composed MuJoCo scene: MuJoCo touches Surface's heights."""

import math
import tomllib

import mujoco
import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.composer import PATCH_THICKNESS, compose, to_xml
from marv_mujoco.terrain import Surface

ROUGH = {"slope_deg": 8.0, "slope_direction_deg": 30.0, "noise_amplitude": 0.03,
         "noise_wavelength": 0.9, "noise_seed": 5, "rut_depth": 0.02, "rut_spacing": 1.2,
         "rut_width": 0.25, "bumps": [[-1.0, 1.0, 0.5, 0.08]], "resolution": 0.1,
         "kerbs": [{"center": [3.5, 0.5], "size": [0.6, 0.8], "height": 0.04, "yaw_deg": 20.0},
                   {"center": [-3.5, -0.5], "size": [0.8, 0.6], "height": 0.05,
                    "shape": "ramp", "yaw_deg": -35.0}]}


def terrain_scenario(terrain=None, **tables):
    doc = tomllib.loads(scn.scenario_path("paper-circle").read_text())
    doc.pop("obstacles", None)
    if terrain is not None:
        doc["terrain"] = terrain
    doc.update(tables)
    return scn.parse(doc, "terrain-test")


def compiled(sc):
    root, names = compose(sc)
    return mujoco.MjModel.from_xml_string(*to_xml(root)), names


def ray_down(m, d, x, y, top=50.0):
    """Height and geom of the first geom below (x, y) (the markers' group 1 excluded)."""
    gid = np.zeros(1, np.int32)
    groups = np.array([1, 0, 1, 1, 1, 1], np.uint8)
    dist = mujoco.mj_ray(m, d, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), groups, 1,
                         -1, gid)
    return top - dist, int(gid[0])


SLOPE = {"slope_deg": 12.0, "slope_direction_deg": 200.0, "slope_origin": [0.5, -1.0],
         "kerbs": ROUGH["kerbs"]}


@pytest.mark.parametrize("terrain", [ROUGH, SLOPE], ids=["rough", "slope"])
def test_heightfield_holds_the_grid_and_mj_ray_sees_surface_height(terrain):
    sc = terrain_scenario(terrain)
    s = Surface(sc.terrain)
    m, names = compiled(sc)
    hf = m.geom("floor")
    if terrain is SLOPE:  # a slope alone is the floor plane, tilted
        assert hf.type[0] == mujoco.mjtGeom.mjGEOM_PLANE and m.nhfield == 0
    else:
        assert hf.type[0] == mujoco.mjtGeom.mjGEOM_HFIELD
        assert np.array_equal(m.hfield_data, s.grid.data.ravel())  # not renormalised, rows kept
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ground = {m.geom(g).id for g in names.ground_geoms}
    rng = np.random.default_rng(2)
    lo = np.array(sc.terrain.center) - 0.45 * np.array(sc.terrain.size)
    hi = np.array(sc.terrain.center) + 0.45 * np.array(sc.terrain.size)
    pts = rng.uniform(lo, hi, (400, 2))
    # Points on and around the kerbs too, so both kinds of kerb are hit.
    for k in sc.terrain.kerbs:
        pts = np.vstack([pts, rng.uniform(np.array(k.center) - 0.5, np.array(k.center) + 0.5,
                                          (100, 2))])
    hits, on_kerb = [], 0
    for x, y in pts:
        z, g = ray_down(m, d, x, y)
        if g in ground:  # not under the UAV or a vehicle
            hits.append(z - float(s.height(x, y)))
            on_kerb += g in {m.geom(k).id for k in names.kerb_geoms}
    assert len(hits) > 550 and on_kerb > 40
    assert np.max(np.abs(hits)) <= 1e-6


def test_kerbs_alone_stand_on_the_plane_floor():
    sc = terrain_scenario({"kerbs": ROUGH["kerbs"]})
    m, names = compiled(sc)
    assert m.geom("floor").type[0] == mujoco.mjtGeom.mjGEOM_PLANE and m.nhfield == 0
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    s = Surface(sc.terrain)
    for k in sc.terrain.kerbs:
        z, g = ray_down(m, d, *k.center)
        assert g == m.geom(names.kerb_geoms[sc.terrain.kerbs.index(k)]).id
        assert abs(z - float(s.height(*k.center))) < 1e-9


def test_explicit_flat_terrain_composes_as_no_terrain():
    plain = to_xml(compose(terrain_scenario())[0])
    flat = to_xml(compose(terrain_scenario({"slope_deg": 0.0, "resolution": 0.05}))[0])
    assert plain[0] == flat[0]


def test_friction_patch_on_terrain_follows_the_ground():
    patch = {"center": [0.3, -2.5], "size": [1.6, 1.0], "friction": 0.2}
    sc = terrain_scenario(ROUGH, friction_patches=[patch])
    s = Surface(sc.terrain)
    m, names = compiled(sc)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    pid = m.geom(names.patch_geoms[0]).id
    assert m.geom_friction[pid, 0] == 0.2 and m.geom_priority[pid] == m.geom("floor").priority
    rng = np.random.default_rng(3)
    pts = rng.uniform([-0.45, -2.95], [1.05, -2.05], (200, 2))
    dz = []
    for x, y in pts:
        z, g = ray_down(m, d, x, y)
        if g == pid:
            dz.append(z - float(s.height(x, y)))
    assert len(dz) > 150
    assert np.max(np.abs(np.array(dz) - PATCH_THICKNESS)) < 1e-5


def test_payload_mass_and_centre_of_mass_in_the_compiled_model():
    loads = [{"payload_mass": 4.0, "payload_com": [0.05, 0.12]},
             {"payload_mass": 10.0, "payload_com": [-0.1, 0.2]}]
    base_m, base_names = compiled(terrain_scenario())
    m, names = compiled(terrain_scenario(None, trailers=loads))
    d0, d = mujoco.MjData(base_m), mujoco.MjData(m)
    mujoco.mj_forward(base_m, d0)
    mujoco.mj_forward(m, d)
    for i, load in enumerate(loads):
        b0, b = base_m.body(base_names.trailer_bodies[i]), m.body(names.trailer_bodies[i])
        assert m.body_mass[b.id] == pytest.approx(base_m.body_mass[b0.id] + load["payload_mass"])
        # The load sits at payload_com from the axle midpoint (in the body's frame).
        axle = base_m.site_pos[base_m.site(base_names.axle_sites[i + 1]).id]
        load_pos = axle + np.array([load["payload_com"][0], 0.0, load["payload_com"][1]])
        m0 = base_m.body_mass[b0.id]
        want = (m0 * base_m.body_ipos[b0.id] + load["payload_mass"] * load_pos) / (
            m0 + load["payload_mass"])
        assert np.allclose(d.xipos[b.id] - d.xpos[b.id], d.xmat[b.id].reshape(3, 3) @ want,
                           atol=1e-9)
    # The whole chain's subtree mass and centre of mass, analytically.
    root0, root = base_m.body(base_names.tractor_body).id, m.body(names.tractor_body).id
    added = sum(ld["payload_mass"] for ld in loads)
    assert m.body_subtreemass[root] == pytest.approx(base_m.body_subtreemass[root0] + added)
    pos = [d0.xpos[base_m.body(base_names.trailer_bodies[i]).id]
           + d0.xmat[base_m.body(base_names.trailer_bodies[i]).id].reshape(3, 3)
           @ (base_m.site_pos[base_m.site(base_names.axle_sites[i + 1]).id]
              + np.array([ld["payload_com"][0], 0.0, ld["payload_com"][1]]))
           for i, ld in enumerate(loads)]
    com = (base_m.body_subtreemass[root0] * d0.subtree_com[root0]
           + sum(ld["payload_mass"] * p for ld, p in zip(loads, pos, strict=True))) \
        / m.body_subtreemass[root]
    assert np.allclose(d.subtree_com[root], com, atol=1e-9)


def test_payload_inertia_is_a_solid_box_joined_by_parallel_axes():
    from marv_mujoco.terrain_scene import PAYLOAD_HALF, payload_inertial
    mass, com, full = payload_inertial(2.0, (0, 0, 0), (0.1, 0.2, 0.3), 2.0, (1.0, 0.0, 0.0))
    hx, hy, hz = PAYLOAD_HALF
    assert mass == 4.0 and com == [0.5, 0.0, 0.0]
    assert full[0] == pytest.approx(0.1 + 2 / 3 * (hy ** 2 + hz ** 2))
    assert full[1] == pytest.approx(0.2 + 2 / 3 * (hx ** 2 + hz ** 2) + 2 * 2 * 0.25)
    assert full[3:] == [0.0, 0.0, 0.0] and math.isfinite(full[2])


def test_bodies_touch_the_heightfields_as_the_wheels_do():
    """A chassis or tray that high-centres on a bump meets the ground (no speed-up by filtering)."""
    patch = {"center": [0.3, -2.5], "size": [1.0, 1.0], "friction": 0.2}
    m, names = compiled(terrain_scenario(ROUGH, friction_patches=[patch]))

    def collide(a, b):
        return bool(m.geom_contype[a] & m.geom_conaffinity[b]
                    or m.geom_contype[b] & m.geom_conaffinity[a])

    ground = [m.geom("floor").id, m.geom(names.patch_geoms[0]).id,
              *(m.geom(k).id for k in names.kerb_geoms)]
    root = m.body_rootid[m.body(names.tractor_body).id]
    chain_geoms = [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == root
                   and m.geom_group[g] == 3]
    assert len(chain_geoms) == 10  # 6 tyres, the caster, the chassis and 2 trays
    assert all(collide(g, h) for g in chain_geoms for h in ground)
