"""Figure 3 PNGs from a synthetic chain reversing clockwise around a 2 m circle."""

from __future__ import annotations

import math
from dataclasses import dataclass

import matplotlib.image as mpimg
import numpy as np
import pytest

from marv_mujoco.plots import write_figures

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
NAMES = ["fig3a_xy.png", "fig3b_formation_errors.png", "fig3c_gains.png", "fig3d_gamma.png"]


@dataclass(frozen=True)
class Geometry:
    """Duck-typed stand-in for MarvGeometry (same fields)."""

    hitch_offsets: tuple[float, ...]
    trailer_lengths: tuple[float, ...]
    poi_offset: float = 0.20

    @property
    def n_trailers(self) -> int:
        return len(self.trailer_lengths)


def geometry(n: int) -> Geometry:
    return Geometry((0.30, *([0.28] * (n - 1))), (0.455,) * n)


def synthetic_log(n: int, obstacles: np.ndarray, T: int = 600, dt: float = 0.1,
                  radius: float = 2.0, speed: float = 0.15) -> dict:
    """Tractor on a circle, trailers trailing it by eq. (2) with small wobbling hitch angles."""
    geom = geometry(n)
    t = np.arange(T) * dt
    theta = -speed * t / radius  # clockwise
    psi0 = theta - math.pi / 2 + math.pi  # tangent, facing against the motion (reversing)
    gamma = 0.28 + 0.05 * np.sin(0.3 * t[:, None] + 0.8 * np.arange(n))
    psi = np.column_stack([psi0, psi0[:, None] - np.cumsum(gamma, axis=1)])
    x0, y0 = (radius + 0.6) * np.cos(theta), (radius + 0.6) * np.sin(theta)
    axles = np.zeros((T, n + 1, 2))
    axles[:, 0] = np.column_stack([x0, y0])
    for i in range(1, n + 1):
        back = geom.hitch_offsets[i - 1] * np.column_stack([np.cos(psi[:, i - 1]),
                                                            np.sin(psi[:, i - 1])])
        back += geom.trailer_lengths[i - 1] * np.column_stack([np.cos(psi[:, i]),
                                                               np.sin(psi[:, i])])
        axles[:, i] = axles[:, i - 1] - back
    last = np.column_stack([np.cos(psi[:, -1]), np.sin(psi[:, -1])])
    poi_xy = axles[:, -1] - geom.poi_offset * last
    poi = np.column_stack([poi_xy, np.zeros(T)])
    uav = poi + np.array([0.4, 0.6, 1.3])
    near = np.zeros(T, bool)
    for ox, oy, _ in obstacles:
        near |= np.hypot(poi_xy[:, 0] - ox, poi_xy[:, 1] - oy) < 0.9
    q_tilde = np.column_stack([0.05 * np.sin(0.2 * t) + 0.1 * near, 0.04 * np.cos(0.2 * t),
                               0.01 * np.sin(t), 0.02 * np.sin(0.5 * t),
                               np.radians(2) * np.sin(0.4 * t), np.radians(1) * np.cos(0.4 * t)])
    adjust = (t < 3.0) | near
    scale = np.where(adjust, 0.6, 1.0)
    gains = np.column_stack([scale, scale, scale, 4 * scale, 4 * scale])
    trailer_poses = np.concatenate([axles[:, 1:], psi[:, 1:, None]], axis=2)
    return {
        "t": t, "tractor_pose": np.column_stack([x0, y0, psi0]), "trailer_poses": trailer_poses,
        "poi": poi, "uav_pos": uav, "gamma": gamma, "q_tilde": q_tilde, "gains": gains,
        "avoidance_active": near, "gain_adjust_active": adjust,
        "obstacles": np.asarray(obstacles, float).reshape(-1, 3),
        "desired_point": poi_xy + 0.05, "path_error": np.abs(q_tilde[:, 0]),
    }


def circle(radius: float = 2.0) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, 200)
    return np.column_stack([radius * np.cos(a), radius * np.sin(a)])


def check_pngs(paths, out_dir) -> None:
    assert [p.name for p in paths] == NAMES
    for p in paths:
        assert p.parent == out_dir and p.is_file()
        assert p.read_bytes()[:8] == PNG_SIGNATURE
        img = mpimg.imread(p)
        h, w = img.shape[:2]
        assert 0.3 < h / w < 1.5, (p.name, img.shape)
        assert min(h, w) > 300
        assert img[..., :3].std() > 0.03, p.name


TWO_OBSTACLES = np.array([[0.0, -2.0, 0.15], [-2.0, 0.0, 0.1]])


@pytest.mark.parametrize(("n", "obstacles"), [
    (1, np.zeros((0, 3))), (2, TWO_OBSTACLES), (3, np.zeros((0, 3))), (5, TWO_OBSTACLES)])
@pytest.mark.slow
def test_write_figures(tmp_path, n, obstacles):
    log = synthetic_log(n, obstacles)
    paths = write_figures(log, tmp_path, path_xy=circle(), geometry=geometry(n),
                          influence_radius=0.45, title=f"N = {n}")
    check_pngs(paths, tmp_path)


@pytest.mark.parametrize("rows", [1, 2, 15])
@pytest.mark.slow
def test_truncated_log(tmp_path, rows):
    full = synthetic_log(2, TWO_OBSTACLES)
    log = {k: (v if k == "obstacles" else v[:rows]) for k, v in full.items()}
    out = tmp_path / "nested" / "out"
    paths = write_figures(log, out, path_xy=circle(), geometry=geometry(2),
                          influence_radius=0.45, jackknife_limit_deg=80.0)
    check_pngs(paths, out)


@pytest.mark.slow
def test_avoidance_shading_to_end(tmp_path):
    log = synthetic_log(1, TWO_OBSTACLES, T=50)
    log["avoidance_active"][:] = True
    log["gain_adjust_active"][-1] = True
    paths = write_figures(log, tmp_path, path_xy=circle(), geometry=geometry(1),
                          influence_radius=0.45)
    check_pngs(paths, tmp_path)


@pytest.mark.slow
def test_with_marv_geometry(tmp_path):
    params = pytest.importorskip("marv_mujoco.controllers.params")
    geom = params.MarvGeometry()
    log = synthetic_log(geom.n_trailers, TWO_OBSTACLES, T=100)
    paths = write_figures(log, tmp_path, path_xy=circle(), geometry=geom, influence_radius=0.45)
    check_pngs(paths, tmp_path)
