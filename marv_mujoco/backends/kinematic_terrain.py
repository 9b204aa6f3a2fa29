"""Ideal kinematics on a terrain surface z = h(x, y): what the kinematic backend integrates.

Convention (the issue's "ideal kinematics on terrain"). The chain is tracked
in its ground-plane projection: axle midpoints (x_i, y_i), planar headings
psi_i, hitch angles and lengths as on the flat floor (the lengths are
ground-plane lengths: on a slope the true bars are longer by up to
1/cos(slope); an approximation, stated). Every axle keeps rolling without
side slip, and the tractor's identified (u0, w0) of eq. (6) are what a
Pioneer on the surface does:

* Speed. With t = (cos psi0, sin psi0) and s = grad h . t the surface's rise
  along the heading, the axle's 3D velocity is v (t, s) for a ground-plane
  speed v; u0 is its length along the surface, so

      v = u0 / sqrt(1 + s^2)            (= u0 cos(pitch along the heading)).

* Turn rate. w0 is the rotation about the surface's normal
  n = (-h_x, -h_y, 1) / sqrt(1 + |grad h|^2) (what the differential drive's
  wheels produce and its gyro reads). The body's forward axis
  T = (t, s) / sqrt(1 + s^2) turns as dT/dt = w0 n x T; the component of
  that along the planar left axis l = (-sin psi0, cos psi0) is
  (n x T) . l = sqrt(1 + s^2) / sqrt(1 + |grad h|^2), while that of
  d/dt (t / sqrt(1 + s^2)) is psi0' / sqrt(1 + s^2). So

      psi0' = w0 (1 + s^2) / sqrt(1 + |grad h|^2)

  (across a slope theta: w0 cos(theta); along its fall line: w0 / cos(theta)).
  The surface is taken as locally plane: the turn that its curvature adds
  (normal curvature times the gradient across the heading) is neglected.
* The trailers follow the planar chain recursion (``chain.heading_rates``)
  from the tractor's planar (v, psi0'): their ground-plane velocity lies
  along their planar heading, so their 3D velocity, which is tangent to the
  surface over it, lies along their forward axis too: no side slip on the
  surface either.

The surface's gradient is the ground's (``terrain.Surface.gradient``): a
kerb's top lifts the pose (:func:`pose3d`) but does not slow the plan speed.
On the flat floor s = 0 and grad h = 0, v = u0 and psi0' = w0: the flat
equations; but the flat backend never comes here (its C/Python kernel is
unchanged).

Pose (``base.Pose3D``). Each axle midpoint's z is the surface's height under
it; roll comes from the heights under its two wheels (axle +- track/2 along
the planar left axis), pitch from the axle and the element's second support:
the tractor's caster (behind its axle) and a trailer's hitch on its parent
(the parent's forward axis carried back by L_{i-1,0}). Every wheel touches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marv_mujoco.controllers import chain
from marv_mujoco.controllers.params import MarvGeometry

from .base import Pose3D


@dataclass(frozen=True)
class Stance:
    """Where each element stands on the ground, for its roll and pitch.

    Attributes:
        tractor_track: m, between the tractor's drive wheels (``robots.Pioneer.track``).
        trailer_track: m, between a trailer's wheels.
        caster: m, x of the tractor's caster from its axle midpoint (negative: behind).
    """

    tractor_track: float
    trailer_track: float
    caster: float


def _planar(x: list, n: int, links: tuple, surface) -> list:
    """x0', y0' and psi_0'..psi_N' of the state x on the surface (m/s, rad/s)."""
    psi = x[2:3 + n]
    u, w = x[n + 3], x[n + 4]
    gx, gy = surface.gradient_at(x[0], x[1])
    c, s = math.cos(psi[0]), math.sin(psi[0])
    rise = gx * c + gy * s
    q = 1.0 + rise * rise
    v = u / math.sqrt(q)
    turn = w * q / math.sqrt(1.0 + gx * gx + gy * gy)
    return [v * c, v * s, *chain.heading_rates(v, turn, psi, links)]


def _rates(x: list, n: int, k: tuple, surface) -> list:
    """The state's rate on the surface (the flat state's layout, ``kinematic``)."""
    links, t1, t2, t3, t4, nt5, t6, c0, c1, bx, by, bz, br, kv0, kv1, kv2, kv3 = k
    u, w = x[n + 3], x[n + 4]
    yaw, vx, vy, vz, vr = x[n + 8:n + 13]
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [*_planar(x, n, links, surface),
            (t3 * w * w - t4 * u + c0) / t1, (nt5 * u * w - t6 * w + c1) / t2,
            vx, vy, vz, vr,
            cy * bx - sy * by - kv0 * vx, sy * bx + cy * by - kv1 * vy,
            bz - kv2 * vz, br - kv3 * vr]


def heading_rates(x: list, n: int, links: tuple, surface) -> list:
    """psi_0'..psi_N' of the state x on the surface, rad/s (what ``observe`` reports)."""
    return _planar(x, n, links, surface)[2:]


def rk4(x: list, n: int, k: tuple, steps: int, h: float, surface) -> list:
    """`steps` classical RK4 steps of h seconds on the surface; the new state.

    Args:
        x: the flat state (``kinematic``'s layout).
        n: trailers.
        k: ``KinematicBackend._coefficients``.
        steps: how many.
        h: s.
        surface: a ``terrain.Surface``.
    """
    half, sixth = 0.5 * h, h / 6.0
    for _ in range(steps):
        k1 = _rates(x, n, k, surface)
        k2 = _rates([a + half * b for a, b in zip(x, k1, strict=True)], n, k, surface)
        k3 = _rates([a + half * b for a, b in zip(x, k2, strict=True)], n, k, surface)
        k4 = _rates([a + h * b for a, b in zip(x, k3, strict=True)], n, k, surface)
        x = [a + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
             for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]
    return x


def _attitude(forward, across) -> tuple[float, float]:
    """(roll, pitch), rad, of a body with this forward axis and left-pointing wheel vector.

    The z-y-x Euler angles after the heading (``base.Pose3D``): pitch nose down +,
    roll left side up +. The left axis is the wheel vector made normal to the
    forward axis; the up axis is forward x left. Plain floats (three-vectors).
    """
    fx, fy, fz = forward
    norm = math.sqrt(fx * fx + fy * fy + fz * fz)
    fx, fy, fz = fx / norm, fy / norm, fz / norm
    ax, ay, az = across
    dot = ax * fx + ay * fy + az * fz
    lx, ly, lz = ax - dot * fx, ay - dot * fy, az - dot * fz
    # Both angles are ratios: the left axis need not be normalised.
    up_z = fx * ly - fy * lx
    return math.atan2(lz, up_z), -math.asin(max(-1.0, min(1.0, fz)))


def pose3d(x0: float, y0: float, psi, geom: MarvGeometry, stance: Stance, surface) -> Pose3D:
    """Heights, roll and pitch of every element standing on the surface.

    Args:
        x0: tractor axle midpoint x, m, world.
        y0: its y, m.
        psi: (N+1,) planar headings, rad.
        geom: chain lengths.
        stance: tracks and the caster.
        surface: a ``terrain.Surface``.

    Returns:
        The pose, every wheel in contact.
    """
    psi = [float(p) for p in psi]
    axles = chain.axle_list(x0, y0, psi, geom)
    n = len(psi)
    # Every point the pose stands on, heights in one call: axle, left and right
    # wheels, and the tractor's caster.
    c, s = np.cos(psi), np.sin(psi)
    half = 0.5 * np.array([stance.tractor_track] + [stance.trailer_track] * (n - 1))
    ax, ay = np.array(axles).T
    px = np.concatenate([ax, ax - half * s, ax + half * s, [ax[0] + stance.caster * c[0]]])
    py = np.concatenate([ay, ay + half * c, ay - half * c, [ay[0] + stance.caster * s[0]]])
    za, zl, zr, (zc,) = np.split(np.asarray(surface.height(px, py), float), [n, 2 * n, 3 * n])
    roll, pitch = np.zeros(n), np.zeros(n)
    parent_slope = 0.0  # the parent's forward rise per metre of plan
    for i in range(n):
        if i == 0:  # the caster behind the axle
            d, zs = stance.caster, zc
        else:  # the hitch on the parent, L_{i-1,0} behind the parent's axle, on its axis
            d = geom.trailer_lengths[i - 1]
            zs = za[i - 1] - geom.hitch_offsets[i - 1] * parent_slope
        sign = math.copysign(1.0, d)
        forward = (sign * d * c[i], sign * d * s[i], sign * (zs - za[i]))
        across = (-2.0 * half[i] * s[i], 2.0 * half[i] * c[i], zl[i] - zr[i])
        roll[i], pitch[i] = _attitude(forward, across)
        parent_slope = -math.tan(pitch[i])
    return Pose3D(za, roll, pitch, np.ones((n, 2), bool))
