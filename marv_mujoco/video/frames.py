"""What each video frame shows: the scene's pose, the camera and the overlays, per frame.

The frames depend only on the scenario, the log and the options, so a saved
run re-renders to the same frames. Rendering them is ``renderer.py``'s job;
encoding them is ``encoder.py``'s.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from marv_mujoco.backends.scene_pose import Layout, qpos_track, scene_layout
from marv_mujoco.scenario import Scenario
from marv_mujoco.terrain import Surface

from .options import CAMERAS, VideoOptions
from .plan_marks import PlanTrack
from .poses import frame_times, interpolate, smooth_chase
from .renderer import FrameRenderer, Overlay, View

# The chase view looks at a point between the MARV's centre and the UAV, from
# behind the direction of travel. At 4.2 m and -30 deg, a quarter of the way
# to the UAV, the Bebop's rotors span at least 64 px at 720p over the paper
# run (about 50 px from the former 5 m, -24 deg view), and the UAV and the
# whole MARV stay at least 80 px inside the frame and clear of the inset
# (tested by segmentation; a closer 3.6 m view cut the tractor off).
CHASE_DISTANCE = 4.2  # m
CHASE_ELEVATION = -30.0  # deg
CHASE_UAV_WEIGHT = 0.25  # share of the UAV in the look-at point
CHASE_MIN_HEIGHT = 0.35  # m, look-at height floor
HIDDEN_GROUP = 4  # a geom group that MuJoCo's default MjvOption does not show


@dataclass(frozen=True)
class FrameSpec:
    """One frame's inputs.

    Attributes:
        t: s, log time of the frame.
        qpos: (nq,) scene pose.
        view: main camera.
        overlay: marks and status text.
    """

    t: float
    qpos: np.ndarray
    view: View
    overlay: Overlay


def scene_for(sc: Scenario):
    """The composed model of a scenario and its qpos layout (settled start as template)."""
    from marv_mujoco.backends.mujoco_backend import MujocoBackend
    from marv_mujoco.scenario import initial_conditions

    be = MujocoBackend(sc, *initial_conditions(sc))
    return be.model, scene_layout(be)


def _status_text(log: dict, k: int, t: float) -> str:
    g = np.degrees(log["gamma"][k])
    gam = "  ".join(f"gamma{i + 1} {v:+6.1f} deg" for i, v in enumerate(g))
    text = f"t {t:6.1f} s   {gam}"
    for key, label in (("avoidance_active", "avoidance"), ("gain_adjust_active", "gain adj.")):
        if key in log:  # a controller that does not report it shows nothing
            text += f"   {label} {'ON ' if log[key][k] else 'off'}"
    return text


def _chase_views(sc: Scenario, log: dict, times: np.ndarray, opts: VideoOptions) -> list[View]:
    t_log = log["t"]
    tractor = np.array([interpolate(log["tractor_pose"][:, :2], t_log, t) for t in times])
    poi = np.array([interpolate(log["poi"], t_log, t) for t in times])   # z: the ground
    uav = np.array([interpolate(log["uav_pos"], t_log, t) for t in times])
    psi_n = np.unwrap(log["trailer_poses"][:, -1, 2])
    heading = np.array([interpolate(psi_n[:, None], t_log, t)[0] for t in times])
    if sc.controller.path_speed < 0:
        heading = heading + math.pi
    w = CHASE_UAV_WEIGHT
    ground = np.column_stack([0.5 * (tractor + poi[:, :2]), poi[:, 2]])
    target, azimuth = smooth_chase((1.0 - w) * ground + w * uav, heading, opts.speed / opts.fps)
    return [View("", (float(p[0]), float(p[1]), max(float(p[2]), CHASE_MIN_HEIGHT)),
                 CHASE_DISTANCE, math.degrees(a), CHASE_ELEVATION)
            for p, a in zip(target, azimuth, strict=True)]


def _perception_marks(log: dict):
    """A function of log row k: the last camera frame's detections and the map's tracks."""
    if "detections" not in log:
        return lambda _k: (np.zeros((0, 3)), np.zeros((0, 4)))
    rows = np.arange(len(log["t"]))
    # The row of the last processed frame at or before each row (-1: none yet).
    last = np.maximum.accumulate(np.where(log["frame_processed"], rows, -1))

    def marks(k: int):
        dets = log["detections"][last[k], :, :3] if last[k] >= 0 else np.zeros((0, 3))
        tracks = np.column_stack([log["map"][k, :, :3], log["map_confirmed"][k]])
        return dets[~np.isnan(dets[:, 0])], tracks[~np.isnan(tracks[:, 0])]

    return marks


def frame_specs(sc: Scenario, log: dict, opts: VideoOptions, layout: Layout,
                plans=()) -> Iterator[FrameSpec]:
    """The inputs of every frame of the video of a logged run, in order.

    Args:
        sc: the run's scenario.
        log: its trajectory arrays.
        opts: video options (camera, fps, speed, trail).
        layout: the composed scene's qpos layout (``scene_for``).
        plans: a planned run's plans (``planned_run.PlanRecord``), in version
            order: each frame draws the one its log row followed
            (``plan_marks``). Empty: none drawn.

    Yields:
        One FrameSpec per frame.
    """
    if opts.camera not in CAMERAS:
        raise ValueError(f"camera = {opts.camera!r}: allowed {', '.join(CAMERAS)}")
    t_log = log["t"]
    track = qpos_track(log, layout)
    times = frame_times(float(t_log[-1] - t_log[0]), opts.fps, opts.speed) + t_log[0]
    views = (_chase_views(sc, log, times, opts) if opts.camera == "chase"
             else [View("overview")] * len(times))
    step = max(1, int(round(0.2 / sc.controller.sample_time)))
    seen = _perception_marks(log)
    in_force = PlanTrack(log, plans, sc.controller.geometry.n_trailers)
    for f, t in enumerate(times):
        k = int(np.clip(np.searchsorted(t_log, t, side="right") - 1, 0, len(t_log) - 1))
        lo = int(np.searchsorted(t_log, t - opts.trail))
        idx = list(range(lo, k + 1, step)) + [k]
        poi_tr = np.column_stack([log["poi"][idx, :2], np.full(len(idx), 0.01)])
        desired = interpolate(log["desired_point"], t_log, t) if "desired_point" in log else None
        ov = Overlay(desired, poi_tr, log["uav_pos"][idx],
                     _status_text(log, k, t) + in_force.text(k, t), *seen(k),
                     sc.perception.obstacle_height, in_force.at(k))
        yield FrameSpec(float(t), interpolate(track, t_log, t, layout.quat_slices), views[f], ov)


def hide_path_markers(model) -> int:
    """Move the composer's static path dashes (``path_*``) to a group no view shows.

    A planned run's overlay draws the plan in force at each frame; the static
    dashes are the plan followed last, which earlier frames did not follow.

    Returns:
        The number of dashes hidden.
    """
    ids = [i for i in range(model.ngeom) if model.geom(i).name.startswith("path_")]
    model.geom_group[ids] = HIDDEN_GROUP
    return len(ids)


def open_renderer(sc: Scenario, opts: VideoOptions, software: bool = True,
                  plans=()) -> tuple[FrameRenderer, Layout]:
    """The composed scene of a scenario, its renderer at the video's size and look, its layout.

    Args:
        sc: the scenario.
        opts: resolution and look (``quality`` None: fast on a software renderer).
        software: whether the GL renderer is a software one.
        plans: a planned run's plans: its static path markers are hidden
            (``hide_path_markers``), the overlay draws the plan in force.

    Returns:
        The renderer (close it) and the scene's qpos layout.
    """
    model, layout = scene_for(sc)
    if plans:
        hide_path_markers(model)
    quality = opts.quality or ("fast" if software else "high")
    ground = None if sc.terrain.flat else Surface(sc.terrain).height
    return FrameRenderer(model, opts.width, opts.height, quality, ground=ground), layout


def iter_frames(sc: Scenario, log: dict, opts: VideoOptions, software: bool = True, plans=()):
    """Yield every frame of the video of a logged run (uint8 RGB, top row first).

    Each frame is a view of the renderer's buffer, valid until the next one:
    copy it to keep it. `plans` as for ``frame_specs``.
    """
    r, layout = open_renderer(sc, opts, software, plans)
    try:
        for spec in frame_specs(sc, log, opts, layout, plans):
            yield r.render(spec.qpos, spec.view, spec.overlay)
    finally:
        r.close()
