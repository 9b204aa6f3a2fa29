"""From the log's poses to one MuJoCo pose per video frame (pure numpy).

The poses of the log instants come from ``backends.scene_pose.qpos_track``.
Frames between the 10 Hz log instants are interpolated (linear, quaternions
normalised), so a log always renders to the same frames.
"""

from __future__ import annotations

import math

import numpy as np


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
