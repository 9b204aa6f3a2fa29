"""Every summary number of a run (the content of summary.json), with one entry point.

``run_summary(result, scenario)`` is what the CLI, the sweeps, compare and the
scripts call; the functions above it are its parts. The key lists at the top
say which summary keys each consumer reads, so no other module spells them.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from marv_mujoco import goal_element
from marv_mujoco.clearance import chain_obstacle_clearance, hull_obstacle_clearance, logged_chain
from marv_mujoco.controllers import footprints, maneuver
from marv_mujoco.judge import goal_met, goal_offset
from marv_mujoco.planned_run import deviation
from marv_mujoco.scenario import Scenario
from marv_mujoco.status import RunStatus


class FinishedRun(Protocol):
    """What a summary reads of a run (``runner.RunResult``, which sits above this module)."""

    status: RunStatus
    reason: str
    wall_time: float

    @property
    def log(self) -> Any:
        """The run's log: ``arrays()`` gives its trajectory arrays."""

# What `marv-sim run` prints of the summary.
HEADLINE_KEYS = ("status", "max_abs_gamma_deg", "min_poi_obstacle_distance_m",
                 "path_progress_m", "path_error_rms_m", "realtime_factor")
# Wall-clock measurements: they vary between identical runs.
TIMING_KEYS = ("wall_time_s", "realtime_factor", "planning_time_first_s", "planning_time_total_s")
# Labels and nested or per-episode entries: not one number per run.
NON_SCALAR_KEYS = ("status", "reason", "scenario", "backend", "controller", "ablation",
                   "figures", "collision_events", "path_error_after_avoidance_min_m",
                   "perception", "segment_end_times_s", "segment_durations_s")
# Compared pairwise between runs that differ in one swept key (sweep reports).
PAIRED_KEYS = ("max_abs_gamma_deg", "path_error_rms_m", "path_error_max_m",
               "min_poi_obstacle_distance_m", "min_chain_obstacle_distance_m",
               "min_hull_obstacle_distance_m", "min_body_obstacle_distance_m", "path_progress_m",
               "max_abs_tractor_rate_command_rad_s", "gain_adjust_fraction")


RECOVERY_TOLERANCE = 0.05  # m: the final path error of a run that recovered (study recovery)


def recovered(row: dict[str, Any]) -> bool:
    """Whether a run recovered to its path.

    It did when it completed (no jackknife on the way) and its reference element
    ended within RECOVERY_TOLERANCE of the path.

    Args:
        row: a summary, or a sweep's row of it (``status``, ``path_error_final_m``).
    """
    err = row.get("path_error_final_m")
    return row.get("status") == RunStatus.COMPLETED.value and err not in (None, "", "None") \
        and float(err) < RECOVERY_TOLERANCE


def path_progress(path_s: np.ndarray, length: float, speed: float,
                  plan_version: np.ndarray | None = None) -> float:
    """Arc length travelled along the path in the direction of V_e, m.

    Closed paths are unwrapped: a step of more than half a lap is a wrap.

    Args:
        path_s: (T,) arc length of the closest point, m.
        length: path length, m, of a closed path (inf for an open one: its
            steps are never wraps).
        speed: V_e, m/s (only its sign is used).
        plan_version: (T,) a planned run's ``plan_version``: a step onto a new
            plan (its progress starts at 0) adds nothing.

    Returns:
        Signed progress, m (positive when moving as V_e asks).
    """
    if len(path_s) < 2:
        return 0.0
    ds = np.diff(path_s)
    if plan_version is not None:
        ds = np.where(np.diff(plan_version) != 0, 0.0, ds)
    if math.isfinite(length):
        ds = (ds + 0.5 * length) % length - 0.5 * length
    return float(np.sum(ds) * math.copysign(1.0, speed))


def avoidance_episodes(active: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) row indices of each stretch of active avoidance (end exclusive)."""
    a = np.asarray(active, bool).astype(int)
    edges = np.diff(np.concatenate([[0], a, [0]]))
    return list(zip(np.nonzero(edges == 1)[0].tolist(), np.nonzero(edges == -1)[0].tolist(),
                    strict=True))


def fault_fractions(log: dict[str, np.ndarray]) -> dict:
    """Fraction of control steps with a saturated, lost or held signal.

    Args:
        log: trajectory arrays; logs without the fault keys give no entries.

    Returns:
        tractor_saturated_fraction, uav_saturated_fraction,
        measurement_held_fraction, tractor_command_lost_fraction and
        uav_command_lost_fraction, each in [0, 1].
    """
    out = {}
    if not len(log["t"]):
        return out
    for key, name, lost in (("tractor_saturated", "tractor_saturated_fraction", False),
                            ("uav_saturated", "uav_saturated_fraction", False),
                            ("measurement_fresh", "measurement_held_fraction", True),
                            ("tractor_delivered", "tractor_command_lost_fraction", True),
                            ("uav_delivered", "uav_command_lost_fraction", True)):
        if key in log:
            v = np.asarray(log[key], bool)
            out[name] = float(np.mean(~v if lost else v))
    return out


def contact_summary(log: dict[str, np.ndarray], sample_time: float) -> dict:
    """Body-obstacle clearance and collision episodes, where the backend measured them.

    Args:
        log: trajectory arrays (the MuJoCo backend's extra keys are used if present).
        sample_time: s between rows.

    Returns:
        min_body_obstacle_distance_m, collisions (number of contact episodes),
        collision_events (obstacle, start and end time) and the axles' side slip;
        empty for the kinematic backend.
    """
    if "marv_obstacle_distance" not in log:
        return {}
    d = np.concatenate([log["marv_obstacle_distance"], log["uav_obstacle_distance"]], 1)
    t, contact = log["t"], log["obstacle_contact"]
    events = []
    for j in range(contact.shape[1]):
        c = np.concatenate([[0], contact[:, j].astype(int), [0]])
        for a, b in zip(np.nonzero(np.diff(c) == 1)[0], np.nonzero(np.diff(c) == -1)[0],
                        strict=True):
            events.append({"obstacle": j, "t_start_s": float(t[a]),
                           "t_end_s": float(t[b - 1] + sample_time)})
    slip = log["axle_lateral_slip"]
    return {
        "min_body_obstacle_distance_m": float(d.min()) if d.size else None,
        "collisions": len(events),
        "collision_events": events,
        "axle_slip_rms_m_s": [float(v) for v in np.sqrt(np.mean(slip ** 2, axis=0))]
        if len(slip) else [0.0] * slip.shape[1],
        "axle_slip_max_m_s": [float(v) for v in np.abs(slip).max(axis=0, initial=0.0)],
    }


def _rms(x: np.ndarray) -> float:
    """Root mean square of a series (0 for an empty one)."""
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else 0.0


def _trajectory_summary(log: dict[str, np.ndarray], sc: Scenario) -> dict:
    """The metrics that only need the trajectory and the scenario."""
    path_length = sc.path_geometry.length
    t = log["t"]
    sim_time = float(t[-1] - t[0]) if len(t) else 0.0
    gamma = np.abs(log["gamma"])
    max_gamma = np.degrees(gamma.max(axis=0)) if len(t) else np.zeros(gamma.shape[1])
    obs = log["obstacles"]
    poi = log["poi"][:, :2]
    if len(obs) and len(t):
        d = np.hypot(poi[:, None, 0] - obs[None, :, 0], poi[:, None, 1] - obs[None, :, 1])
        per_obs_center = d.min(axis=0)
        clearance = float((d - obs[None, :, 2]).min()) if "obstacle_boxes" not in log else \
            min(float(footprints.point_gap(o, poi[:, 0], poi[:, 1]).min())
                for o in footprints.log_obstacles(log))
    else:  # no obstacle, or no row yet: nothing came near
        per_obs_center, clearance = np.full(len(obs), math.inf), math.inf
    # Signals a controller does not report are absent from its log, and their
    # summaries are None (controllers.interface).
    qt = log.get("q_tilde")
    episodes = avoidance_episodes(log["avoidance_active"]) if "avoidance_active" in log else []
    recovered = []
    for i, (_s, e) in enumerate(episodes):
        nxt = episodes[i + 1][0] if i + 1 < len(episodes) else len(t)
        after = log["path_error"][e:nxt]
        recovered.append(float(after.min()) if len(after) else math.nan)
    # Only a closed path wraps: on an open one (a manoeuvre's cusp jumps included) every
    # step counts as it is.
    progress = path_progress(log["path_s"], path_length if sc.path_geometry.closed
                             else math.inf, sc.controller.path_speed, log.get("plan_version"))
    rate_cmd = np.abs(log["tractor_command"][:, 1])
    return {
        "sim_time_s": sim_time,
        "max_abs_gamma_deg": [float(v) for v in max_gamma],
        "jackknife": bool(np.any(gamma > sc.run.jackknife_limit)),
        "min_poi_obstacle_distance_m": clearance,
        "min_poi_obstacle_center_distance_m": [float(v) for v in per_obs_center],
        "min_chain_obstacle_distance_m": chain_obstacle_clearance(log, sc.controller.geometry),
        "min_hull_obstacle_distance_m": hull_obstacle_clearance(
            log, sc.controller.geometry.n_trailers),
        "path_progress_m": progress,
        "laps": progress / path_length if math.isfinite(path_length) else None,
        "path_error_rms_m": _rms(log["path_error"]),
        "path_error_max_m": float(log["path_error"].max()) if len(t) else 0.0,
        "path_error_final_m": float(log["path_error"][-1]) if len(t) else None,
        "path_error_after_avoidance_min_m": recovered,
        "formation_shape_error_rms": {
            "rho_m": _rms(qt[:, 3]),
            "alpha_deg": math.degrees(_rms(qt[:, 4])),
            "beta_deg": math.degrees(_rms(qt[:, 5])),
        } if qt is not None else {"rho_m": None, "alpha_deg": None, "beta_deg": None},
        "avoidance_episodes": len(episodes) if "avoidance_active" in log else None,
        "gain_adjust_fraction": (float(np.mean(log["gain_adjust_active"])) if len(t) else 0.0)
        if "gain_adjust_active" in log else None,
        "max_abs_tractor_rate_command_rad_s": float(rate_cmd.max()) if len(t) else 0.0,
        "tractor_rate_command_rms_rad_s": _rms(log["tractor_command"][:, 1]),
        "max_abs_tractor_speed_command_m_s": float(np.abs(log["tractor_command"][:, 0]).max())
        if len(t) else 0.0,
        **fault_fractions(log),
        **goal_summary(_last_plan_rows(log), sc),
        **segment_summary(_last_plan_rows(log), sc),
    }


def _last_plan_rows(log: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A planned run's rows that followed its last plan (its progress, goal and segments).

    Every other run's log is returned as it is.
    """
    version = log.get("plan_version")
    if version is None or not len(version):
        return log
    keep = version == version[-1]
    return {k: log[k][keep] for k in ("t", "path_s", "poi", "tractor_pose", "trailer_poses")}


def as_run(sc: Scenario, plans) -> Scenario:
    """The scenario as it was run: a planned one drives its last plan (a stand-in before).

    Args:
        sc: the scenario.
        plans: the run's plans (``runner.RunResult.plans``), in order.
    """
    return sc.with_plan(plans[-1].plan.maneuver) if plans else sc


def planning_summary(log: dict[str, np.ndarray], sc: Scenario, plans) -> dict:
    """A planned run's plans: replans, planning time, the first plan, and how far it strayed.

    Args:
        log: the trajectory arrays (``plan_version``, ``poi``).
        sc: the scenario (empty unless its path is planned).
        plans: the run's ``planned_run.PlanRecord`` s, in order (empty: no plan found).

    Returns:
        ``replans``; ``planning_time_first_s`` and ``planning_time_total_s`` (s of
        wall-clock time); ``plan_length_m`` (the first plan's reference-point travel)
        and ``plan_cusps`` (its changes of direction); ``plan_deviation_max_m``
        (the largest distance of the executed reference point, the PoI reversing and
        the tractor's axle forward, from the plan it followed: ``planned_run.deviation``).
        None where there is no plan (or no row).
    """
    if not sc.path.planned:
        return {}
    first = plans[0].plan if plans else None
    worst = None
    version = log.get("plan_version")
    if plans and version is not None and len(version):
        rows = [version == r.version for r in plans]
        worst = max(float(deviation(r.plan, log["poi"][k, :2], log["tractor_pose"][k, :2],
                                    log["path_s"][k]).max(initial=0.0))
                    for r, k in zip(plans, rows, strict=True))
    return {"replans": max(0, len(plans) - 1),
            "planning_time_first_s": first.planning_time if first else None,
            "planning_time_total_s": sum(r.plan.planning_time for r in plans) if plans
            else None,
            "plan_length_m": first.length if first else None,
            "plan_cusps": first.cusps if first else None,
            "plan_deviation_max_m": worst}


def goal_summary(log: dict[str, np.ndarray], sc: Scenario) -> dict:
    """The final pose of ``run.goal_element`` against ``run.goal`` (empty without a goal).

    ``goal_element.element_pose``: the PoI and psi_N, or the tractor's axle and psi_0.

    Returns:
        ``goal_position_error_m`` (m), ``goal_heading_error_rad`` (|wrapped|; None
        without ``run.goal_heading``) and ``goal_reached`` (the run's last instant
        arrived at the path's end, ``maneuver.end_arrivals``, within the
        tolerances: ``judge.goal_met``).
    """
    run = sc.run
    if not run.goal or not len(log["t"]):
        return {}
    _axles, psi = logged_chain({k: log[k][-1:] for k in ("tractor_pose", "trailer_poses")})
    position, heading = goal_element.element_pose(run.goal_element, log["tractor_pose"][-1],
                                                  psi[0], log["poi"][-1])
    pos, head = goal_offset(run, position, float(heading))
    head = None if head is None else abs(head)
    arrived = maneuver.end_arrivals(sc.path_geometry, log["path_s"], sc.controller.path_speed)
    return {"goal_position_error_m": pos, "goal_heading_error_rad": head,
            "goal_reached": bool(arrived[-1] and goal_met(run, pos, head))}


def segment_arrivals(path, s: np.ndarray, tol: float, speed: float) -> list[np.ndarray]:
    """(T,) per segment: whether each instant arrives at that segment's end by driving there.

    Instant k arrives at segment j's end when its progress is within ``tol``
    of that end (past it: at a cusp the progress jumps to the next leg) and
    instant k - 1 was on j's leg short of it: the element that drives j's leg
    drove there. A leg whose new element starts at or past its end (shorter
    than the stretch behind it) never arrives, though its end is passed. A
    segment that ends behind the run's start arrives at the first instant.
    The path's own end is ``maneuver.end_arrivals``, as the judge counts it.

    Args:
        path: a ``maneuver.Maneuver``.
        s: (T,) m, manoeuvre progress (``path_s``).
        tol: m, ``[cusp] switch_distance``.
        speed: V_e, m/s.
    """
    leg, legs = 0, []
    for a, b in zip(path.segments, path.segments[1:] + (None,), strict=True):
        legs.append(leg)
        leg += b is not None and b.direction != a.direction
    out = []
    for j, end in enumerate(path.segment_ends[:-1]):
        near = s >= end - tol
        hit = np.zeros(s.shape, bool)
        hit[:1] = near[:1]  # behind the start (initial.path_s): passed before the run began
        hit[1:] = near[1:] & ~near[:-1] & (s[:-1] >= path.legs[legs[j]].start)
        out.append(hit)
    out.append(maneuver.end_arrivals(path, s, speed))
    return out


def segment_summary(log: dict[str, np.ndarray], sc: Scenario) -> dict:
    """When the run drove to the end of each segment of a manoeuvre (empty otherwise).

    A segment is reached when its leg's element drives to its end
    (``segment_arrivals``); the count runs from the first segment and stops at
    the first one not reached (a run that stopped short, or a leg that lay
    behind the element taking over at its cusp).

    Returns:
        ``segments_reached`` (how many, from the first), ``segment_end_times_s``
        (s, one per segment reached) and ``segment_durations_s`` (s, each
        reached segment's end minus the previous one's, or the start).
    """
    path = sc.path_geometry
    if not hasattr(path, "segment_ends") or not len(log["t"]):
        return {}
    t, s = log["t"], np.asarray(log["path_s"], float)
    times = []
    for hit in segment_arrivals(path, s, sc.controller.cusp.switch_distance,
                                sc.controller.path_speed):
        k = np.nonzero(hit)[0]
        if not len(k) or (times and t[k[0]] < times[-1]):
            break
        times.append(float(t[k[0]]))
    # Each reached segment began where the one before it ended; a run that stopped
    # short of a segment's end (interrupted, failed, too short) counts only those reached.
    starts = [float(t[0]), *times][:len(times)]
    return {"segments_reached": len(times), "segment_end_times_s": times,
            "segment_durations_s": [b - a for a, b in zip(starts, times, strict=True)]}


REJECTION_REASONS = ("border", "marv_body", "size", "shape")  # log codes 1..4


def map_overflow(log: dict[str, np.ndarray], max_tracks: int) -> dict:
    """Detections a full obstacle map dropped: how many, and when it first happened.

    Args:
        log: the trajectory arrays (``map_overflow`` is cumulative).
        max_tracks: the map's slots (``[perception] max_tracks``).

    Returns:
        ``dropped_detections``, ``first_s`` (None if never) and ``max_tracks``.
    """
    count = log["map_overflow"]
    rows = np.flatnonzero(count > 0)
    return {"dropped_detections": int(count[-1]) if len(count) else 0,
            "first_s": float(log["t"][rows[0]]) if len(rows) else None,
            "max_tracks": int(max_tracks)}


def overflow_warning(summary: dict) -> str | None:
    """The line a full map adds to a run's reason, or None if it never was."""
    o = summary.get("perception", {}).get("map_overflow")
    if not o or not o["dropped_detections"]:
        return None
    return (f"warning: the obstacle map was full ({o['max_tracks']} tracks) from "
            f"t = {o['first_s']:.1f} s and dropped {o['dropped_detections']} detections: "
            "obstacles first seen while it was full never reached the controller (raise "
            "perception.max_tracks)")


def perception_summary(log: dict[str, np.ndarray], sc: Scenario) -> dict:
    """What the camera made of each obstacle and decoy (empty without perception).

    A true obstacle counts as confirmed from the first row where a confirmed
    track lies within ``[perception] gate`` of its centre. A confirmed track
    with no true obstacle that near is a false track. A decoy counts the rows
    where a rejected blob lies within its half-diagonal plus the gate of its
    centre (blobs are placed at the obstacles' top height, so a flat decoy's
    land nearer the camera's nadir).

    Args:
        log: the trajectory arrays.
        sc: the run's scenario.

    Returns:
        {"perception": {...}} and the flat keys ``perception_obstacles_confirmed``,
        ``perception_false_tracks`` and ``perception_max_centre_error_m``.
    """
    if "map" not in log:
        return {}
    gate = sc.perception.gate
    maps, conf = log["map"], log["map_confirmed"]
    t, poi = log["t"], log["poi"][:, :2]
    obstacles = []
    final = maps[-1][conf[-1]] if len(maps) else np.zeros((0, 5))
    for o in sc.obstacles:
        near = conf & (np.hypot(maps[..., 0] - o.x, maps[..., 1] - o.y) <= gate)
        rows = np.flatnonzero(near.any(axis=1))
        entry = {"first_confirmed_s": None, "poi_distance_at_confirmation_m": None,
                 "centre_error_m": None, "radius_error_m": None}
        if len(rows):
            k = int(rows[0])
            entry["first_confirmed_s"] = float(t[k])
            entry["poi_distance_at_confirmation_m"] = float(footprints.point_gap(o, *poi[k]))
        if len(final):
            d = np.hypot(final[:, 0] - o.x, final[:, 1] - o.y)
            j = int(np.argmin(d))
            if d[j] <= gate:
                entry["centre_error_m"] = float(d[j])
                entry["radius_error_m"] = None if o.is_box else float(final[j, 2] - o.radius)
        obstacles.append(entry)
    true_xy = np.array([[o.x, o.y] for o in sc.obstacles]).reshape(-1, 2)
    false_tracks = sum(1 for tr in final if not len(true_xy)
                       or np.min(np.hypot(*(true_xy - tr[:2]).T)) > gate)
    rej = log["rejections"]
    decoys = []
    for dcy in sc.decoys:
        reach = 0.5 * math.hypot(*dcy.size) + gate
        hit = (np.hypot(rej[..., 0] - dcy.center[0], rej[..., 1] - dcy.center[1]) <= reach)
        reasons = {name: int(np.sum(hit & (rej[..., 2] == code)))
                   for code, name in enumerate(REJECTION_REASONS, start=1)}
        confirmed = bool(len(final)) and bool(np.any(
            np.hypot(final[:, 0] - dcy.center[0], final[:, 1] - dcy.center[1]) <= reach))
        decoys.append({"rejected_frames": int(hit.any(axis=1).sum()), "rejections": reasons,
                       "confirmed_as_obstacle": confirmed})
    codes = rej[..., 2]
    errors = [e["centre_error_m"] for e in obstacles if e["centre_error_m"] is not None]
    n_conf = sum(e["first_confirmed_s"] is not None for e in obstacles)
    return {
        "perception": {
            "frames": int(log["frame_processed"].sum()),
            "frames_dropped": int(log["frame_dropped"].sum()),
            "detections": int(np.sum(~np.isnan(log["detections"][..., 0]))),
            "rejections": {name: int(np.sum(codes == code))
                           for code, name in enumerate(REJECTION_REASONS, start=1)},
            "obstacles": obstacles,
            "false_tracks": false_tracks,
            "decoys": decoys,
            "map_overflow": map_overflow(log, sc.perception.max_tracks),
        },
        "perception_obstacles_confirmed": n_conf,
        "perception_false_tracks": false_tracks,
        "perception_max_centre_error_m": max(errors) if errors else None,
    }


def run_summary(result: FinishedRun, sc: Scenario, log: dict[str, np.ndarray] | None = None
                ) -> dict[str, Any]:
    """The summary.json content of a finished run (computed, not written).

    Args:
        result: what ``runner.simulate`` returned.
        sc: the scenario that was run.
        log: the trajectory arrays, if already at hand (default ``result.log.arrays()``).

    Returns:
        JSON-serialisable dict: status and reason, the trajectory metrics, the
        contacts where the backend measured them, and the wall time.
    """
    log = result.log.arrays() if log is None else log
    plans = getattr(result, "plans", ())
    sc = as_run(sc, plans)
    trajectory = _trajectory_summary(log, sc)
    wall = result.wall_time
    return {
        "status": result.status.value,
        "reason": result.reason,
        **trajectory,
        "wall_time_s": wall,
        "realtime_factor": trajectory["sim_time_s"] / wall if wall > 0 else None,
        "scenario": sc.run.name,
        "backend": sc.run.backend,
        "controller": sc.controller_spec.kind,
        "ablation": {k: getattr(sc.controller.ablation, k)
                     for k in ("gain_adjustment", "avoidance", "dynamic_compensation")},
        **contact_summary(log, sc.controller.sample_time),
        **perception_summary(log, sc),
        **planning_summary(log, sc, plans),
    }


def scalars(summary: dict[str, Any]) -> dict[str, Any]:
    """The per-run numbers of a summary, one column each (sweeps' rows).

    Per-trailer and per-obstacle lists become ``name_1``, ``name_2``, ...; the
    formation shape errors become ``shape_rms_*``; ``max_abs_gamma_deg`` is the
    worst hitch. Labels, nested entries and wall-clock timing are left out.

    Args:
        summary: from ``run_summary``.

    Returns:
        Metric name -> bool, int, float or None.
    """
    row: dict[str, Any] = {}
    gam = summary["max_abs_gamma_deg"]
    row["max_abs_gamma_deg"] = max(gam)  # a scenario has at least one trailer
    for i, g in enumerate(gam):
        row[f"max_abs_gamma_{i + 1}_deg"] = g
    for k, v in summary["formation_shape_error_rms"].items():
        row[f"shape_rms_{k}"] = v
    for i, d in enumerate(summary["min_poi_obstacle_center_distance_m"]):
        row[f"min_poi_obstacle_{i + 1}_center_distance_m"] = d
    done = {"max_abs_gamma_deg", "formation_shape_error_rms", "min_poi_obstacle_center_distance_m"}
    for k, v in summary.items():
        if k in NON_SCALAR_KEYS or k in TIMING_KEYS or k in done:
            continue
        if isinstance(v, (bool, int, float)) or v is None:
            row[k] = v
        elif isinstance(v, list) and all(isinstance(c, (int, float)) for c in v):
            for i, c in enumerate(v):
                row[f"{k}_{i + 1}"] = c
    return row
