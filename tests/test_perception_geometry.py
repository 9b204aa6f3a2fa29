"""Perception without pixels: the pinhole's exact inverses and the map's fusion rules."""

import math

import numpy as np
import pytest

from marv_mujoco.models import robots
from marv_mujoco.perception.camera import CameraPose, Intrinsics, project, to_plane
from marv_mujoco.perception.obstacle_map import ObstacleMap
from marv_mujoco.scenario.perception import PerceptionSpec

from .conftest import always, never
from .conftest import detection as _det

INTR = Intrinsics(160, 120, robots.bebop().camera_fovy)


def test_the_camera_is_read_from_the_bebop_model():
    b = robots.bebop()
    assert b.camera_fovy == pytest.approx(math.radians(75.0))
    assert b.camera_pos == (0.0, 0.0, -0.04)
    # f = (H / 2) / tan(fovy / 2): the vertical edge of the image is fovy / 2 off axis.
    top = INTR.rays(np.array([80.0]), np.array([0.0]))[0]
    assert math.atan2(top[1], -top[2]) == pytest.approx(math.radians(37.5), abs=1e-12)


GRID = [(yaw, altitude, plane) for yaw in np.linspace(-math.pi, math.pi, 9)
        for altitude in (0.6, 1.3, 2.0, 3.0) for plane in (0.0, 0.35)]


def test_a_ground_point_is_recovered_from_its_pixel_at_any_yaw_and_altitude():
    for yaw, altitude, plane in GRID:
        _round_trip(yaw, altitude, plane)


def _round_trip(yaw, altitude, plane):
    rng = np.random.default_rng(int(1000 * altitude + 10 * plane))
    pose = CameraPose.of_uav((0.7, -1.2, altitude), yaw, (0.03, -0.02, -0.04))
    # Points spread over the whole image on the plane.
    cols, rows = rng.uniform(0, 160, 50), rng.uniform(0, 120, 50)
    pts = to_plane(INTR, pose, cols, rows, plane)
    c, r, front = project(INTR, pose, np.column_stack([pts, np.full(50, plane)]))
    assert front.all()
    np.testing.assert_allclose(c, cols, atol=1e-9)
    np.testing.assert_allclose(r, rows, atol=1e-9)
    # And world -> pixel -> world, the way the detector uses it: within 1 mm (measured 1e-12).
    world = np.column_stack([pose.position[0] + rng.uniform(-0.5, 0.5, 50),
                             pose.position[1] + rng.uniform(-0.5, 0.5, 50), np.full(50, plane)])
    c, r, _ = project(INTR, pose, world)
    back = to_plane(INTR, pose, c, r, plane)
    assert np.max(np.hypot(*(back - world[:, :2]).T)) < 1e-3
    assert np.max(np.hypot(*(back - world[:, :2]).T)) < 1e-9


def test_image_axes_follow_the_body_axes():
    # Yaw 90 deg: image right (+x_cam) is world +y, image up (+y_cam) is world -x.
    pose = CameraPose.of_uav((0.0, 0.0, 1.0), math.pi / 2, (0.0, 0.0, 0.0))
    right = to_plane(INTR, pose, np.array([120.0]), np.array([60.0]), 0.0)[0]
    up = to_plane(INTR, pose, np.array([80.0]), np.array([20.0]), 0.0)[0]
    assert right[0] == pytest.approx(0.0, abs=1e-12) and right[1] > 0
    assert up[1] == pytest.approx(0.0, abs=1e-12) and up[0] < 0


def test_the_mount_offset_turns_with_the_yaw():
    pose = CameraPose.of_uav((1.0, 2.0, 1.3), math.pi / 2, (0.1, 0.0, -0.04))
    assert pose.position == pytest.approx((1.0, 2.1, 1.26))




def test_fusion_is_the_inverse_variance_mean():
    m = ObstacleMap(PerceptionSpec(confirm_after=3))
    dets = [(1.00, 2.00, 0.14, 0.01), (1.02, 1.99, 0.16, 0.02), (0.99, 2.01, 0.15, 0.005)]
    for k, (x, y, r, s) in enumerate(dets):
        m.update((_det(x, y, r, s),), 0.2 * k, always)
    w = np.array([1 / s ** 2 for *_, s in dets])
    tr = m.tracks[0]
    assert tr.x == pytest.approx(np.dot(w, [d[0] for d in dets]) / w.sum(), abs=1e-12)
    assert tr.y == pytest.approx(np.dot(w, [d[1] for d in dets]) / w.sum(), abs=1e-12)
    assert tr.radius == pytest.approx(np.dot(w, [d[2] for d in dets]) / w.sum(), abs=1e-12)
    assert tr.var == pytest.approx(1 / w.sum(), rel=1e-12)
    assert tr.hits == 3 and tr.confirmed_at == pytest.approx(0.4)


def test_only_confirmed_tracks_reach_the_controller_in_confirmation_order():
    m = ObstacleMap(PerceptionSpec(confirm_after=2))
    m.update((_det(0, 0),), 0.0, always)
    assert m.obstacles() == ()  # one detection is not enough
    m.update((_det(0, 0), _det(3, 3)), 0.2, always)
    assert [(o.x, o.y) for o in m.obstacles()] == [(0.0, 0.0)]
    m.update((_det(3, 3),), 0.4, always)
    obs = m.obstacles()
    assert [round(o.x) for o in obs] == [0, 3]
    assert obs[0].height == PerceptionSpec().obstacle_height


def test_a_tentative_track_unseen_while_in_view_is_forgotten_and_a_confirmed_one_is_kept():
    sp = PerceptionSpec(confirm_after=2, forget_after=2)
    m = ObstacleMap(sp)
    m.update((_det(0, 0), _det(5, 5)), 0.0, always)
    m.update((_det(0, 0),), 0.2, always)  # (0, 0) confirmed; (5, 5) missed once
    m.update((), 0.4, always)
    assert len(m.tracks) == 2
    m.update((), 0.6, always)  # (5, 5) missed 3 times > forget_after
    assert [(t.x, t.y) for t in m.tracks] == [(0.0, 0.0)]
    for k in range(20):
        m.update((), 1.0 + k, always)
    assert len(m.obstacles()) == 1


def test_a_track_out_of_view_is_not_counted_as_missed():
    m = ObstacleMap(PerceptionSpec(confirm_after=5, forget_after=0))
    m.update((_det(0, 0),), 0.0, always)
    for k in range(10):
        m.update((), 0.2 * k, never)
    assert len(m.tracks) == 1 and m.tracks[0].misses == 0
    m.update((), 3.0, always)
    assert m.tracks == []


def test_association_takes_the_nearest_pair_and_respects_the_gate():
    m = ObstacleMap(PerceptionSpec(gate=0.25, confirm_after=10))
    m.update((_det(0, 0), _det(1, 0)), 0.0, always)
    # 0.2 m from (1, 0) and 0.8 from (0, 0): it fuses into the second track.
    m.update((_det(0.8, 0),), 0.2, always)
    assert [t.hits for t in m.tracks] == [1, 2]
    # Beyond the gate from both: a new track.
    m.update((_det(0.5, 0.5),), 0.4, always)
    assert len(m.tracks) == 3


def test_a_full_map_counts_what_it_could_not_hold():
    m = ObstacleMap(PerceptionSpec(max_tracks=2))
    m.update((_det(0, 0), _det(1, 1), _det(2, 2)), 0.0, always)
    assert len(m.tracks) == 2 and m.overflow == 1
    assert sorted(t.slot for t in m.tracks) == [0, 1]


def test_confirmation_needs_a_share_of_the_frames_that_could_have_shown_the_track():
    # Three hits spread over seven frames in view: 3 / 7 < 0.5, so never confirmed,
    # although confirm_after is reached.
    m = ObstacleMap(PerceptionSpec(confirm_after=3, confirm_ratio=0.5, forget_after=10))
    for k, seen in enumerate([1, 0, 0, 1, 0, 0, 1]):
        m.update((_det(0, 0),) if seen else (), 0.2 * k, always)
    assert m.tracks[0].hits == 3 and m.tracks[0].looks == 7 and m.obstacles() == ()
    # Seen in every frame, it is confirmed at the third.
    m = ObstacleMap(PerceptionSpec(confirm_after=3, confirm_ratio=0.5))
    for k in range(3):
        m.update((_det(0, 0),), 0.2 * k, always)
    assert m.tracks[0].confirmed_at == pytest.approx(0.4)
