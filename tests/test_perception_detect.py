"""The detector on rendered frames of posed scenes: where it places obstacles, and what it rejects."""

import dataclasses
import math

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.backends.mujoco_backend import MujocoBackend
from marv_mujoco.backends.scene_pose import qpos_of_state, scene_layout
from marv_mujoco.controllers import MarvState, Obstacle, SystemState, UavState, chain
from marv_mujoco.models import robots
from marv_mujoco.perception.camera import CameraPose, Intrinsics, project
from marv_mujoco.perception.detect import Reason, SelfMask, body_parts, colour_mask, detect
from marv_mujoco.perception.pipeline import CAMERA
from marv_mujoco.perception.render import CameraRenderer
from marv_mujoco.scenario.perception import Decoy, PerceptionSpec

OBSTACLE = Obstacle(0.0, -1.0, 0.15, 0.35)
SMALL = Obstacle(-0.8, 0.9, 0.08, 0.35)
BESIDE = Obstacle(2.24, 1.50, 0.10, 0.35)  # 1 cm beside the tractor's red chassis
DECOY = Decoy((-1.0, -0.6), (0.3, 0.3), 0.4)
SPEC = PerceptionSpec(enabled=True)
BEBOP = robots.bebop()
INTR = Intrinsics(160, 120, BEBOP.camera_fovy)


@pytest.fixture(scope="module")
def scene():
    sc = scn.load("paper-circle")
    sc = dataclasses.replace(sc, obstacles=(OBSTACLE, SMALL, BESIDE), decoys=(DECOY,),
                             perception=SPEC)
    be = MujocoBackend(sc, *scn.initial_conditions(sc))
    r = CameraRenderer(be.model, CAMERA, *SPEC.resolution)
    yield sc, be, scene_layout(be), r
    r.close()


def _state(sc, uav_xy, altitude, yaw):
    tractor, gamma, _, _ = scn.initial_conditions(sc)
    psi = chain.headings(tractor[2], gamma)
    n = len(psi)
    return SystemState(0.0, MarvState(tractor[0], tractor[1], psi, 0.0, 0.0, np.zeros(n)),
                       UavState(np.array([*uav_xy, altitude]), np.zeros(3), yaw, 0.0))


def _frame(scene, uav_xy, altitude, yaw, spec=SPEC, masked=True):
    sc, _be, layout, r = scene
    s = _state(sc, uav_xy, altitude, yaw)
    rgb = r.render(qpos_of_state(s, sc.controller.geometry, layout))
    pose = CameraPose.of_uav(s.uav.pos, yaw, BEBOP.camera_pos)
    mask = SelfMask(INTR, body_parts(sc.controller.geometry), spec.self_mask_margin)
    body = mask.pose(s.marv.x0, s.marv.y0, s.marv.psi, sc.controller.geometry)
    fn = (lambda c, rr: mask.masked(pose, body, c, rr)) if masked else None
    return detect(rgb, INTR, pose, spec, fn), pose, rgb


def _wholly_in_view(pose, o, border=3):
    a = np.linspace(0, 2 * math.pi, 32, endpoint=False)
    rim = np.column_stack([o.x + o.radius * np.cos(a), o.y + o.radius * np.sin(a),
                           np.full(32, o.height)])
    c, r, front = project(INTR, pose, rim)
    return front.all() and c.min() > border and c.max() < 160 - border and r.min() > border \
        and r.max() < 120 - border


def _near(res, o, tol):
    return [d for d in res.detections if math.hypot(d.x - o.x, d.y - o.y) < tol]


# UAV offsets from the obstacle, altitudes and yaws the formation flies through.
VIEWS = [((dx, dy), z, yaw) for dx, dy in ((0.0, 0.0), (0.45, 0.2), (-0.5, 0.35), (0.6, -0.45))
         for z in (1.0, 1.3, 1.8) for yaw in (0.0, 1.1, 2.6)]


def test_an_obstacle_is_placed_within_a_centimetre_from_any_view(scene):
    errs, rad = [], []
    for (dx, dy), z, yaw in VIEWS:
        res, pose, _ = _frame(scene, (OBSTACLE.x + dx, OBSTACLE.y + dy), z, yaw)
        if not _wholly_in_view(pose, OBSTACLE):
            continue
        found = _near(res, OBSTACLE, 0.1)
        assert len(found) == 1, ((dx, dy), z, yaw, res)
        errs.append(math.hypot(found[0].x - OBSTACLE.x, found[0].y - OBSTACLE.y))
        rad.append(found[0].radius - OBSTACLE.radius)
    assert len(errs) >= 20
    # Measured: centre within 5.7 mm, radius 6.3 mm small to 0.4 mm large.
    assert max(errs) < 0.01
    assert max(abs(r) for r in rad) < 0.015


def test_the_small_obstacle_is_found_too(scene):
    res, pose, _ = _frame(scene, (SMALL.x + 0.3, SMALL.y - 0.2), 1.3, 0.5)
    assert _wholly_in_view(pose, SMALL)
    (d,) = _near(res, SMALL, 0.05)
    assert abs(d.radius - SMALL.radius) < 0.015


def test_back_projecting_to_the_floor_instead_of_the_tops_misplaces_the_obstacle(scene):
    # The height correction matters: at the floor the top disc lands beyond the obstacle.
    flat = dataclasses.replace(SPEC, obstacle_height=0.0)
    res, pose, _ = _frame(scene, (OBSTACLE.x + 0.6, OBSTACLE.y - 0.45), 1.3, 0.0, flat)
    (d,) = res.detections
    assert math.hypot(d.x - OBSTACLE.x, d.y - OBSTACLE.y) > 0.1


def test_a_square_floor_patch_of_the_obstacles_colour_is_rejected_as_not_round(scene):
    for (dx, dy), z, yaw in VIEWS[::3]:
        res, pose, rgb = _frame(scene, (DECOY.center[0] + dx, DECOY.center[1] + dy), z, yaw)
        c, r, _ = project(INTR, pose, np.array([[*DECOY.center, 0.0]]))
        if not (10 < c[0] < 150 and 10 < r[0] < 110):
            continue
        assert colour_mask(rgb, SPEC)[int(r[0]), int(c[0])]  # it is the obstacles' colour
        near = [j for j in res.rejections
                if math.hypot(j.x - DECOY.center[0], j.y - DECOY.center[1]) < 0.4]
        assert [j.reason for j in near] in ([Reason.SHAPE], [Reason.BORDER]), res
        assert not [d for d in res.detections
                    if math.hypot(d.x - DECOY.center[0], d.y - DECOY.center[1]) < 0.4]


def test_an_obstacle_cut_by_the_image_edge_is_rejected(scene):
    # The UAV 1.2 m to the side at 1.0 m: the obstacle straddles the image's edge.
    res, pose, _ = _frame(scene, (OBSTACLE.x + 1.05, OBSTACLE.y), 1.0, 0.0)
    assert not _wholly_in_view(pose, OBSTACLE)
    assert not _near(res, OBSTACLE, 0.3)
    assert [j.reason for j in res.rejections] == [Reason.BORDER]


def test_an_obstacle_touching_the_marvs_own_bodies_is_not_trusted(scene):
    # From above the tractor shows its dark top plate; an obstacle 1 cm beside it
    # touches the masked bodies (hull + 3 cm), which may hide part of it.
    res, _, _ = _frame(scene, (2.1, 1.55), 1.3, 0.3)
    assert res.detections == ()
    assert [j.reason for j in res.rejections] == [Reason.SELF]
    # Without the mask the same blob is taken for an obstacle.
    bare, _, _ = _frame(scene, (2.1, 1.55), 1.3, 0.3, masked=False)
    assert len(_near(bare, BESIDE, 0.02)) == 1


def test_the_mask_covers_the_chain_and_nothing_far_from_it(scene):
    sc = scene[0]
    s = _state(sc, (2.0, 1.2), 1.3, 0.0)
    pose = CameraPose.of_uav(s.uav.pos, 0.0, BEBOP.camera_pos)
    mask = SelfMask(INTR, body_parts(sc.controller.geometry), 0.03)
    body = mask.pose(s.marv.x0, s.marv.y0, s.marv.psi, sc.controller.geometry)
    seg = scene[3].segment(qpos_of_state(s, sc.controller.geometry, scene[2]))
    m = scene[1].model
    marv = {g for g in range(m.ngeom) if m.body(m.geom_bodyid[g]).name.startswith("pioneer3dx/")}
    rows, cols = np.mgrid[0:120, 0:160]
    hit = mask.masked(pose, body, cols.ravel() + 0.5, rows.ravel() + 0.5).reshape(120, 160)
    on_marv = np.isin(seg, list(marv))
    # Every pixel that shows the MARV is masked. The mask bounds it with boxes
    # (+3 cm): 93 % of it lies within 6 px of the MARV, and all within 13 px
    # (measured 12.7) where the tyres' bounding squares, raised to the chassis
    # top, overhang the round tyres.
    assert on_marv.sum() > 500
    assert hit[on_marv].all()
    from scipy import ndimage
    beyond = ndimage.distance_transform_edt(~on_marv)[hit]
    assert beyond.max() <= 13
    assert np.mean(beyond <= 6) > 0.9


def test_an_empty_frame_gives_nothing(scene):
    res, _, _ = _frame(scene, (-2.5, -2.5), 1.3, 0.0)
    assert res.detections == () and res.rejections == ()

