"""The camera's back-projection on a terrain: rays to the surface, obstacle tops above it."""

import math

import numpy as np
import pytest

from marv_mujoco.models import robots
from marv_mujoco.perception.camera import CameraPose, Intrinsics, to_surface
from marv_mujoco.perception.detect import detect
from marv_mujoco.scenario.perception import PerceptionSpec
from marv_mujoco.terrain import Surface, TerrainSpec

THETA = math.radians(12.0)
DIRECTION = 0.6
SLOPE = TerrainSpec(slope=THETA, slope_direction=DIRECTION, slope_origin=(-1.0, 0.5),
                    center=(0.0, 0.0), size=(16.0, 16.0), resolution=0.0625)
SPEC = PerceptionSpec(resolution=(640, 480), border=2)
COLOUR = (217, 64, 51)   # the obstacles' 0.85 0.25 0.2


def plane_coeffs():
    a, b = math.tan(THETA) * math.cos(DIRECTION), math.tan(THETA) * math.sin(DIRECTION)
    return a, b, -(a * SLOPE.slope_origin[0] + b * SLOPE.slope_origin[1])


def camera(yaw=0.4):
    intr = Intrinsics(*SPEC.resolution, robots.bebop().camera_fovy)
    return intr, CameraPose((0.3, -0.2, 3.2), yaw)


@pytest.mark.parametrize("offset", [0.0, 0.45])
def test_a_ray_meets_the_sloped_surface_where_analysis_puts_it(offset):
    intr, pose = camera()
    rng = np.random.default_rng(4)
    cols, rows = rng.uniform(0, intr.width, 50), rng.uniform(0, intr.height, 50)
    got = to_surface(intr, pose, cols, rows, Surface(SLOPE).height, offset)
    a, b, c = plane_coeffs()
    d = intr.rays(cols, rows) @ pose.rotation.T           # d_z = -1
    x, y, z = pose.position
    t = (z - c - offset - a * x - b * y) / (1.0 + a * d[:, 0] + b * d[:, 1])
    want = np.column_stack([x + t * d[:, 0], y + t * d[:, 1], z - t])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)   # float32 samples
    np.testing.assert_allclose(got[:, 2], a * got[:, 0] + b * got[:, 1] + c + offset,
                               rtol=0, atol=1e-6)


def test_a_flat_ground_is_the_plane_back_projection():
    from marv_mujoco.perception.camera import to_plane
    intr, pose = camera()
    cols, rows = np.array([10.5, 320.0, 600.2]), np.array([5.0, 240.0, 470.0])
    flat = to_surface(intr, pose, cols, rows, Surface(TerrainSpec()).height, 0.4)
    np.testing.assert_array_equal(flat[:, :2], to_plane(intr, pose, cols, rows, 0.4))


def _frame(intr, pose, centre, radius, top):
    """The top disc of an obstacle at height `top`, painted pixel by pixel (no walls)."""
    cols, rows = np.meshgrid(np.arange(intr.width) + 0.5, np.arange(intr.height) + 0.5)
    d = intr.rays(cols.ravel(), rows.ravel()) @ pose.rotation.T
    t = pose.position[2] - top
    p = np.asarray(pose.position[:2]) + t * d[:, :2]
    inside = np.hypot(p[:, 0] - centre[0], p[:, 1] - centre[1]) <= radius
    rgb = np.full((intr.height * intr.width, 3), 90, np.uint8)
    rgb[inside] = COLOUR
    return rgb.reshape(intr.height, intr.width, 3)


def test_an_obstacle_on_a_slope_is_placed_on_the_ground_under_it():
    intr, pose = camera()
    surface = Surface(SLOPE)
    centre, radius, h = (1.1, 0.6), 0.25, SPEC.obstacle_height
    ground = float(surface.height(*centre))
    assert ground > 0.3                                   # far above the flat floor
    rgb = _frame(intr, pose, centre, radius, ground + h)
    on_terrain = detect(rgb, intr, pose, SPEC, ground=surface.height).detections
    assert len(on_terrain) == 1
    d = on_terrain[0]
    assert math.hypot(d.x - centre[0], d.y - centre[1]) < 0.01
    assert d.radius == pytest.approx(radius, abs=0.01)
    # The same frame back-projected onto the flat floor's plane of tops is ~15 cm off.
    flat = detect(rgb, intr, pose, SPEC).detections
    assert math.hypot(flat[0].x - centre[0], flat[0].y - centre[1]) > 0.05
