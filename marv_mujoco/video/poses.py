"""From a trajectory log to one MuJoCo pose per video frame (pure numpy).

MuJoCo runs log their full qpos at every control instant. For kinematic runs
the pose is rebuilt in the same composed scene: the tractor's free joint from
its logged pose, the hitch hinges from gamma, the UAV from its position and
yaw, and the wheels turned by the distance they rolled. Frames between the
10 Hz log instants are interpolated (linear, quaternions normalised), so a
log always renders to the same frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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
    return q


def frame_times(duration: float, fps: float, speed: float) -> np.ndarray:
    """Simulated time of every video frame, s (playback `speed` times real time)."""
    n = int(math.floor(duration * fps / speed + 1e-9)) + 1
    return np.arange(n) * (speed / fps)


def interpolate(track: np.ndarray, t_log: np.ndarray, t: float,
                quat_slices: tuple[slice, ...] = ()) -> np.ndarray:
    """Pose at time t between two log instants (clamped to the log's span).

    Args:
        track: (T, n) values at the log instants.
        t_log: (T,) log times, s, increasing.
        t: s.
        quat_slices: slices holding unit quaternions, renormalised after blending.

    Returns:
        (n,) interpolated values.
    """
    if t <= t_log[0] or len(t_log) == 1:
        return track[0].copy()
    if t >= t_log[-1]:
        return track[-1].copy()
    k = int(np.searchsorted(t_log, t, side="right") - 1)
    a = (t - t_log[k]) / (t_log[k + 1] - t_log[k])
    q0, q1 = track[k], track[k + 1]
    out = (1.0 - a) * q0 + a * q1
    for s in quat_slices:
        if np.dot(q0[s], q1[s]) < 0.0:  # the short way round
            out[s] = (1.0 - a) * q0[s] - a * q1[s]
        out[s] /= np.linalg.norm(out[s])
    return out


def smooth_chase(points: np.ndarray, headings: np.ndarray, dt: float,
                 tau: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """First-order smoothing of a chase camera's target and azimuth.

    Args:
        points: (F, D) target positions per frame, m (any dimension D).
        headings: (F,) direction of travel per frame, rad.
        dt: s of simulated time between frames.
        tau: s, time constant.

    Returns:
        Smoothed (F, D) positions and (F,) azimuths (unwrapped), deterministic.
    """
    alpha = 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
    h = np.unwrap(headings)
    p = np.empty_like(points)
    a = np.empty_like(h)
    if len(points):
        p[0], a[0] = points[0], h[0]
    for k in range(1, len(points)):
        p[k] = p[k - 1] + alpha * (points[k] - p[k - 1])
        a[k] = a[k - 1] + alpha * (h[k] - a[k - 1])
    return p, a
