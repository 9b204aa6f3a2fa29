"""The kinematic backend on a terrain surface (backends/kinematic_terrain.py) against analysis."""

import math

import numpy as np
import pytest

from marv_mujoco.backends import KinematicBackend
from marv_mujoco.backends.base import flat_pose3d
from marv_mujoco.backends.kinematic_terrain import Stance
from marv_mujoco.controllers import chain
from marv_mujoco.controllers.params import BebopModel, MarvGeometry, PioneerModel
from marv_mujoco.controllers.state import Commands
from marv_mujoco.models import robots
from marv_mujoco.terrain import Kerb, Surface, TerrainSpec

from .conftest import drive_and_measure_slip

THETA = math.radians(10.0)
# 256 cells of 1/16 m: the float32 samples of a plane are exact (j / 256), so the
# interpolated surface is the analytic plane to rounding.
SLOPE = TerrainSpec(slope=THETA, center=(4.0, 0.0), size=(16.0, 16.0), resolution=0.0625)


def stance() -> Stance:
    p = robots.pioneer()
    return Stance(p.track, 2.0 * robots.trailer().wheel_offset, p.caster)


def backend(spec, psi0=0.0, gamma=(0.0, 0.0), start=(0.0, 0.0), dt=0.01):
    surface = None if spec is None else Surface(spec)
    return KinematicBackend(MarvGeometry(), PioneerModel(), BebopModel(), (*start, psi0),
                            gamma, (0.0, 0.0, 1.0), 0.0, dt=dt, surface=surface,
                            stance=stance())


def drive(be, u_ref, w_ref=0.0, seconds=3.0):
    for _ in range(int(round(seconds / 0.1))):
        be.advance(Commands(np.array([u_ref, w_ref]), np.zeros(4)), 0.1)
    return be


def plane(x, y):
    return math.tan(THETA) * x


@pytest.mark.parametrize("u_ref", [0.2, -0.15], ids=["up", "down"])
def test_a_straight_drive_up_the_fall_line_covers_its_surface_distance(u_ref):
    flat, slope = drive(backend(None), u_ref), drive(backend(SLOPE), u_ref)
    d_flat = flat.x[0]
    assert abs(d_flat) > 0.3                                   # it drove
    assert slope.x[0] == pytest.approx(d_flat * math.cos(THETA), abs=1e-9)
    dz = plane(slope.x[0], 0.0) - plane(0.0, 0.0)
    assert math.hypot(slope.x[0], dz) == pytest.approx(abs(d_flat), abs=1e-9)
    assert slope.x[1] == flat.x[1] == 0.0                      # no sideways drift
    assert slope.x[2:5] == flat.x[2:5]                         # the headings do not turn
    assert slope.x[5:] == flat.x[5:]                           # u0, w0 and the UAV alike


def test_a_straight_drive_across_the_slope_is_the_flat_one():
    flat = drive(backend(None, psi0=math.pi / 2), 0.2)
    slope = drive(backend(SLOPE, psi0=math.pi / 2), 0.2)
    assert abs(flat.x[1]) > 0.3
    np.testing.assert_allclose(slope.x, flat.x, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("psi0, factor", [(0.0, 1.0 / math.cos(THETA)),
                                          (math.pi / 2, math.cos(THETA)),
                                          (math.pi / 4, None)])
def test_the_yaw_rate_turns_about_the_surface_normal(psi0, factor):
    """psi0' = w0 (1 + s^2) / sqrt(1 + |grad h|^2): 1/cos on the fall line, cos across."""
    be = backend(SLOPE, psi0=psi0)
    be.x[be._n + 4] = 0.3   # w0, rad/s, at rest
    rate = be.observe().marv.psi_rate[0]
    if factor is None:
        s = math.tan(THETA) * math.cos(psi0)
        factor = (1.0 + s * s) * math.cos(THETA)
    assert rate == pytest.approx(0.3 * factor, rel=1e-12)


def test_no_axle_slips_sideways_in_plan_on_a_rough_terrain():
    spec = TerrainSpec(slope=math.radians(8.0), slope_direction=0.7, noise_amplitude=0.03,
                       noise_wavelength=1.5, noise_seed=3, size=(8.0, 8.0))
    geom = MarvGeometry()
    be = backend(spec, gamma=(0.2, -0.1), dt=0.001)
    forward, lateral = drive_and_measure_slip(be, geom)
    assert forward > 0.05
    assert lateral < 1e-4, lateral


def test_a_flat_surface_is_the_flat_backend_bit_for_bit():
    ref = drive(backend(None, gamma=(0.2, -0.1)), -0.15, 0.2)
    same = drive(backend(TerrainSpec(), gamma=(0.2, -0.1)), -0.15, 0.2)
    assert same.surface is None
    assert same.x == ref.x


@pytest.mark.parametrize("psi0, roll, pitch", [(0.0, 0.0, -THETA), (math.pi, 0.0, THETA),
                                               (math.pi / 2, -THETA, 0.0),
                                               (-math.pi / 2, THETA, 0.0)],
                         ids=["up", "down", "across-left-downhill", "across-left-uphill"])
def test_the_pose_on_a_slope_is_the_plane_s(psi0, roll, pitch):
    """Pose3D: pitch nose down +, roll left side up +; the slope rises along +x."""
    be = backend(SLOPE, psi0=psi0, start=(1.0, 0.5))
    pose = be.pose3d()
    st = be.observe().marv
    axles = chain.axle_positions(st.x0, st.y0, st.psi, be.geom)
    np.testing.assert_allclose(pose.z, [plane(x, y) for x, y in axles], rtol=0, atol=1e-9)
    np.testing.assert_allclose(pose.roll, roll, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pose.pitch, pitch, rtol=0, atol=1e-12)
    assert pose.wheel_contact.all()


def test_an_oblique_element_lies_in_the_plane():
    """Heading alpha off the fall line: pitch -atan(tan theta cos alpha); up is the normal."""
    psi = np.array([0.3, 0.9, 2.0])
    be = backend(SLOPE, psi0=psi[0], gamma=-np.diff(psi), start=(1.0, 0.5))
    pose = be.pose3d()
    np.testing.assert_allclose(pose.pitch, -np.arctan(math.tan(THETA) * np.cos(psi)),
                               rtol=0, atol=1e-12)
    # The body's up axis is the plane's normal: its z is cos(theta) ...
    np.testing.assert_allclose(np.cos(pose.pitch) * np.cos(pose.roll), math.cos(THETA),
                               rtol=0, atol=1e-12)
    # ... and a leftward axis pointing downhill (sin psi > 0 here) lowers the left side.
    assert (pose.roll < 0).all()


def test_on_the_flat_floor_the_pose_is_flat():
    for spec in (None, TerrainSpec()):
        pose, ref = backend(spec, psi0=0.4, gamma=(0.3, -0.2)).pose3d(), flat_pose3d(3)
        for a, b in zip((pose.z, pose.roll, pose.pitch, pose.wheel_contact),
                        (ref.z, ref.roll, ref.pitch, ref.wheel_contact), strict=True):
            np.testing.assert_array_equal(a, b)


def test_the_scalar_gradient_is_the_surfaces():
    s = Surface(TerrainSpec(slope=0.2, noise_amplitude=0.03, bumps=((1.0, 1.0, 0.5, 0.1),),
                            size=(6.0, 5.0), center=(0.5, 0.2)))
    g = s.grid
    pts = np.vstack([np.random.default_rng(0).uniform(-4.0, 4.0, (500, 2)),
                     [[g.x0, g.y0], [g.x0 + 3 * g.dx, g.y0 + 3 * g.dy]]])   # off grid, on nodes
    gx, gy = s.gradient(pts[:, 0], pts[:, 1])
    got = np.array([s.gradient_at(x, y) for x, y in pts])
    np.testing.assert_array_equal(got, np.column_stack([gx, gy]))
    assert Surface(TerrainSpec()).gradient_at(0.3, 0.4) == (0.0, 0.0)


@pytest.mark.parametrize("with_grid", [True, False], ids=["grid-and-kerbs", "kerbs-only"])
def test_the_scalar_height_is_the_surfaces(with_grid):
    kerbs = (Kerb((0.5, 0.5), (1.0, 0.6), 0.4, 0.08, "ramp"), Kerb((-1.0, 0.0), (0.5, 0.5)))
    spec = TerrainSpec(slope=0.2, noise_amplitude=0.03, bumps=((1.0, 1.0, 0.5, 0.1),),
                       kerbs=kerbs, size=(6.0, 5.0), center=(0.5, 0.2)) if with_grid \
        else TerrainSpec(kerbs=kerbs)
    s = Surface(spec)
    pts = np.random.default_rng(1).uniform(-4.0, 4.0, (1500, 2))
    pts[:800] *= 0.4    # many on the kerbs
    got = np.array([s.height_at(x, y) for x, y in pts])
    np.testing.assert_array_equal(got, s.height(pts[:, 0], pts[:, 1]))
    assert (got > 0.0).sum() > 50


def test_a_wheel_on_a_kerb_rolls_the_element_by_its_height_over_the_track():
    """Tractor heading +x, its left wheel (y = +track/2) on a 5 cm box, the rest on the floor."""
    st = stance()
    kerb = Kerb(center=(0.0, st.tractor_track / 2 + 0.05), size=(0.4, 0.14), height=0.05)
    be = backend(TerrainSpec(kerbs=(kerb,)), start=(0.0, 0.0))
    pose = be.pose3d()
    assert pose.z[0] == 0.0                      # the axle midpoint is off the kerb
    assert pose.roll[0] == pytest.approx(math.atan2(0.05, st.tractor_track), abs=1e-12)
    assert pose.pitch[0] == 0.0
    np.testing.assert_array_equal(pose.roll[1:], 0.0)   # the trailers stand on the floor
