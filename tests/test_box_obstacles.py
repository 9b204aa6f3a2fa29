"""Box obstacles: footprint geometry, the potential's gradient, contacts and parsing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marv_mujoco.controllers import avoidance, footprints
from marv_mujoco.controllers.params import Obstacle, PotentialParams

from .conftest import paper_doc

BOX = Obstacle(1.0, -0.5, shape="box", size=(2.0, 0.6), yaw=0.4, height=0.5)


def _local(o, x, y):
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    return c * (x - o.x) + s * (y - o.y), -s * (x - o.x) + c * (y - o.y)


@pytest.mark.parametrize("u, v, want", [(1.5, 0.0, 0.5), (0.0, 0.7, 0.4), (1.3, 0.7, 0.5),
                                        (0.0, 0.0, -0.3), (0.9, 0.1, -0.1)])
def test_point_gap_is_the_analytic_distance(u, v, want):
    """Face, corner, centre and inside points, in the box's own frame."""
    c, s = math.cos(BOX.yaw), math.sin(BOX.yaw)
    x, y = BOX.x + c * u - s * v, BOX.y + s * u + c * v
    assert float(footprints.point_gap(BOX, x, y)) == pytest.approx(want, abs=1e-12)
    dx, dy = footprints.box_offset(BOX, x, y)
    assert math.hypot(dx, dy) == pytest.approx(max(want, 0.0), abs=1e-12)


def test_corners_lie_on_the_box():
    for cx, cy in footprints.box_corners(BOX):
        u, v = _local(BOX, cx, cy)
        assert (abs(u), abs(v)) == pytest.approx((1.0, 0.3))


@pytest.mark.parametrize("n, a, b", [(2, 0.3, 0.3), (4, 0.3, 0.5), (2, 0.5, 0.25)])
def test_box_potential_gradient_matches_finite_differences(n, a, b):
    p = PotentialParams(n=n, a_obs=a, b_obs=b)
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(200):
        x, y = BOX.x + rng.uniform(-2, 2), BOX.y + rng.uniform(-2, 2)
        if float(footprints.point_gap(BOX, x, y)) <= 1e-3:
            continue
        J = avoidance.potential_jacobian(x, y, BOX, p)
        fd = [(avoidance.potential(x + h, y, BOX, p) - avoidance.potential(x - h, y, BOX, p))
              / (2 * h),
              (avoidance.potential(x, y + h, BOX, p) - avoidance.potential(x, y - h, BOX, p))
              / (2 * h)]
        assert J == pytest.approx(fd, rel=1e-5, abs=1e-9)


def test_box_potential_is_one_inside_and_follows_the_sides():
    p = PotentialParams()
    assert avoidance.potential(BOX.x, BOX.y, BOX, p) == 1.0
    assert list(avoidance.potential_jacobian(BOX.x, BOX.y, BOX, p)) == [0.0, 0.0]
    # Two points 0.2 m off a long side, at the middle and near the end: same U (n = 2).
    c, s = math.cos(BOX.yaw), math.sin(BOX.yaw)
    u = [avoidance.potential(BOX.x + c * t - s * 0.5, BOX.y + s * t + c * 0.5, BOX, p)
         for t in (0.0, 0.9)]
    assert u[0] == pytest.approx(u[1], rel=1e-12)
    assert u[0] == pytest.approx(math.exp(-(0.2 / 0.3) ** 2), rel=1e-12)


def test_cylinder_potential_is_eq_20_bit_for_bit():
    p = PotentialParams(n=4, a_obs=0.35, b_obs=0.25)
    o = Obstacle(0.3, -1.2, radius=0.2)
    for x, y in ((0.1, -1.0), (0.9, 0.4), (-0.3, -1.5)):
        want = math.exp(-((x - o.x) / p.a_obs) ** p.n - ((y - o.y) / p.b_obs) ** p.n)
        assert avoidance.potential(x, y, o, p) == want
        u = want
        J = [-u * p.n * (x - o.x) ** (p.n - 1) / p.a_obs ** p.n,
             -u * p.n * (y - o.y) ** (p.n - 1) / p.b_obs ** p.n]
        assert list(avoidance.potential_jacobian(x, y, o, p)) == J


def _square(x, y, h, yaw=0.0):
    return footprints.box_corners(Obstacle(x, y, shape="box", size=(2 * h, 2 * h), yaw=yaw))


@pytest.mark.parametrize("other, want", [((3.0, 0.0, 1.0), 1.0), ((1.5, 0.0, 1.0), -0.5),
                                         ((3.0, 3.0, 1.0), math.sqrt(2.0)),
                                         ((0.0, 0.0, 0.2), -1.2)])
def test_polygon_gap_separated_and_overlapping(other, want):
    assert float(footprints.polygon_gap(_square(0, 0, 1), _square(*other))) == \
        pytest.approx(want, abs=1e-12)


def test_polygon_gap_rotated_corner_to_face():
    # A square turned 45 deg, its corner 0.1 m from the other's face.
    d = 1.0 + math.sqrt(2.0) + 0.1
    assert float(footprints.polygon_gap(_square(0, 0, 1), _square(d, 0, 1, math.pi / 4))) == \
        pytest.approx(0.1, abs=1e-12)


# -- scenarios and runs -------------------------------------------------------------

# A wall across the circle where paper-circle's first cylinder stands (-70 deg), radial.
WALL = {"x": 0.684, "y": -1.8794, "shape": "box", "size": [1.0, 0.2], "yaw_deg": -70.0,
        "height": 0.5}


def _load(tmp_path, doc):
    import tomli_w

    from marv_mujoco import scenario as scn
    p = tmp_path / "boxes.toml"
    p.write_text(tomli_w.dumps(doc))
    return scn.load(str(p))


def _wall_doc(**run):
    doc = paper_doc({})
    doc["obstacles"][0] = dict(WALL)
    doc["run"].update({"backend": "kinematic", "duration": 20.0, **run})
    doc.setdefault("ablation", {})["avoidance"] = False
    return doc


BAD = {
    "box without size": ({"shape": "box"}, ["obstacles[0].size", "both >= "]),
    "box with a zero side": ({"shape": "box", "size": [1.0, 0.0]}, ["obstacles[0].size"]),
    "box with a radius": ({"shape": "box", "size": [1.0, 0.2], "radius": 0.3},
                          ["obstacles[0].radius", "a box takes size, yaw"]),
    "cylinder with a size": ({"size": [1.0, 0.2]}, ["obstacles[0].size", "a cylinder takes radius"]),
    "cylinder with a yaw": ({"yaw_deg": 10.0}, ["obstacles[0].yaw", "10.0"]),
    "unknown shape": ({"shape": "sphere"}, ["obstacles[0].shape", "'sphere'", "cylinder, box"]),
    "box on the MARV": ({"x": 2.0, "y": 0.9, "shape": "box", "size": [0.3, 0.3]},
                        ["obstacles[0]", "overlaps the initial MARV pose", "'size': [0.3, 0.3]"]),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_box_values_are_one_line_naming_the_key(tmp_path, case):
    from marv_mujoco import scenario as scn
    change, needles = BAD[case]
    doc = paper_doc({})
    doc["obstacles"][0].update(change)
    with pytest.raises(scn.ScenarioError) as exc:
        _load(tmp_path, doc)
    msg = str(exc.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"


def test_a_box_on_the_start_pose_exits_2_without_traceback(tmp_path):
    import subprocess
    import sys

    import tomli_w
    doc = paper_doc({})
    doc["obstacles"][0].update({"x": 2.0, "y": 0.9, "shape": "box", "size": [0.3, 0.3]})
    p = tmp_path / "bad.toml"
    p.write_text(tomli_w.dumps(doc))
    r = subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", str(p), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "obstacles[0]" in r.stderr


def test_the_start_check_tests_the_box_not_its_centre(tmp_path):
    """A long box whose centre is 1 m clear of the tractor but whose end reaches it."""
    from marv_mujoco import scenario as scn
    doc = paper_doc({})
    doc["obstacles"][0].update({"x": 3.2, "y": 0.9, "shape": "box", "size": [3.0, 0.2]})
    with pytest.raises(scn.ScenarioError, match="overlaps the initial MARV pose"):
        _load(tmp_path, doc)
    doc["obstacles"][0].update({"size": [1.0, 0.2]})  # the same centre, shorter: clear
    _load(tmp_path, doc)


def test_a_kinematic_run_into_a_box_wall_is_a_collision_naming_the_box(tmp_path):
    from marv_mujoco.runner import simulate
    from marv_mujoco.status import RunStatus
    res = simulate(_load(tmp_path, _wall_doc()))
    assert res.status is RunStatus.COLLISION, res.reason
    assert "touched obstacle 0 (a box)" in res.reason
    log = res.log.arrays()
    assert log["obstacle_boxes"][0] == pytest.approx([1.0, 0.2, math.radians(-70.0)])
    assert np.isnan(log["obstacle_boxes"][1]).all() and np.isnan(log["obstacles"][0, 2])
    assert log["obstacles"][1, 2] == 0.15


def test_the_kinematic_box_contact_is_the_hull_overlapping_the_box(tmp_path):
    """The run stops on the first row where a hull rectangle overlaps the box's rectangle,
    and the summary's hull clearance says how far it reached in."""
    from marv_mujoco import clearance
    from marv_mujoco.controllers import chain
    from marv_mujoco.models import robots
    from marv_mujoco.runner import simulate
    sc = _load(tmp_path, _wall_doc())
    log = simulate(sc).log.arrays()
    hull = chain.Hull(robots.chain_hull(2))
    axles = np.concatenate([log["tractor_pose"][:, None, :2], log["trailer_poses"][:, :, :2]], 1)
    psi = np.concatenate([log["tractor_pose"][:, None, 2], log["trailer_poses"][:, :, 2]], 1)
    gaps = footprints.hull_box_gaps(hull, axles, psi, sc.obstacles[0]).min(axis=1)
    assert gaps[-1] < 0.0 and (gaps[:-1] >= 0.0).all()
    assert clearance.hull_obstacle_clearance(log, 2) == pytest.approx(gaps.min())


def test_the_paper_law_avoids_a_box_wall(tmp_path):
    from marv_mujoco import metrics
    from marv_mujoco.runner import simulate
    from marv_mujoco.status import RunStatus
    doc = _wall_doc()
    doc["ablation"]["avoidance"] = True
    sc = _load(tmp_path, doc)
    res = simulate(sc)
    assert res.status is RunStatus.COMPLETED, res.reason
    s = metrics.run_summary(res, sc)
    poi = res.log.arrays()["poi"]
    gaps = [float(footprints.point_gap(o, poi[:, 0], poi[:, 1]).min()) for o in sc.obstacles]
    assert s["min_poi_obstacle_distance_m"] == min(gaps)
    assert gaps[0] > 0.3  # the PoI kept off the wall's sides, not only its centre


def test_perceived_mode_refuses_an_unknown_box(tmp_path):
    from marv_mujoco import scenario as scn
    doc = paper_doc({})
    doc["obstacles"][0] = dict(WALL)
    doc["perception"] = {"enabled": True, "obstacles": "perceived"}
    with pytest.raises(scn.ScenarioError, match=r"obstacles\[0\]\.known.*known = true"):
        _load(tmp_path, doc)


def test_a_known_obstacle_reaches_the_controller_in_perceived_mode(tmp_path, monkeypatch):
    """Before perception confirms anything, the controller already has the known box."""
    from marv_mujoco import runner
    doc = paper_doc({})
    doc["obstacles"][0] = dict(WALL, known=True)
    doc["perception"] = {"enabled": True, "obstacles": "perceived"}
    doc["run"].update({"backend": "kinematic", "duration": 0.3})
    sc = _load(tmp_path, doc)
    seen = []
    real = runner.Guard.step

    def spy(self, state, mem, cfg):
        seen.append(cfg.obstacles)
        return real(self, state, mem, cfg)

    monkeypatch.setattr(runner.Guard, "step", spy)
    runner.simulate(sc)
    assert seen and all(obs[-1] == sc.obstacles[0] for obs in seen)
    assert all(not o.known for obs in seen for o in obs[:-1])  # the map's, before it


# -- the whole-chain task -----------------------------------------------------------

def test_the_chain_task_gradient_with_a_box_matches_finite_differences():
    """dU_c/dt along the chain's own motion at PoI velocity V equals J_c V with boxes."""
    import dataclasses

    from marv_mujoco.controllers import chain
    from marv_mujoco.controllers import chain_avoidance as ca
    from marv_mujoco.controllers.params import ControllerParams, MarvGeometry
    from marv_mujoco.models import robots
    from tests.test_chain_avoidance import advanced
    rng = np.random.default_rng(11)
    geom, p0 = MarvGeometry(), ControllerParams()
    hull = chain.Hull(robots.chain_hull(2))
    d = dataclasses.replace(p0.avoidance, elements="all", hitch_hold=math.radians(40.0))
    checked = 0
    for _ in range(300):
        psi = chain.headings(rng.uniform(-3, 3), rng.uniform(-0.8, 0.8, 2))
        axles = chain.axle_positions(0.0, 0.0, psi, geom)
        o = Obstacle(*(axles[rng.integers(3)] + rng.uniform(-0.5, 0.5, 2)), shape="box",
                     size=tuple(rng.uniform(0.05, 0.6, 2)), yaw=rng.uniform(-3, 3))
        task = ca.chain_task(0.0, 0.0, psi, geom, hull, (o,), p0.potential, d)
        if task.terms == 0 or task.clearance <= 1e-4:
            continue
        V, h = rng.normal(scale=0.2, size=2), 1e-6
        u_c = [ca.chain_task(*advanced(0.0, 0.0, psi, geom, V, dt), geom, hull, (o,),
                             p0.potential, d).U for dt in (h, -h)]
        assert task.J @ V == pytest.approx((u_c[0] - u_c[1]) / (2 * h), rel=1e-5, abs=1e-9)
        # The clearance is over the pairs in range: never below the hull's own gap.
        assert task.clearance >= float(footprints.hull_box_gaps(hull, axles, psi, o).min()) \
            - 1e-12
        checked += 1
    assert checked >= 40


def test_closest_points_are_on_both_polygons_and_as_far_as_the_gap():
    rng = np.random.default_rng(5)
    for _ in range(100):
        a = Obstacle(0.0, 0.0, shape="box", size=(1.0, 0.4), yaw=rng.uniform(-3, 3))
        b = Obstacle(*rng.uniform(-2, 2, 2), shape="box", size=tuple(rng.uniform(0.1, 1, 2)),
                     yaw=rng.uniform(-3, 3))
        P, Q = footprints.box_corners(a), footprints.box_corners(b)
        gap = float(footprints.polygon_gap(P, Q))
        p, q, dist = footprints.closest_points(P, Q)
        if gap <= 0.0:
            assert dist == 0.0
            continue
        assert dist == pytest.approx(gap, abs=1e-12)
        assert math.hypot(*(p - q)) == pytest.approx(dist, abs=1e-12)
        assert float(footprints.point_gap(a, *p)) == pytest.approx(0.0, abs=1e-12)
        assert float(footprints.point_gap(b, *q)) == pytest.approx(0.0, abs=1e-12)


def test_the_whole_chain_law_keeps_the_hull_off_a_box_wall(tmp_path):
    """A wall tangent outside the circle where the tractor swings wide: with a narrow
    potential (a = b = 0.1 m) the PoI's law alone lets the tractor hit it; the
    whole-chain task keeps every hull rectangle near its element clearance (0.15 m)."""
    from marv_mujoco import clearance
    from marv_mujoco.runner import simulate
    from marv_mujoco.status import RunStatus
    th, out = math.radians(-70.0), {}
    for elements in ("poi", "all"):
        doc = paper_doc({})
        doc["obstacles"] = [{"x": 2.3 * math.cos(th), "y": 2.3 * math.sin(th), "shape": "box",
                             "size": [0.8, 0.1], "yaw_deg": 20.0}]
        doc["run"].update({"backend": "kinematic", "duration": 30.0})
        doc["avoidance"] = {"elements": elements}
        doc["potential"].update(a_obs=0.1, b_obs=0.1)
        res = simulate(_load(tmp_path, doc))
        out[elements] = res.status, clearance.hull_obstacle_clearance(res.log.arrays(), 2)
    assert out["poi"][0] is RunStatus.COLLISION and out["poi"][1] < 0.0
    assert out["all"][0] is RunStatus.COMPLETED and out["all"][1] > 0.12


def test_the_environments_refuse_a_box_with_one_clear_error(tmp_path):
    """Their observation and the batched backend's contact check know discs only."""
    pytest.importorskip("gymnasium")
    from marv_mujoco import scenario as scn
    from marv_mujoco.envs.formation_env import MarvFormationEnv
    from marv_mujoco.envs.vector import MarvFormationVectorEnv
    sc = _load(tmp_path, _wall_doc())
    for make in (lambda: MarvFormationEnv(sc, backend="kinematic"),
                 lambda: MarvFormationVectorEnv(2, sc)):
        with pytest.raises(scn.ScenarioError, match=r'obstacles\[0\]\.shape = "box".*cylinders'):
            make()


def test_a_mujoco_run_into_a_box_wall_is_a_collision_naming_the_box(tmp_path):
    from marv_mujoco.runner import simulate
    from marv_mujoco.status import RunStatus
    res = simulate(_load(tmp_path, _wall_doc(backend="mujoco")))
    assert res.status is RunStatus.COLLISION, res.reason
    assert "touched obstacle 0 (a box)" in res.reason and "pioneer3dx/" in res.reason
    assert res.log.arrays()["obstacle_contact"][-1, 0]
