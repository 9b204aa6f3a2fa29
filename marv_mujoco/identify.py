"""Identify the MuJoCo models' dynamic parameters, eqs. (6) and (8) (marv-sim identify).

Each robot's own scene (``models/pioneer3dx/scene.xml``, ``models/bebop/scene.xml``:
the robot alone on flat ground) is excited with steps and chirps; linear least
squares as in Martins et al. (2008) regresses the Pioneer's command on
[du/dt, -w^2, u] for (theta1, theta3, theta4) and on [dw/dt, u w, w] for
(theta2, theta5, theta6), the Bebop's world acceleration per axis on
[u_axis, -v_axis] for (K_u, K_v), yaw held at 0 for x, y, z (F(psi) = I).

Choices: commands are held 100 ms (zero-order hold, the paper's 10 Hz loop);
velocities are sampled every 10 ms after ``mj_forward`` (sensors of the sampled
state); derivatives are central differences, leaving out samples whose window
spans a command change (there is no noise). Step-response time constants are
63.2 % rise times from rest, set against the identified first-order model's.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from marv_mujoco import models
from marv_mujoco.controllers.params import BebopModel, PioneerModel

if TYPE_CHECKING:
    import mujoco

# What `marv-sim identify --robot` accepts (the CLI reads it here); mujoco is
# imported only when identifying, so the CLI can read this without it.
ROBOTS = ("pioneer", "bebop", "all")

SAMPLE_PERIOD = 0.01  # s between samples
SAMPLES_PER_HOLD = 10  # samples per 100 ms command hold


@dataclass(frozen=True)
class IdentResult:
    """One robot's identification.

    Attributes:
        robot: "pioneer" or "bebop".
        names: parameter names (theta1..theta6 or K1..K8).
        paper: the paper's values, eq. (7) or Table 1 (units in ``params``).
        identified: the values identified from the MuJoCo model, same units.
        relative_error: (identified - paper) / paper, signed fraction.
        time_constants: name -> (measured 63.2 % rise time of a step from
            rest, s; time constant of the identified first-order model, s).
    """

    robot: str
    names: tuple[str, ...]
    paper: tuple[float, ...]
    identified: tuple[float, ...]
    relative_error: tuple[float, ...]
    time_constants: dict[str, tuple[float, float]]


def _scene(robot: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(models.model_dir() / robot / "scene.xml"))
    return m, mujoco.MjData(m)


def _simulate(m: mujoco.MjModel, d: mujoco.MjData, actuators: tuple[str, ...],
              commands: np.ndarray, read: Callable[[mujoco.MjData], list[float]]) -> np.ndarray:
    """Run `commands` from the "home" keyframe, one row per 100 ms hold.

    Args:
        m: the scene's model.
        d: its data, reset here.
        actuators: names of the actuators, one per column of `commands`.
        commands: (H, len(actuators)) commands, held 100 ms each.
        read: the sampled quantities of the current state.

    Returns:
        (H * SAMPLES_PER_HOLD + 1, len(read(d))) samples, 10 ms apart, from t = 0.
    """
    import mujoco

    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    ids = [m.actuator(a).id for a in actuators]
    out = [read(d)]
    steps = round(SAMPLE_PERIOD / m.opt.timestep)
    for row in commands:
        d.ctrl[ids] = row
        for _ in range(SAMPLES_PER_HOLD):
            mujoco.mj_step(m, d, nstep=steps)
            mujoco.mj_forward(m, d)
            out.append(read(d))
    return np.asarray(out)


def _derivative(y: np.ndarray, commands: np.ndarray, dt: float) -> tuple[np.ndarray, ...]:
    """Central differences of `y`, at the samples whose window holds one command.

    Returns:
        (dy/dt, y, command) at the kept samples, the command expanded per sample.
    """
    c = np.repeat(commands, SAMPLES_PER_HOLD, axis=0)
    k = np.arange(1, len(c))
    k = k[np.all(c[k] == c[k - 1], axis=1)]
    return (y[k + 1] - y[k - 1]) / (2 * dt), y[k], c[k]


def _steps(rng: np.random.Generator, n: int, amp: float) -> np.ndarray:
    """Zero-mean random steps: pairs of levels +a, -a held 0.8-2 s each, n holds."""
    out: list[float] = []
    while len(out) < n:
        a, hold = rng.uniform(-amp, amp), int(rng.integers(8, 21))
        out += [a] * hold + [-a] * hold
    return np.asarray(out[:n])


def _chirp(rng: np.random.Generator, n: int, amp: float, f0: float, f1: float) -> np.ndarray:
    """Linear chirp from f0 to f1 (Hz), amplitude amp, random phase, n holds."""
    t = np.arange(n) * 0.1
    return amp * np.sin(2 * np.pi * (f0 * t + (f1 - f0) * t ** 2 / (0.2 * n))
                        + rng.uniform(0, 2 * np.pi))


def _rise_time(y: np.ndarray, dt: float) -> float:
    """63.2 % rise time of a step response from t = 0 (final value: the last sample), s."""
    y = y / y[-1]
    k = int(np.argmax(y >= 1 - np.exp(-1.0)))
    return float(dt * (k - 1 + (1 - np.exp(-1.0) - y[k - 1]) / (y[k] - y[k - 1])))


def _result(robot: str, names, paper, identified, time_constants) -> IdentResult:
    ident = tuple(float(v) for v in identified)
    err = tuple((i - p) / p for i, p in zip(ident, paper, strict=True))
    return IdentResult(robot, tuple(names), tuple(paper), ident, err, time_constants)


def identify_pioneer(seed: int = 0) -> IdentResult:
    """Identify theta_1..theta_6 of eq. (6) from the MuJoCo tractor.

    Four 20 s runs from rest: u steps while w chirps (0.05-1.5 Hz), u chirps
    while w steps (amplitudes 0.5 m/s, 1.5 rad/s), so that the cross terms w^2
    and u w are excited; then both again with u negated. The mirror cancels,
    from the w^2 and u w columns, the residual of what eq. (6) leaves out (the
    drive's servo lag), which is odd in u in the u equation and does not depend
    on u in the w equation; without it theta5 scatters with the seed.

    Args:
        seed: seed of the step levels, step durations and chirp phases.

    Returns:
        The identification against eq. (7).
    """
    rng = np.random.default_rng(seed)
    m, d = _scene("pioneer3dx")
    dt = SAMPLE_PERIOD
    n, acts = 200, ("drive_u", "drive_w")
    runs = [np.column_stack([_steps(rng, n, 0.5), _chirp(rng, n, 1.5, 0.05, 1.5)]),
            np.column_stack([_chirp(rng, n, 0.5, 0.05, 1.5), _steps(rng, n, 1.5)])]
    runs += [r * [-1.0, 1.0] for r in runs]
    vel, gyro = m.sensor("axle_vel").adr[0], m.sensor("axle_gyro").adr[0] + 2

    def read(dd: mujoco.MjData) -> list[float]:
        return [dd.sensordata[vel], dd.sensordata[gyro]]

    parts = [_derivative(_simulate(m, d, acts, r, read), r, dt) for r in runs]
    dy, y, c = (np.concatenate(p) for p in zip(*parts, strict=True))
    u, w = y.T
    t1, t3, t4 = np.linalg.lstsq(np.column_stack([dy[:, 0], -w ** 2, u]), c[:, 0], rcond=None)[0]
    t2, t5, t6 = np.linalg.lstsq(np.column_stack([dy[:, 1], u * w, w]), c[:, 1], rcond=None)[0]
    step_u = _simulate(m, d, acts, np.tile([0.5, 0.0], (30, 1)), read)  # 3 s steps
    step_w = _simulate(m, d, acts, np.tile([0.0, 1.0], (30, 1)), read)
    tcs = {"theta1/theta4": (_rise_time(step_u[:, 0], dt), float(t1 / t4)),
           "theta2/theta6": (_rise_time(step_w[:, 1], dt), float(t2 / t6))}
    return _result("pioneer", [f"theta{i}" for i in range(1, 7)], PioneerModel().theta,
                   (t1, t2, t3, t4, t5, t6), tcs)


def identify_bebop(seed: int = 0) -> IdentResult:
    """Identify K1..K8 of eq. (8) from the MuJoCo quadrotor.

    For 40 s at zero yaw command, u_x steps then chirps, u_y chirps then steps
    and u_z steps then chirps (0.2-1.5 Hz, zero mean so the altitude stays
    bounded); then u_yaw steps and chirps for 20 s on its own.

    Args:
        seed: seed of the step levels, step durations and chirp phases.

    Returns:
        The identification against Table 1.
    """
    rng = np.random.default_rng(seed)
    m, d = _scene("bebop")
    dt = SAMPLE_PERIOD
    n, acts = 200, ("ux", "uy", "uz", "uyaw")
    z = np.zeros(2 * n)
    trans = np.column_stack([
        np.concatenate([_steps(rng, n, 1.0), _chirp(rng, n, 1.0, 0.2, 1.5)]),
        np.concatenate([_chirp(rng, n, 1.0, 0.2, 1.5), _steps(rng, n, 1.0)]),
        np.concatenate([_steps(rng, n, 0.5), _chirp(rng, n, 0.5, 0.2, 1.5)]), z])
    yaw = np.column_stack([z, z, z, np.concatenate([_steps(rng, n, 1.0),
                                                   _chirp(rng, n, 1.0, 0.2, 1.5)])])
    dof = m.joint("bebop_root").dofadr[0]

    def read(dd: mujoco.MjData) -> list[float]:
        return [*dd.qvel[dof:dof + 3], dd.qvel[dof + 5]]

    K = []
    for cmd, axes in ((trans, (0, 1, 2)), (yaw, (3,))):
        dy, y, c = _derivative(_simulate(m, d, acts, cmd, read), cmd, dt)
        for a in axes:
            K += list(np.linalg.lstsq(np.column_stack([c[:, a], -y[:, a]]), dy[:, a],
                                      rcond=None)[0])
    slow = _simulate(m, d, acts, np.tile([0.5, 0.5, 0.0, 0.0], (500, 1)), read)  # 50 s
    fast = _simulate(m, d, acts, np.tile([0.0, 0.0, 0.5, 0.5], (30, 1)), read)  # 3 s
    tcs = {f"1/K{2 * a + 2}": (_rise_time(resp[:, a], dt), float(1 / K[2 * a + 1]))
           for a, resp in ((0, slow), (1, slow), (2, fast), (3, fast))}
    return _result("bebop", [f"K{i}" for i in range(1, 9)], BebopModel().K, K, tcs)


def _as_dict(r: IdentResult) -> dict:
    return {"names": list(r.names), "paper": list(r.paper), "identified": list(r.identified),
            "relative_error": list(r.relative_error),
            "time_constants_s": {k: {"measured": v[0], "model": v[1]}
                                 for k, v in r.time_constants.items()}}


def _table(r: IdentResult) -> str:
    lines = [r.robot, f"  {'parameter':<14}{'paper':>13}{'identified':>13}{'error %':>10}"]
    lines += [f"  {n:<14}{p:>13.5g}{i:>13.5g}{100 * e:>10.2f}"
              for n, p, i, e in zip(r.names, r.paper, r.identified, r.relative_error,
                                    strict=True)]
    lines += [f"  {'time constant':<14}{'step, s':>13}{'model, s':>13}{'error %':>10}"]
    lines += [f"  {k:<14}{a:>13.4f}{b:>13.4f}{100 * (a - b) / b:>10.2f}"
              for k, (a, b) in r.time_constants.items()]
    return "\n".join(lines)


def main_identify(robot: str, as_json: bool = False, seed: int = 0) -> int:
    """Identify and print the parameters of one robot or both (marv-sim identify).

    Args:
        robot: "pioneer", "bebop" or "all".
        as_json: print a JSON document {robot: {...}} instead of tables.
        seed: seed of the excitation signals.

    Returns:
        0, the exit status.

    Raises:
        ValueError: on an unknown robot.
    """
    runs = {"pioneer": identify_pioneer, "bebop": identify_bebop}
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}: {', '.join(ROBOTS[:-1])} or {ROBOTS[-1]}")
    results = [f(seed) for name, f in runs.items() if robot in (name, "all")]
    if as_json:
        print(json.dumps({r.robot: _as_dict(r) for r in results}, indent=2))
    else:
        print("\n\n".join(_table(r) for r in results))
    return 0
