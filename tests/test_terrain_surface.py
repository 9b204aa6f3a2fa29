"""The terrain's one surface: analytic heights, MuJoCo's own triangulation, kerbs."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from marv_mujoco.terrain import Kerb, Surface, TerrainSpec, sample_grid

DEG = math.pi / 180.0


def _points(n=200, half=4.0, seed=1):
    rng = np.random.default_rng(seed)
    return rng.uniform(-half, half, n), rng.uniform(-half, half, n)


def test_flat_default_is_the_plane():
    s = Surface(TerrainSpec())
    x, y = _points()
    assert TerrainSpec().flat and s.grid is None
    assert np.array_equal(s.height(x, y), np.zeros_like(x))
    assert not TerrainSpec(slope=1 * DEG).flat


@pytest.mark.parametrize("angle, direction", [(5.0, 0.0), (10.0, 90.0), (15.0, -135.0)])
def test_slope_is_the_analytic_plane(angle, direction):
    spec = TerrainSpec(slope=angle * DEG, slope_direction=direction * DEG,
                       slope_origin=(0.5, -0.3), size=(10.0, 10.0), resolution=0.1)
    s = Surface(spec)
    x, y = _points()
    t = math.tan(angle * DEG)
    exact = t * ((x - 0.5) * math.cos(direction * DEG) + (y + 0.3) * math.sin(direction * DEG))
    # The samples are float32 fractions of the span, as MuJoCo stores them.
    assert np.max(np.abs(s.height(x, y) - exact)) < 1e-6 * s.grid.span
    gx, gy = s.gradient(x, y)
    assert np.allclose(gx, t * math.cos(direction * DEG), atol=1e-5)
    assert np.allclose(gy, t * math.sin(direction * DEG), atol=1e-5)


def _mujoco_heights(grid, x, y):
    rx, ry = grid.half_size
    nrow, ncol = grid.data.shape
    cx, cy = grid.center
    xml = f"""<mujoco><asset><hfield name="h" nrow="{nrow}" ncol="{ncol}"
      size="{rx!r} {ry!r} {grid.span!r} 0.1"/></asset><worldbody>
      <geom type="hfield" hfield="h" pos="{cx!r} {cy!r} {grid.base!r}"/></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    m.hfield_data[:] = grid.data.ravel()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    top = grid.base + grid.span + 1.0
    gid = np.zeros(1, np.int32)
    return np.array([top - mujoco.mj_ray(m, d, np.array([a, b, top]), np.array([0, 0, -1.0]),
                                         None, 1, -1, gid) for a, b in zip(x, y, strict=True)])


def test_rough_ground_is_mujocos_heightfield():
    """Between the samples the surface is MuJoCo's triangles, not a bilinear patch."""
    spec = TerrainSpec(noise_amplitude=0.05, noise_wavelength=0.7, noise_seed=3,
                       rut_depth=0.04, rut_direction=30 * DEG, size=(6.0, 5.0),
                       resolution=0.25, bumps=((0.5, 0.5, 0.6, 0.1),))
    s = Surface(spec)
    x, y = _points(300, half=2.4)
    assert np.max(np.abs(s.ground_height(x, y) - _mujoco_heights(s.grid, x, y))) < 1e-6


def test_gradient_is_the_height_difference_quotient():
    s = Surface(TerrainSpec(noise_amplitude=0.03, noise_wavelength=1.3, size=(4.0, 4.0),
                            resolution=0.2))
    x, y = _points(100, half=1.8, seed=4)
    h = 1e-7
    gx, gy = s.gradient(x, y)
    fx = (s.ground_height(x + h, y) - s.ground_height(x - h, y)) / (2 * h)
    fy = (s.ground_height(x, y + h) - s.ground_height(x, y - h)) / (2 * h)
    interior = (np.abs(fx - gx) < 1e-4) & (np.abs(fy - gy) < 1e-4)
    # Only points within 1e-7 m of a triangle's edge may differ.
    assert interior.mean() > 0.98


def test_noise_rms_is_its_amplitude_and_seeded():
    spec = TerrainSpec(noise_amplitude=0.04, noise_wavelength=0.5, size=(30.0, 30.0),
                       resolution=0.1)
    z = sample_grid(spec)
    heights = z.base + z.span * z.data.astype(float)
    assert abs(np.std(heights) / 0.04 - 1.0) < 0.15
    again = sample_grid(spec)
    assert np.array_equal(again.data, z.data)
    other = sample_grid(TerrainSpec(noise_amplitude=0.04, noise_wavelength=0.5,
                                    size=(30.0, 30.0), resolution=0.1, noise_seed=1))
    assert not np.array_equal(other.data, z.data)


def test_ruts_depth_and_spacing():
    spec = TerrainSpec(rut_depth=0.06, rut_spacing=1.5, rut_width=0.3, size=(6.0, 6.0),
                       resolution=0.05)
    s = Surface(spec)
    x = np.linspace(-2.0, 2.0, 9)
    # Centre lines along x (direction 0) at y = k * spacing.
    assert np.allclose(s.ground_height(x, np.zeros_like(x)), -0.06, atol=1e-6)
    assert np.allclose(s.ground_height(x, np.full_like(x, 1.5)), -0.06, atol=1e-6)
    assert np.allclose(s.ground_height(x, np.full_like(x, 0.75)), 0.0, atol=1e-6)


def test_kerbs_box_and_ramp():
    box = Kerb(center=(1.0, 0.0), size=(2.0, 0.4), yaw=90 * DEG, height=0.05)
    ramp = Kerb(center=(-1.0, 0.0), size=(0.5, 1.0), height=0.08, shape="ramp")
    s = Surface(TerrainSpec(kerbs=(box, ramp)))
    assert s.grid is None
    # The box is turned 90 deg: 2 m long along y, 0.4 m across x.
    assert s.height(1.15, 0.9) == pytest.approx(0.05)
    assert s.height(1.25, 0.0) == pytest.approx(0.0)
    assert s.height(-1.0, 0.3) == pytest.approx(0.04)
    assert s.height(-1.0 + 0.25, 0.0) == pytest.approx(0.08)
    assert s.height(-1.0 - 0.2, 0.0) == pytest.approx(0.08 * 0.1)


def test_figure_draws_the_grounds_contours_and_kerbs():
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from marv_mujoco.plots import _terrain

    spec = TerrainSpec(slope=10 * DEG, size=(8.0, 8.0), resolution=0.1,
                       kerbs=(Kerb(center=(1.0, 0.0), size=(0.3, 1.0)),))
    fig, ax = plt.subplots()
    ax.set_xlim(-2, 2)
    ax.set_ylim(-2, 2)
    _terrain(ax, spec)
    (lines,) = [c for c in fig.axes[0].get_children() if hasattr(c, "levels")]
    # The 10 deg plane rises tan(10 deg) * 4 m across the view; the lines span it.
    lo, hi = math.tan(10 * DEG) * -2, math.tan(10 * DEG) * 2
    inside = lines.levels[(lines.levels > lo) & (lines.levels < hi)]
    assert len(inside) >= 5 and len(lines.levels) <= len(inside) + 2
    assert sum(isinstance(p, Polygon) for p in ax.patches) == 1
    assert ax.get_xlim() == (-2, 2)
    plt.close(fig)
    fig, ax = plt.subplots()
    _terrain(ax, TerrainSpec())
    assert not ax.patches and not [c for c in ax.get_children() if hasattr(c, "levels")]
    plt.close(fig)
