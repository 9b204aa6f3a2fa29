"""The composed scene's pose from the chain's state: kinematic runs rendered like MuJoCo ones.

MuJoCo runs log their full qpos at every control instant. For kinematic runs
the pose is rebuilt in the same composed scene: the tractor's free joint from
its logged pose, the hitch hinges from gamma, the UAV from its position and
yaw, and the wheels turned by the distance they rolled. On a terrain the
chain is stood on the ground at each instant, as the backend stands its start. The video and the
UAV's camera (``perception``) both pose the scene this way. Pure numpy except
``scene_layout``, which reads a MuJoCo backend's model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from marv_mujoco.controllers import chain


@dataclass(frozen=True)
class Layout:
    """Where each part of the scene lives in qpos.

    Attributes:
        template: (nq,) settled initial qpos (z heights, pitch hinges).
        tractor_q: first qpos index of the tractor's free joint.
        uav_q: first qpos index of the UAV's free joint.
        hitch_q: (N,) qpos indices of the yaw hinges (angle = gamma_i).
        tractor_wheels_q: (left, right) qpos indices.
        trailer_wheels_q: (N, 2) qpos indices.
        wheel_radius: m, tractor tyres.
        track: m, tractor wheel track.
        trailer_wheel_radius: m.
        stand: on a terrain, (qpos, tractor_pose, gamma) -> the qpos with the chain
            stood on the ground there (``MujocoBackend.standing_qpos``); None on
            the flat floor, where the template's heights hold everywhere.
    """

    template: np.ndarray
    tractor_q: int
    uav_q: int
    hitch_q: tuple[int, ...]
    tractor_wheels_q: tuple[int, int]
    trailer_wheels_q: tuple[tuple[int, int], ...]
    wheel_radius: float
    track: float
    trailer_wheel_radius: float
    stand: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None

    @property
    def quat_slices(self) -> tuple[slice, slice]:
        """Qpos slices of the two free joints' quaternions."""
        return (slice(self.tractor_q + 3, self.tractor_q + 7),
                slice(self.uav_q + 3, self.uav_q + 7))


def _yaw_quat(yaw: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)], 1)


def _cumulative(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])


def qpos_track(log: dict, layout: Layout) -> np.ndarray:
    """(T, nq) scene pose at every log instant.

    Args:
        log: trajectory arrays.
        layout: the scene's qpos layout.

    Returns:
        The logged qpos for MuJoCo runs, a rebuilt one otherwise.
    """
    if "qpos" in log:
        return np.asarray(log["qpos"], float)
    t = log["t"]
    T = len(t)
    q = np.tile(layout.template, (T, 1))
    tr = log["tractor_pose"]
    a = layout.tractor_q
    q[:, a] = tr[:, 0]
    q[:, a + 1] = tr[:, 1]
    q[:, a + 3:a + 7] = _yaw_quat(tr[:, 2])
    for i, j in enumerate(layout.hitch_q):
        q[:, j] = log["gamma"][:, i]
    u, w = log["tractor_velocity"][:, 0], log["tractor_velocity"][:, 1]
    half = 0.5 * layout.track
    q[:, layout.tractor_wheels_q[0]] += _cumulative((u - w * half) / layout.wheel_radius, t)
    q[:, layout.tractor_wheels_q[1]] += _cumulative((u + w * half) / layout.wheel_radius, t)
    tp = log["trailer_poses"]
    for i, (jl, jr) in enumerate(layout.trailer_wheels_q):
        dxy = np.diff(tp[:, i, :2], axis=0)
        fwd = dxy[:, 0] * np.cos(tp[1:, i, 2]) + dxy[:, 1] * np.sin(tp[1:, i, 2])
        roll = np.concatenate([[0.0], np.cumsum(fwd)]) / layout.trailer_wheel_radius
        q[:, jl] += roll
        q[:, jr] += roll
    b = layout.uav_q
    q[:, b:b + 3] = log["uav_pos"]
    q[:, b + 3:b + 7] = _yaw_quat(log["uav_yaw"])
    if layout.stand is not None:  # on terrain the chain climbs, rolls and pitches
        for k in range(T):
            q[k] = layout.stand(q[k], tr[k], log["gamma"][k])
    return q


def scene_layout(backend) -> Layout:
    """The qpos layout of a MuJoCo backend's composed scene, its settled start as template.

    Args:
        backend: a ``MujocoBackend`` at its initial conditions.
    """
    from marv_mujoco.models import robots

    m, n = backend.model, backend.names

    def q(name):
        return int(m.joint(name).qposadr[0])

    pioneer = robots.pioneer()
    return Layout(
        template=backend.initial_qpos.copy(), tractor_q=q(n.tractor_joint), uav_q=q(n.uav_joint),
        hitch_q=tuple(q(j) for j in n.hitch_yaw_joints),
        tractor_wheels_q=tuple(q(j) for j in n.drive_wheel_joints),
        trailer_wheels_q=tuple(tuple(q(j) for j in pair) for pair in n.trailer_wheel_joints),
        wheel_radius=pioneer.wheel_radius, track=pioneer.track,
        trailer_wheel_radius=robots.trailer().wheel_radius,
        stand=backend.standing_qpos if backend.pose_on_terrain else None)


def qpos_of_state(state, geom, layout: Layout) -> np.ndarray:
    """(nq,) scene pose of one kinematic state (wheels at their template angles).

    Args:
        state: a ``SystemState`` (true or measured).
        geom: the chain's lengths.
        layout: the scene's qpos layout.
    """
    m = state.marv
    psi = np.asarray(m.psi, float)
    axles = chain.axle_positions(m.x0, m.y0, psi, geom)
    log = {"t": np.array([state.t]), "tractor_pose": np.array([[m.x0, m.y0, psi[0]]]),
           "gamma": chain.hitch_angles(psi)[None], "tractor_velocity": np.array([[m.u0, m.w0]]),
           "trailer_poses": np.column_stack([axles[1:], psi[1:]])[None],
           "uav_pos": np.asarray(state.uav.pos, float)[None],
           "uav_yaw": np.array([state.uav.yaw])}
    return qpos_track(log, layout)[0]
