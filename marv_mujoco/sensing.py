"""The sensing layer between a backend and the controller: noise, bias, delay, drops.

The runner measures the plant with ``backend.observe()`` and hands the
controller ``Sensor.measure(state)`` instead, so the faults are the same on
every backend. Order within one control instant k:

1. the true state is sampled and corrupted: x_meas = x + bias + std * n_k,
   n_k ~ N(0, I) from the noise stream;
2. it enters a delay line: the controller's candidate is the sample of
   instant k - delay_steps (the first sample before that);
3. the candidate is lost with probability drop_rate (drop stream); the
   controller then keeps the last sample it received. Instant 0 is never
   lost: there is nothing to hold yet.

Noise levels are per kind of signal and apply to both vehicles, in the world
frame: positions (tractor axle x, y; UAV x, y, z), headings (every psi_i and
the UAV yaw), speeds (u_0; UAV vx, vy, vz) and rates (every heading rate,
w_0 = the tractor's, and the UAV yaw rate).

Presets (explicit keys override them):

* ``optitrack``: a motion-capture room like the paper's. Position 0.5 mm and
  heading 0.1 deg standard deviation: OptiTrack's specification is
  sub-millimetre positional and about 0.1 deg rotational error, and
  Furtado et al., "Comparative analysis of OptiTrack motion capture systems"
  (2019) measured errors of 0.2-1 mm on moving bodies. Speeds and rates are
  differences of poses: sqrt(2) * std / T_s at T_s = 0.1 s gives 7 mm/s and
  1.4 deg/s (0.025 rad/s). No bias.
* ``odometry``: wheel encoders plus a yaw gyro, a project choice of order of
  magnitude: 1 cm / 1 deg noise with a 2 cm / 1 deg bias (what dead reckoning
  accumulates over metres of travel at 1-2 % of distance), 5 mm/s speed noise
  (one 0.485 mm Pioneer encoder tick per wheel over 0.1 s) with a 1 % bias at
  0.15 m/s, 0.01 rad/s rate noise with a 0.005 rad/s gyro bias.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from marv_mujoco import streams
from marv_mujoco.controllers.params import DEG, Obstacle
from marv_mujoco.controllers.state import MarvState, SystemState, UavState


@dataclass(frozen=True)
class SensingSpec:
    """The ``[sensing]`` table: what separates the measured from the true state.

    Attributes:
        preset: none, optitrack or odometry (fills the levels not given).
        position_std: m, Gaussian noise on positions.
        position_bias: m, constant offset added to every position coordinate.
        heading_std: rad, noise on headings and the UAV yaw.
        heading_bias: rad.
        velocity_std: m/s, noise on u_0 and the UAV velocity.
        velocity_bias: m/s.
        rate_std: rad/s, noise on heading rates and the UAV yaw rate.
        rate_bias: rad/s.
        delay_steps: measurement delay in whole control periods.
        drop_rate: probability that a measurement is lost (the last one is held).
        command_drop_rate: probability that a period's command to a robot is
            lost (each robot drawn independently; it keeps its last command).
        obstacle_offsets: ((dx, dy), ...) m, error of each obstacle's position
            as the controller knows it (empty: none).
        obstacle_position_std: m, random error added to each coordinate of
            every obstacle the controller knows, drawn once per run.
    """

    preset: str = "none"
    position_std: float = 0.0
    position_bias: float = 0.0
    heading_std: float = 0.0
    heading_bias: float = 0.0
    velocity_std: float = 0.0
    velocity_bias: float = 0.0
    rate_std: float = 0.0
    rate_bias: float = 0.0
    delay_steps: int = 0
    drop_rate: float = 0.0
    command_drop_rate: float = 0.0
    obstacle_offsets: tuple[tuple[float, float], ...] = ()
    obstacle_position_std: float = 0.0

    @property
    def noisy(self) -> bool:
        """Any noise or bias on the state."""
        return any(getattr(self, f"{k}_{s}") != 0.0 for k in ("position", "heading", "velocity",
                                                              "rate") for s in ("std", "bias"))

    @property
    def active(self) -> bool:
        """Anything between the true and the measured state."""
        return self.noisy or self.delay_steps > 0 or self.drop_rate > 0.0


PRESETS = MappingProxyType({
    "none": MappingProxyType({}),
    "optitrack": MappingProxyType({
        "position_std": 0.0005, "heading_std": 0.1 * DEG,
        "velocity_std": 0.007, "rate_std": 0.025}),
    "odometry": MappingProxyType({
        "position_std": 0.01, "position_bias": 0.02, "heading_std": 1.0 * DEG,
        "heading_bias": 1.0 * DEG, "velocity_std": 0.005, "velocity_bias": 0.0015,
        "rate_std": 0.01, "rate_bias": 0.005}),
})


def with_preset(spec: SensingSpec, given: set[str]) -> SensingSpec:
    """`spec` with its preset's levels for every field not in `given`."""
    levels = {k: v for k, v in PRESETS[spec.preset].items() if k not in given}
    return dataclasses.replace(spec, **levels)


def believed_obstacles(spec: SensingSpec, obstacles: tuple[Obstacle, ...],
                       seed: int) -> tuple[Obstacle, ...]:
    """The obstacles as the controller knows them: true position plus the errors.

    Args:
        spec: the sensing table (offsets and random error).
        obstacles: the true obstacles (the simulator places these).
        seed: ``run.seed``; the random error has its own stream.

    Returns:
        The controller's obstacles, same radii.
    """
    offsets = np.zeros((len(obstacles), 2))
    if spec.obstacle_offsets:
        offsets += np.asarray(spec.obstacle_offsets, float)
    if spec.obstacle_position_std > 0.0:
        rng = streams.stream(seed, streams.OBSTACLE_ERROR)
        offsets += spec.obstacle_position_std * rng.standard_normal((len(obstacles), 2))
    return tuple(dataclasses.replace(o, x=o.x + dx, y=o.y + dy)
                 for o, (dx, dy) in zip(obstacles, offsets.tolist(), strict=True))


class Sensor:
    """Stateful measurement of one run (delay line, held sample, random streams).

    Args:
        spec: the sensing table.
        seed: ``run.seed``.
    """

    def __init__(self, spec: SensingSpec, seed: int):
        self.spec = spec
        self._noise = streams.stream(seed, streams.MEASUREMENT_NOISE)
        self._drop = streams.stream(seed, streams.MEASUREMENT_DROP)
        self._line: deque[SystemState] = deque(maxlen=spec.delay_steps + 1)
        self._held: SystemState | None = None
        self._active = spec.active  # asked every control period

    def _corrupt(self, s: SystemState) -> SystemState:
        sp = self.spec
        m, u = s.marv, s.uav
        n = len(m.psi)
        # One fixed-size draw per instant, whatever the levels: changing one
        # level never shifts another channel's samples.
        sizes = (2, n, 1, n, 3, 1, 3, 1)
        z_xy, z_psi, (z_u0,), z_rate, z_pos, (z_yaw,), z_vel, (z_yr,) = np.split(
            self._noise.standard_normal(sum(sizes)), np.cumsum(sizes)[:-1])
        pos = sp.position_bias + sp.position_std * z_xy
        rate = np.asarray(m.psi_rate, float) + sp.rate_bias + sp.rate_std * z_rate
        marv = MarvState(
            m.x0 + float(pos[0]), m.y0 + float(pos[1]),
            np.asarray(m.psi, float) + sp.heading_bias + sp.heading_std * z_psi,
            m.u0 + sp.velocity_bias + sp.velocity_std * float(z_u0),
            float(rate[0]), rate, m.z0, m.poi_z)  # w_0: the tractor's heading rate, one sensor
        uav = UavState(
            np.asarray(u.pos, float) + sp.position_bias + sp.position_std * z_pos,
            np.asarray(u.vel, float) + sp.velocity_bias + sp.velocity_std * z_vel,
            u.yaw + sp.heading_bias + sp.heading_std * float(z_yaw),
            u.yaw_rate + sp.rate_bias + sp.rate_std * float(z_yr))
        return SystemState(s.t, marv, uav)

    def measure(self, state: SystemState) -> tuple[SystemState, bool]:
        """What the controller receives at this instant.

        Args:
            state: the true state from the backend.

        Returns:
            (measured state, fresh): fresh is False when the sample was lost and
            the last received one is held.
        """
        if not self._active:
            return state, True
        sample = self._corrupt(state) if self.spec.noisy else state
        self._line.append(sample)
        candidate = self._line[0]
        lost = self.spec.drop_rate > 0.0 and self._drop.random() < self.spec.drop_rate
        if lost and self._held is not None:
            return self._held, False
        self._held = candidate
        return candidate, True
