"""The command path from the controller to the robots: lost commands, then actuator limits.

Each robot keeps the last command it received (its target); a lost command
leaves the target unchanged. The robot then executes its target through its
own limits: the Pioneer ramps its set-point from what it executed last period
and caps wheel and rotation speeds, the Bebop clamps its normalised commands.
The runner applies this stage before ``backend.advance``, so both backends
execute the same commands. The limits belong to the robots, not to the
paper's controller, which never sees them.

Sources of the limits:

* Pioneer 3-DX datasheet (Adept MobileRobots): maximum translational speed
  1.2 m/s and maximum rotational speed 300 deg/s. The speed limit is taken per
  wheel (|u +- w d / 2| <= 1.2 m/s), the way a differential drive reaches it.
* Pioneer firmware set-point ramps: TransAccel 300 mm/s^2 and RotAccel
  100 deg/s^2 are the firmware defaults as recalled from the Pioneer 3
  Operations Manual (not in the datasheet; ARIA's p3dx parameter files leave
  them to the robot's flash). The ramp acts on the velocity set-point.
* Bebop 2 (Parrot ARSDK3 piloting command PCMD): roll, pitch, yaw and gaz are
  signed percentages, i.e. the paper's normalised commands in [-1, 1]; 1 means
  the SDK's MaxTilt (default 15 deg, settable 5-35 deg; horizontal channels),
  MaxRotationSpeed (yaw) and MaxVerticalSpeed (default 1 m/s, settable up to
  6 m/s in recent firmware). With Table 1, u_z = 1 holds K5/K6 = 0.99 m/s
  and u_yaw = 1 holds K7/K8 = 2.08 rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marv_mujoco import streams
from marv_mujoco.controllers.params import DEG
from marv_mujoco.controllers.state import Commands
from marv_mujoco.models import robots


@dataclass(frozen=True)
class ActuatorLimits:
    """What the Pioneer and the Bebop can execute (off unless `enabled`).

    Attributes:
        enabled: apply the limits at all (off keeps the paper's ideal actuators).
        tractor_wheel_speed: m/s, maximum speed of either drive wheel.
        tractor_track: m, wheel track d used to split (u, w) into wheel speeds;
            None takes the Pioneer model's (``models/pioneer3dx``).
        tractor_rotation_speed: rad/s, maximum |w_0ref|.
        tractor_acceleration: m/s^2, set-point ramp of u_0ref (0: no ramp).
        tractor_rotation_acceleration: rad/s^2, set-point ramp of w_0ref (0: no ramp).
        uav_command: (4,) maximum |u| of the normalised Bebop commands
            (body vx, vy, vz, yaw rate), 1 = 100 % of the SDK's setting.
    """

    enabled: bool = False
    tractor_wheel_speed: float = 1.2
    tractor_track: float | None = None
    tractor_rotation_speed: float = 300.0 * DEG
    tractor_acceleration: float = 0.3
    tractor_rotation_acceleration: float = 100.0 * DEG
    uav_command: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)


def _ramp(target: float, previous: float, rate: float, dt: float) -> float:
    if rate <= 0.0:
        return target
    step = rate * dt
    return min(max(target, previous - step), previous + step)


def limit_tractor(target: np.ndarray, previous: np.ndarray, lim: ActuatorLimits,
                  dt: float) -> np.ndarray:
    """Pioneer set-point after the firmware ramp, the rotation cap and the wheel cap.

    The ramp moves the set-point from `previous` towards `target` by at most
    acceleration * dt; the wheel cap then scales (u, w) together, keeping the
    commanded curvature, so that the faster wheel runs at the limit. The speed
    caps are hard; the ramp holds wherever the caps do not have to cut in.

    Args:
        target: (2,) (u_0ref, w_0ref) the robot received, m/s and rad/s.
        previous: (2,) set-point the robot executed over the last period.
        lim: the limits.
        dt: s, control period.

    Returns:
        (2,) the executed set-point.
    """
    u = _ramp(float(target[0]), float(previous[0]), lim.tractor_acceleration, dt)
    w = _ramp(float(target[1]), float(previous[1]), lim.tractor_rotation_acceleration, dt)
    w = min(max(w, -lim.tractor_rotation_speed), lim.tractor_rotation_speed)
    track = robots.pioneer().track if lim.tractor_track is None else lim.tractor_track
    fastest = abs(u) + 0.5 * track * abs(w)
    if fastest > lim.tractor_wheel_speed:
        scale = lim.tractor_wheel_speed / fastest
        u, w = u * scale, w * scale
    return np.array([u, w])


def limit_uav(target: np.ndarray, lim: ActuatorLimits) -> np.ndarray:
    """Bebop commands clipped channel by channel to +-uav_command (the SDK clamps PCMD)."""
    cap = np.asarray(lim.uav_command, float)
    return np.clip(np.asarray(target, float), -cap, cap)


@dataclass(frozen=True)
class Actuation:
    """What the robots executed over one period.

    Attributes:
        commands: executed commands (after drops and limits).
        tractor_delivered: the tractor received this period's command.
        uav_delivered: the UAV received this period's command.
        tractor_saturated: a limit changed the tractor's target.
        uav_saturated: a limit changed the UAV's target.
    """

    commands: Commands
    tractor_delivered: bool
    uav_delivered: bool
    tractor_saturated: bool
    uav_saturated: bool


class CommandChannel:
    """Links to both robots and their actuator limits, for one run.

    Args:
        drop_rate: probability that one robot's command of a period is lost.
        limits: the robots' limits (ignored unless enabled).
        sample_time: s, control period (for the set-point ramps).
        seed: ``run.seed``; each robot's link has its own stream.
    """

    def __init__(self, drop_rate: float, limits: ActuatorLimits, sample_time: float,
                 seed: int):
        self.drop_rate = drop_rate
        self.limits = limits
        self.sample_time = sample_time
        self._rng_tractor = streams.stream(seed, streams.TRACTOR_COMMAND_DROP)
        self._rng_uav = streams.stream(seed, streams.UAV_COMMAND_DROP)
        # Robots at rest: zero targets and set-points until a command arrives.
        self._target_tractor = np.zeros(2)
        self._target_uav = np.zeros(4)
        self._executed_tractor = np.zeros(2)
        self._tractor_range = robots.pioneer().ctrl_range
        self._uav_range = robots.bebop().ctrl_range

    def _delivered(self, rng: np.random.Generator) -> bool:
        return not (self.drop_rate > 0.0 and rng.random() < self.drop_rate)

    def transmit(self, commands: Commands) -> Actuation:
        """Send one period's commands; returns what the robots' actuators receive.

        Lost commands leave each robot's target as it was; enabled limits act on
        the target; last, each actuator's input range (its ``ctrlrange`` in the
        MJCF) bounds what it receives, on both backends alike. A command is
        flagged saturated whenever any of these changed it.
        """
        got_t, got_u = self._delivered(self._rng_tractor), self._delivered(self._rng_uav)
        if got_t:
            self._target_tractor = np.array(commands.tractor, float)  # a copy: ours to hold
        if got_u:
            self._target_uav = np.array(commands.uav, float)
        tractor, uav = self._target_tractor, self._target_uav
        if self.limits.enabled:
            tractor = limit_tractor(tractor, self._executed_tractor, self.limits,
                                    self.sample_time)
            uav = limit_uav(uav, self.limits)
        tractor, sat_t = _clipped(tractor, self._target_tractor, self._tractor_range)
        uav, sat_u = _clipped(uav, self._target_uav, self._uav_range)
        self._executed_tractor = tractor.copy()
        return Actuation(Commands(tractor, uav), got_t, got_u, sat_t, sat_u)


def _clipped(value: np.ndarray, target: np.ndarray, bounds) -> tuple[np.ndarray, bool]:
    """`value` within the actuator's input range, and whether it differs from `target`.

    ``np.clip`` and ``np.any(clipped != target)`` on plain floats (a NaN stays
    NaN and counts as changed; the bounds are never zero, so no zero's sign is
    at stake): these are a few numbers every period.

    Args:
        value: (n,) what the limits left of the target.
        target: (n,) what the robot received.
        bounds: ((n,) lower, (n,) upper) bounds (``robots`` ``ctrl_range``).
    """
    out = [lo if v < lo else hi if v > hi else v
           for v, lo, hi in zip(value.tolist(), *bounds, strict=True)]
    return np.array(out), any(a != b for a, b in zip(out, target.tolist(), strict=True))
