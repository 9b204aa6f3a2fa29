"""Typed, immutable state and command containers shared by controllers and backends."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MarvState:
    """Measured MARV state.

    Attributes:
        x0: tractor axle midpoint x, m, world.
        y0: tractor axle midpoint y, m, world.
        psi: (N+1,) headings, rad, world, tractor first.
        u0: tractor forward speed, m/s.
        w0: tractor yaw rate, rad/s.
        psi_rate: (N+1,) measured heading rates, rad/s.
        z0: height of the ground under the tractor's axle midpoint, m, world (0 on
            the flat floor): the formation's z_f driving forward.
        poi_z: height of the ground under the PoI, m, world (0 on the flat floor):
            the formation's z_f reversing. Both are sensed from the true pose and
            the terrain (``runner.Plant``), not corrupted by ``[sensing]``.
    """

    x0: float
    y0: float
    psi: np.ndarray
    u0: float
    w0: float
    psi_rate: np.ndarray
    z0: float = 0.0
    poi_z: float = 0.0


@dataclass(frozen=True)
class UavState:
    """Measured UAV state.

    Attributes:
        pos: (3,) centre-of-mass position, m, world.
        vel: (3,) velocity, m/s, world.
        yaw: rad, world.
        yaw_rate: rad/s.
    """

    pos: np.ndarray
    vel: np.ndarray
    yaw: float
    yaw_rate: float


@dataclass(frozen=True)
class SystemState:
    """What the controller sees at one control instant.

    Attributes:
        t: time, s.
        marv: MARV state.
        uav: UAV state.
    """

    t: float
    marv: MarvState
    uav: UavState


@dataclass(frozen=True)
class Commands:
    """Commands held (zero-order hold) over one control period.

    Attributes:
        tractor: (2,) (u_0ref, w_0ref) sent to the Pioneer, m/s and rad/s.
        uav: (4,) body-frame (vx, vy, vz, yaw rate) sent to the Bebop autopilot.
    """

    tractor: np.ndarray
    uav: np.ndarray
