"""Motion primitives: the chain's exact kinematics while its reference point drives arcs.

Forward, the tractor's axle drives the arc (the forward law's reference);
backward, the PoI does (the paper's reversing law's). Either way the driven
point moves exactly on the arc and every heading follows from the corrected
eq. (5) (``chain.heading_rates`` forward, ``chain.inverse_heading_rates``
backward), integrated by RK4 in the reference point's arc length. Both are
the chain's stable direction: forward the trailers follow the tractor,
backward the hitches follow the PoI, so a primitive's hitch angles settle
towards the arc's steady state instead of jackknifing.

Everything is batched over B primitives: (B,) arrays, samples along axis 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marv_mujoco.controllers import chain
from marv_mujoco.controllers.params import MarvGeometry


@dataclass(frozen=True)
class Rollout:
    """B primitives sampled at K+1 points each (the first is the start).

    Attributes:
        ref: (B, K+1, 2) the driven point, m, world.
        theta: (B, K+1) its travel heading, rad.
        psi: (B, K+1, N+1) headings, rad, tractor first.
        axles: (B, K+1, N+1, 2) axle midpoints, m, world.
        poi: (B, K+1, 2) PoI, m, world.
        u0: (B, K+1) tractor speed per metre of reference travel (signed).
        w0: (B, K+1) tractor yaw rate per metre of reference travel, rad/m.
        ds: (B,) m of reference travel between each row's samples.
    """

    ref: np.ndarray
    theta: np.ndarray
    psi: np.ndarray
    axles: np.ndarray
    poi: np.ndarray
    u0: np.ndarray
    w0: np.ndarray
    ds: np.ndarray


def arc(x, y, theta, kappa, s):
    """Points at arc lengths s along arcs from (x, y) with travel heading theta, m.

    Args:
        x: (B,) start x, m.
        y: (B,) start y, m.
        theta: (B,) travel heading, rad.
        kappa: (B,) curvature, 1/m (0: a line).
        s: (K,) or (B, K) arc lengths, m.

    Returns:
        (B, K) x, (B, K) y and (B, K) travel headings.
    """
    x, y, theta, kappa = (np.asarray(a, float)[:, None] for a in (x, y, theta, kappa))
    half = 0.5 * kappa * s
    chord = s * np.sinc(half / math.pi)  # 2 sin(k s / 2) / k, exact on a line too
    mid = theta + half
    return x + chord * np.cos(mid), y + chord * np.sin(mid), theta + kappa * s


def _links(geom: MarvGeometry) -> tuple[tuple[float, float], ...]:
    return tuple(zip(geom.hitch_offsets, geom.trailer_lengths, strict=True))


def _forward_rates(psi, kappa, links):
    return chain.heading_rates(1.0, kappa, psi, links, cos=np.cos, sin=np.sin)


def _backward_rates(psi, theta, b, links, trig=None):
    """Speeds and yaw rates; `trig` is (cos, sin) of theta where already known."""
    c, s = (np.cos(theta), np.sin(theta)) if trig is None else trig
    u_n, w_n = chain.poi_inverse_kinematics(c, s, psi[-1], b, cos=np.cos, sin=np.sin)
    return chain.inverse_heading_rates(u_n, w_n, psi, links, cos=np.cos, sin=np.sin)


def _rk4(psi0, steps, ds, rates):
    """Headings at every sample: RK4 of d psi / ds = rates(psi, k, stage offset)."""
    out = [psi0]
    psi = list(psi0)
    half, sixth = 0.5 * ds, ds / 6.0  # the same products as 0.5 * ds * d and ds / 6.0 * (...)
    for k in range(steps):
        k1 = rates(psi, k, 0.0)
        k2 = rates([p + half * d for p, d in zip(psi, k1, strict=True)], k, 0.5)
        k3 = rates([p + half * d for p, d in zip(psi, k2, strict=True)], k, 0.5)
        k4 = rates([p + ds * d for p, d in zip(psi, k3, strict=True)], k, 1.0)
        psi = [p + sixth * (a + 2.0 * b + 2.0 * c + d)
               for p, a, b, c, d in zip(psi, k1, k2, k3, k4, strict=True)]
        out.append(psi)
    return np.stack([np.stack(col, -1) for col in zip(*out, strict=True)], -1)


def _axles_from_tractor(x0, y0, psi, geom):
    """(B, K, N+1, 2) axle midpoints walked back from the tractor's, eq. (2)."""
    c, s = np.cos(psi), np.sin(psi)
    out = [np.stack([x0, y0], -1)]
    for i, (lp, li) in enumerate(_links(geom), start=1):
        prev = out[-1]
        out.append(prev - np.stack([lp * c[..., i - 1] + li * c[..., i],
                                    lp * s[..., i - 1] + li * s[..., i]], -1))
    return np.stack(out, -2)


def _poi(axles, psi, b):
    return axles[..., -1, :] - b * np.stack([np.cos(psi[..., -1]), np.sin(psi[..., -1])], -1)


def _steps(length, ds: float, b: int) -> tuple[int, np.ndarray]:
    """Steps shared by the batch (enough for its longest), and each row's step, m."""
    length = np.broadcast_to(np.asarray(length, float), (b,))
    steps = max(1, math.ceil(float(length.max()) / ds - 1e-9))
    return steps, length / steps


def forward(x0, y0, psi, kappa, length, ds: float, geom: MarvGeometry) -> Rollout:
    """The chain while its tractor's axle drives arcs forward.

    Args:
        x0: (B,) tractor axle x, m, world.
        y0: (B,) tractor axle y, m, world.
        psi: (B, N+1) headings, rad.
        kappa: (B,) the axle's path curvature, 1/m.
        length: m the axle travels (a float, or (B,): every row takes the
            same number of steps, of its own length).
        ds: m, the largest step between samples.
        geom: chain lengths.
    """
    psi = np.asarray(psi, float)
    kappa = np.asarray(kappa, float)
    steps, h = _steps(length, ds, len(kappa))
    s = h[:, None] * np.arange(steps + 1)
    x, y, th = arc(x0, y0, psi[:, 0], kappa, s)
    links = _links(geom)
    heads = _rk4([psi[:, i] for i in range(psi.shape[1])], steps, h,
                 lambda p, k, f: _forward_rates(p, kappa, links))
    heads[:, :, 0] = th  # the tractor's own heading is exact on its arc
    axles = _axles_from_tractor(x, y, heads, geom)
    ones = np.ones_like(x)
    return Rollout(np.stack([x, y], -1), th, heads, axles, _poi(axles, heads, geom.poi_offset),
                   ones, kappa[:, None] * ones, h)


def backward(poi_x, poi_y, theta, psi, kappa, length: float, ds: float,
             geom: MarvGeometry) -> Rollout:
    """The chain while its PoI drives arcs backward (travel heading against the chain's).

    Args:
        poi_x: (B,) PoI x, m, world.
        poi_y: (B,) PoI y, m, world.
        theta: (B,) the PoI's travel heading, rad (about the last heading + pi).
        psi: (B, N+1) headings, rad.
        kappa: (B,) the PoI's path curvature, 1/m.
        length: m the PoI travels (a float, or (B,), as ``forward``'s).
        ds: m, the largest step between samples.
        geom: chain lengths.
    """
    psi = np.asarray(psi, float)
    kappa, theta = np.asarray(kappa, float), np.asarray(theta, float)
    b, links = geom.poi_offset, _links(geom)
    steps, h = _steps(length, ds, len(kappa))
    s = h[:, None] * np.arange(steps + 1)
    x, y, th = arc(poi_x, poi_y, theta, kappa, s)

    trig = {}  # cos and sin of the PoI's heading at each stage's progress: RK4 asks twice

    def rates(p, k, f):
        t = k + f
        if t not in trig:
            ang = theta + kappa * (h * t)
            trig[t] = (np.cos(ang), np.sin(ang))
        return _backward_rates(p, None, b, links, trig[t])[1]

    heads = _rk4([psi[:, i] for i in range(psi.shape[1])], steps, h, rates)
    c, sn = np.cos(heads), np.sin(heads)
    axle = np.stack([x + b * c[..., -1], y + b * sn[..., -1]], -1)
    out = [axle]
    for i in range(len(links), 0, -1):
        lp, li = links[i - 1]
        axle = axle + np.stack([li * c[..., i] + lp * c[..., i - 1],
                                li * sn[..., i] + lp * sn[..., i - 1]], -1)
        out.append(axle)
    axles = np.stack(out[::-1], -2)
    u, w = _backward_rates([heads[..., i] for i in range(heads.shape[-1])], th, b, links)
    return Rollout(np.stack([x, y], -1), th, heads, axles, np.stack([x, y], -1),
                   u[0], w[0], h)
