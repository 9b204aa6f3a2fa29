"""The MuJoCo chain on terrain: its start on the surface, and its 3-D pose read back.

Start: the tractor stands on the plane through the ground under its two
wheels and its caster (all three touch at the same depth below its axle),
heading psi_0 in the ground plane; each trailer's hitch yaw and pitch are
solved so that its heading in the ground plane is the start's and its axle
stands on the ground. The chain so placed touches the ground without a gap
or a penetration deeper than the surface's curvature under one wheel.

Pose: an element's axle midpoint is the point of its axle line at the
wheels' bottom (the axle site, one wheel radius down the body's z axis),
where Surface.height applies; its heading, roll and pitch are the z-y-x Euler
angles of its body (the heading is the body's x axis projected on the ground
plane).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from marv_mujoco.controllers import chain

START_ITERATIONS = 6   # fixed-point passes of the start's placement (converges to 1e-9 m)


def euler_zyx(xmat: np.ndarray) -> tuple[float, float, float]:
    """(heading, pitch, roll), rad, of a row-major rotation R = Rz(psi) Ry(pitch) Rx(roll)."""
    r = np.asarray(xmat, float).reshape(3, 3)
    return (math.atan2(r[1, 0], r[0, 0]), math.asin(max(-1.0, min(1.0, -r[2, 0]))),
            math.atan2(r[2, 1], r[2, 2]))


def _frame_on(normal: np.ndarray, heading: float) -> np.ndarray:
    """Rotation whose z axis is `normal` and whose x axis heads `heading` in the ground plane."""
    n = normal / np.linalg.norm(normal)
    c, s = math.cos(heading), math.sin(heading)
    f = np.array([c, s, -(n[0] * c + n[1] * s) / n[2]])
    f /= np.linalg.norm(f)
    return np.column_stack([f, np.cross(n, f), n])


def _quat(rot: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot).ravel())
    return q


def place_tractor(surface, x: float, y: float, psi: float, half_track: float,
                  caster_x: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The tractor's free-joint position and quaternion, standing on the surface.

    Args:
        surface: the ``terrain.Surface``.
        x: m, the axle midpoint's ground point, world.
        y: m, the axle midpoint's ground point, world.
        psi: rad, heading in the ground plane.
        half_track: m, wheel offset from the axle midpoint.
        caster_x: m, the caster's x in the body frame (negative: behind).
        radius: m, wheel radius (the body origin's height above the contact plane).
    """
    rot = _frame_on(np.array([0.0, 0.0, 1.0]), psi)
    ground = np.array([x, y, float(surface.height(x, y))])
    for _ in range(START_ITERATIONS):
        pts = np.array([ground + rot[:, 1] * half_track, ground - rot[:, 1] * half_track,
                        ground + rot[:, 0] * caster_x])
        pts[:, 2] = surface.height(pts[:, 0], pts[:, 1])
        normal = np.cross(pts[1] - pts[2], pts[0] - pts[2])
        normal *= np.sign(normal[2])
        rot = _frame_on(normal, psi)
        # The axle's ground point: on the contact plane, above (x, y).
        n = rot[:, 2]
        ground = np.array([x, y, pts[0, 2] - (n[0] * (x - pts[0, 0])
                                               + n[1] * (y - pts[0, 1])) / n[2]])
    return ground + radius * rot[:, 2], _quat(rot)


def place_trailers(m, d, surface, psi: np.ndarray, joints, bodies, wheels,
                   radius: float) -> None:
    """Set each trailer's hitch hinges so it heads psi_i with both wheels on the ground.

    Args:
        m: the MjModel.
        d: the MjData, the tractor already placed (qpos).
        surface: the ``terrain.Surface``.
        psi: (N+1,) ground-plane headings, rad.
        joints: (N,) qpos addresses (yaw, pitch, roll) of each hitch.
        bodies: (N,) trailer body ids.
        wheels: (N, 2) (left, right) wheel body ids of each trailer.
        radius: m, the trailers' wheel radius.
    """
    for i, ((qy, qp, qr), body, pair) in enumerate(zip(joints, bodies, wheels, strict=True)):
        for _ in range(START_ITERATIONS):
            mujoco.mj_kinematics(m, d)
            heading, _, _ = euler_zyx(d.xmat[body])
            d.qpos[qy] -= math.remainder(psi[i + 1] - heading, 2 * math.pi)  # hinge axis -z
            mujoco.mj_kinematics(m, d)
            z_axis = d.xmat[body].reshape(3, 3)[:, 2]
            feet = d.xpos[list(pair)] - radius * z_axis
            drops = feet[:, 2] - surface.height(feet[:, 0], feet[:, 1])
            centre = 0.5 * (d.xpos[pair[0]] + d.xpos[pair[1]])
            reach = float(np.linalg.norm(centre - d.xpos[body])) or 1.0
            # Pitch about +y raises the rear (the axle lies behind the hitch); roll
            # about +x raises the left wheel.
            d.qpos[qp] -= math.asin(max(-1.0, min(1.0, float(drops.mean()) / reach)))
            width = float(np.linalg.norm(d.xpos[pair[0]] - d.xpos[pair[1]]))
            d.qpos[qr] -= math.asin(max(-1.0, min(1.0, float(drops[0] - drops[1]) / width)))
    mujoco.mj_kinematics(m, d)


def ground_points(d, sites: np.ndarray, bodies: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(N+1, 3) each axle midpoint's point at the wheels' bottom, m, world."""
    z_axes = d.xmat[bodies].reshape(-1, 3, 3)[:, :, 2]
    return d.site_xpos[sites] - radii[:, None] * z_axes


def ground_headings(d, bodies: np.ndarray, psi0: float) -> np.ndarray:
    """(N+1,) headings in the ground plane, continuous along the chain from the tractor's psi0."""
    yaw = np.array([euler_zyx(d.xmat[b])[0] for b in bodies])
    gamma = np.array([math.remainder(a - b, 2 * math.pi) for a, b in zip(yaw[:-1], yaw[1:],
                                                                        strict=True)])
    return chain.headings(psi0, gamma)


def wheel_contacts(m, d, wheels: np.ndarray, ground: np.ndarray) -> np.ndarray:
    """(N+1, 2) bool: each (left, right) wheel's geoms touching a ground geom now.

    Args:
        m: the MjModel.
        d: the MjData (its contacts current).
        wheels: (N+1, 2) object array of each wheel's collision geom ids.
        ground: ids of the ground's geoms (floor, patches, kerbs).
    """
    n = d.ncon
    g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
    touching = np.concatenate([g2[np.isin(g1, ground)], g1[np.isin(g2, ground)]])
    out = np.zeros(wheels.shape, bool)
    for idx in np.ndindex(wheels.shape):
        out[idx] = bool(np.isin(wheels[idx], touching).any())
    return out
