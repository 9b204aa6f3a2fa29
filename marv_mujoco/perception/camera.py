"""The UAV's downward camera as a pinhole: pixels to rays, rays to the ground, and back.

Pure numpy. MuJoCo's camera convention: the camera looks along its -z axis,
image right is +x and image up is +y; ``fovy`` is the vertical field of view
and the principal point is the image centre, so the focal length in pixels
is f = (height / 2) / tan(fovy / 2). The Bebop's ``down`` camera keeps the
body's axes (``models.robots.bebop``), and the body stays level (its thrust
acts through the centre of mass), so the camera's pose is the UAV's position
and yaw. The real Bebop 2 streams a digitally stabilised view, which is level
in the same sense.

Pixel (col, row) has its centre at (col + 0.5, row + 0.5); row 0 is the top.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera's image.

    Attributes:
        width: px.
        height: px.
        fovy: rad, vertical field of view.
    """

    width: int
    height: int
    fovy: float

    @property
    def focal(self) -> float:
        """Focal length, px."""
        return 0.5 * self.height / math.tan(0.5 * self.fovy)

    def rays(self, cols: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Directions through pixel coordinates, camera frame, z = -1.

        Args:
            cols: (K,) column coordinates, px (pixel centres at k + 0.5).
            rows: (K,) row coordinates, px, 0 at the top.

        Returns:
            (K, 3) directions (x right, y up, -z forward).
        """
        f = self.focal
        x = (np.asarray(cols, float) - 0.5 * self.width) / f
        y = (0.5 * self.height - np.asarray(rows, float)) / f
        return np.stack([x, y, -np.ones_like(x)], axis=-1)

    def pixel_of(self, p_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel coordinates of camera-frame points (the inverse of ``rays``).

        Args:
            p_cam: (K, 3) points, m, camera frame.

        Returns:
            (cols, rows, in_front): px, px and whether each point lies in front (z < 0).
        """
        p = np.asarray(p_cam, float)
        depth = -p[..., 2]
        in_front = depth > 1e-9
        d = np.where(in_front, depth, 1.0)
        f = self.focal
        return 0.5 * self.width + f * p[..., 0] / d, 0.5 * self.height - f * p[..., 1] / d, \
            in_front


@dataclass(frozen=True)
class CameraPose:
    """A level camera's pose in the world.

    Attributes:
        position: (3,) m, world.
        yaw: rad, world (the camera's x axis at yaw 0 is world x).
    """

    position: tuple[float, float, float]
    yaw: float

    @classmethod
    def of_uav(cls, uav_pos, uav_yaw: float, mount) -> CameraPose:
        """The camera of a level UAV.

        Args:
            uav_pos: (3,) m, the UAV's body origin, world.
            uav_yaw: rad.
            mount: (3,) m, the camera in the body frame.
        """
        c, s = math.cos(uav_yaw), math.sin(uav_yaw)
        p = np.asarray(uav_pos, float)
        mx, my, mz = (float(v) for v in mount)
        return cls((float(p[0] + c * mx - s * my), float(p[1] + s * mx + c * my),
                    float(p[2] + mz)), float(uav_yaw))

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) world-from-camera rotation."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def to_plane(intr: Intrinsics, pose: CameraPose, cols, rows, z: float) -> np.ndarray:
    """Where the rays through pixels meet the horizontal plane at height z.

    Args:
        intr: the image.
        pose: the camera's pose (for a measured one, the measurement's errors carry over).
        cols: (K,) px.
        rows: (K,) px.
        z: m, the plane's height (0 for the floor, an obstacle's height for its top).

    Returns:
        (K, 2) world x, y, m (the plane must lie below the camera).
    """
    d = intr.rays(cols, rows) @ pose.rotation.T
    t = (pose.position[2] - z)  # d_z = -1
    return np.asarray(pose.position[:2], float) + t * d[..., :2]


def to_surface(intr: Intrinsics, pose: CameraPose, cols, rows, ground, offset: float = 0.0,
               tol: float = 1e-10, max_iter: int = 100) -> np.ndarray:
    """Where the rays through pixels meet the surface z = ground(x, y) + offset.

    A ray's depth below the camera t (its direction has d_z = -1) solves
    t = z_cam - offset - ground(p_xy + t d_xy); the fixed-point iteration
    contracts by |grad ground . d_xy| per step (at most about 0.2 for a 15 deg
    slope seen at this camera's widest angle), from the flat guess ground = 0.

    Args:
        intr: the image.
        pose: the camera's pose.
        cols: (K,) px.
        rows: (K,) px.
        ground: (x, y) -> z, m, arrays broadcast (a ``terrain.Surface.height``).
        offset: m, above the ground (an obstacle's top height).
        tol: m, the depth's last change at which the iteration stops.
        max_iter: at most this many iterations (a ray grazing a steep face may not
            settle; its last iterate is returned).

    Returns:
        (K, 3) world x, y, z, m.
    """
    d = intr.rays(cols, rows) @ pose.rotation.T
    xy, z_cam = np.asarray(pose.position[:2], float), float(pose.position[2])
    t = np.full(d.shape[:-1], z_cam - offset)
    for _ in range(max_iter):
        p = xy + t[..., None] * d[..., :2]
        new = z_cam - offset - np.asarray(ground(p[..., 0], p[..., 1]), float)
        done = np.all(np.abs(new - t) <= tol)
        t = new
        if done:
            break
    p = xy + t[..., None] * d[..., :2]
    return np.concatenate([p, (z_cam - t)[..., None]], axis=-1)


def project(intr: Intrinsics, pose: CameraPose, points: np.ndarray):
    """Pixel coordinates of world points.

    Args:
        intr: the image.
        pose: the camera's pose.
        points: (K, 3) m, world.

    Returns:
        (cols, rows, in_front), as ``Intrinsics.pixel_of``.
    """
    p_cam = (np.asarray(points, float) - np.asarray(pose.position, float)) @ pose.rotation
    return intr.pixel_of(p_cam)


def footprint(intr: Intrinsics, pose: CameraPose, z: float) -> float:
    """Metres per pixel on the plane at height z, at the image centre."""
    return (pose.position[2] - z) / intr.focal
