"""A scenario document resolved and checked: the cross-field checks, one function per table."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from marv_mujoco import controller_kinds, log
from marv_mujoco.controllers import formation, interface
from marv_mujoco.controllers.params import (
    DEG,
    ControllerParams,
    Obstacle,
)
from marv_mujoco.disturbances import FrictionPatch, GroundSpec
from marv_mujoco.models import robots
from marv_mujoco.sensing import SensingSpec, with_preset
from marv_mujoco.terrain import Surface

from . import checks, planned, terrain_table
from .coerce import (
    _build,
    _build_array,
    _build_path,
    _check_sign,
    _coerce,
    _err,
    _field_types,
    _is_folder_name,
    _key,
)
from .perception import MAX_RESOLUTION, Decoy, PerceptionSpec
from .planner_table import PlannerSpec
from .rules import (
    _ARRAYS,
    _CONTROL_KEYS,
    _SETUP_TABLES,
    _TABLES,
    _TERRAIN_TABLES,
)
from .start import _initial_chain
from .tables import (
    MAX_LOG_BYTES,
    MAX_NAME_BYTES,
    MAX_PHYSICS_STEPS,
    MAX_STEPS,
    MIN_POSITIVE,
    ControllerSpec,
    InitialSpec,
    PathSpec,
    RunSpec,
    Scenario,
)


def parse(data: dict, source: str = "<memory>") -> Scenario:
    """Validate a scenario document (already parsed TOML) and resolve it.

    Each table is built field by field (``coerce``), then checked as a whole by
    one function per concern, in the order that each needs the ones before.

    Args:
        data: the TOML document as a dict.
        source: file name for error messages.

    Returns:
        The resolved scenario.

    Raises:
        ScenarioError: naming the file, the key, the bad value and what is allowed.
    """
    parts = _build_tables(source, data)
    ctrl = _build_controller(source, data, parts)
    run = parts.get("run", RunSpec())
    periods = _check_run(source, run, ctrl)
    path = parts.get("path", PathSpec())
    _check_path(source, path, ctrl)
    init = parts.get("initial", InitialSpec())
    if init.gamma and len(init.gamma) != ctrl.geometry.n_trailers:
        raise _err(source, "initial.gamma", list(init.gamma),
                   f"needs {ctrl.geometry.n_trailers} entries, one per trailer")
    spec = parts.get("planner", PlannerSpec())
    planned.check_keys(source, path, run, init, spec, data.get("planner"))
    obstacles, patches, decoys = _build_arrays(source, data)
    _check_perception(source, parts.get("perception", PerceptionSpec()), ctrl, decoys)
    _check_log_size(source, run, ctrl, parts.get("perception"), len(obstacles), periods)
    setup = {t: parts[t] for t in _SETUP_TABLES if t in parts}
    try:
        sc = Scenario(run, ctrl, path, init, obstacles, source, data, friction_patches=patches,
                      decoys=decoys, controller_spec=parts.get("controller", ControllerSpec()),
                      planner=spec, **setup)
    except ValueError as exc:  # the path cannot be built
        if path.kind == "segments":
            raise _err(source, "path.segments", len(path.segments), str(exc)) from None
        raise _err(source, "path.waypoints", [list(w) for w in path.waypoints], str(exc)) from None
    sc = _with_terrain(source, data, sc)
    _check_start(source, sc)
    planned.check_ends(sc)
    return sc


def _with_terrain(source: str, data: dict, sc: Scenario) -> Scenario:
    """[terrain] (its grid defaulted from the path) and [[trailers]], when given."""
    if "terrain" not in data and "trailers" not in data:
        return sc  # the flat floor, unloaded: today's scenario, untouched
    terrain = sc.terrain
    if "terrain" in data:
        terrain, given = terrain_table.build_terrain(source, data["terrain"])
        terrain = terrain_table.with_default_grid(terrain, given, sc.path_geometry,
                                                  sc.controller, sc.initial, sc.run.duration)
        terrain_table.check_grid(source, terrain)
    trailers = terrain_table.build_trailers(source, data.get("trailers", []),
                                            sc.controller.geometry.n_trailers)
    return dataclasses.replace(sc, terrain=terrain, trailers=trailers)


def _build_tables(source: str, data: Any) -> dict[str, Any]:
    """Every table but [control] and the arrays, built field by field."""
    if not isinstance(data, dict):
        raise _err(source, "<document>", data, "expected a TOML table")
    for key in data:
        if key not in _TABLES:
            raise _err(source, _key(key), data[key],
                       "unknown table; allowed: " + ", ".join(_TABLES))
    if "path" not in data:
        raise _err(source, "path", None, "a [path] table is required")
    parts: dict[str, Any] = {}
    for table, (cls, _attr) in _TABLES.items():
        if table == "control" or table in _ARRAYS or table in _TERRAIN_TABLES \
                or table not in data:
            continue
        if table == "path":
            parts[table] = _build_path(source, data[table])
            continue
        parts[table] = _build(source, table, cls, data[table], table)
    if "controller" in parts:
        try:
            controller_kinds.load(parts["controller"].kind)
        except interface.ControllerLoadError as exc:
            raise _err(source, "controller.kind", parts["controller"].kind, str(exc)) from None
    if "sensing" in parts:
        given = {k[:-4] if k.endswith("_deg") and k not in _field_types(SensingSpec) else k
                 for k in data["sensing"]}
        parts["sensing"] = with_preset(parts["sensing"], given)
    return parts


def _build_controller(source: str, data: dict, parts: dict[str, Any]) -> ControllerParams:
    """[control] and the controller's tables as ControllerParams, and their cross-checks."""
    control = data.get("control", {})
    if not isinstance(control, dict):
        raise _err(source, "control", control, "expected a table")
    ctrl_kwargs = {}
    for key, value in control.items():
        if key not in _CONTROL_KEYS:
            raise _err(source, f"control.{_key(key)}", value,
                       "unknown key; allowed keys of [control]: " + ", ".join(_CONTROL_KEYS))
        ctrl_kwargs[key] = _coerce(source, f"control.{key}", value, "float")
        _check_sign(source, "control", f"control.{key}", key, ctrl_kwargs[key])
    if ctrl_kwargs.get("path_speed") == 0.0:
        raise _err(source, "control.path_speed", 0.0, "must be non-zero (negative reverses)")
    for table, (_cls, attr) in _TABLES.items():
        if attr and table in parts:
            ctrl_kwargs[attr] = parts[table]
    ctrl = ControllerParams(**ctrl_kwargs)
    geom = ctrl.geometry
    if len(geom.hitch_offsets) != len(geom.trailer_lengths) or not geom.trailer_lengths:
        raise _err(source, "marv.hitch_offsets", list(geom.hitch_offsets),
                   f"needs one entry per trailer, like marv.trailer_lengths "
                   f"({len(geom.trailer_lengths)}), and at least one trailer")
    if ctrl.potential.n % 2:
        raise _err(source, "potential.n", ctrl.potential.n, "must be a positive even integer")
    if ctrl.shape.beta >= 85 * DEG or ctrl.shape.beta <= -85 * DEG:
        raise _err(source, "shape.beta", ctrl.shape.beta / DEG,
                   "must be within +-85 deg: alpha is undefined at +-90 deg")
    return ctrl


def _check_run(source: str, run: RunSpec, ctrl: ControllerParams) -> float:
    """[run] against the control period and the bounds of one run; returns its periods."""
    if not _is_folder_name(run.name):
        raise _err(source, "run.name", run.name,
                   f"must be 1-{MAX_NAME_BYTES} bytes of UTF-8, without control characters or "
                   "any of < > : \" / \\ | ? *, not ending in '.' or ' ', and not '.', '..' or "
                   "a reserved device name (CON, NUL, COM1, ...): it names the output folder "
                   "runs/NAME on every platform")
    if run.goal and len(run.goal) != 2:
        raise _err(source, "run.goal", list(run.goal), "expected [x, y] (m), or no goal")
    if run.dt > 0.01:
        raise _err(source, "run.dt", run.dt, "must be <= 0.01 s (RK4 step)")
    if run.mujoco_timestep > 0.005:
        raise _err(source, "run.mujoco_timestep", run.mujoco_timestep, "must be <= 0.005 s")
    steps = ctrl.sample_time / run.mujoco_timestep
    if abs(steps - round(steps)) > 1e-9:
        raise _err(source, "run.mujoco_timestep", run.mujoco_timestep,
                   f"must divide control.sample_time = {ctrl.sample_time} s into whole steps")
    if run.duration < ctrl.sample_time:
        raise _err(source, "run.duration", run.duration, "must be at least one sample_time")
    periods = run.duration / ctrl.sample_time
    if periods > MAX_STEPS:
        raise _err(source, "run.duration", run.duration,
                   f"at most {MAX_STEPS:,} control periods of {ctrl.sample_time:g} s "
                   "(the log is allocated up front)")
    if abs(periods - round(periods)) > 1e-9 * max(1.0, periods):
        lo, hi = math.floor(periods) * ctrl.sample_time, math.ceil(periods) * ctrl.sample_time
        raise _err(source, "run.duration", run.duration,
                   f"must be a whole number of control periods (control.sample_time = "
                   f"{ctrl.sample_time:g} s), e.g. {lo:g} or {hi:g}")
    step = run.mujoco_timestep if run.backend == "mujoco" else run.dt
    if run.duration / step > MAX_PHYSICS_STEPS:
        key = "run.mujoco_timestep" if run.backend == "mujoco" else "run.dt"
        raise _err(source, "run.duration", run.duration,
                   f"at most {MAX_PHYSICS_STEPS:,} integration steps of {key} = {step:g} s "
                   f"(this is {run.duration / step:.3g})")
    return periods


def _check_path(source: str, path: PathSpec, ctrl: ControllerParams) -> None:
    """The path's kind against the speed's sign, and a polyline's waypoints."""
    if (path.kind == "segments" or path.planned) and ctrl.path_speed < 0:
        raise _err(source, "control.path_speed", ctrl.path_speed,
                   f'must be > 0 with path.kind = "{path.kind}": it is the cruise speed, and '
                   "each segment's direction says which way the MARV drives")
    if path.kind == "polyline" and len(path.waypoints) < 2:
        raise _err(source, "path.waypoints", [list(w) for w in path.waypoints],
                   "a polyline needs at least 2 waypoints")


# The keys each obstacle shape is drawn from; another shape's key must stay at its
# default (a resolved scenario writes every field of every obstacle).
_SHAPE_KEYS = {"cylinder": ("radius",), "box": ("size", "yaw")}


def _check_obstacle_shape(src: str, key: str, o: Obstacle, raw: dict) -> None:
    """A box needs its size, both sides > 0; no shape takes the other's keys."""
    if o.is_box and not all(c >= MIN_POSITIVE for c in o.size):
        raise _err(src, f"{key}.size", raw.get("size"), 'shape = "box" needs size = '
                   f"[length, width], both >= {MIN_POSITIVE:g} m")
    default = Obstacle(0.0, 0.0)
    for shape, names in _SHAPE_KEYS.items():
        if shape == o.shape:
            continue
        for name in names:
            if getattr(o, name) != getattr(default, name):
                value = raw.get(name, raw.get(f"{name}_deg"))
                raise _err(src, f"{key}.{name}", value, f"not a key of a {o.shape}: a "
                           f"{o.shape} takes " + ", ".join(_SHAPE_KEYS[o.shape]))


def _build_arrays(source: str, data: dict) -> tuple[tuple, tuple, tuple]:
    """The arrays of tables: obstacles, friction patches and decoys."""
    obstacles_raw = data.get("obstacles", [])
    if not isinstance(obstacles_raw, list):
        raise _err(source, "obstacles", obstacles_raw, "expected an array of tables [[obstacles]]")
    for i, o in enumerate(obstacles_raw):
        if isinstance(o, dict) and not {"x", "y"} <= o.keys():
            raise _err(source, f"obstacles[{i}]", o, "needs x and y (m)")
    obstacles = tuple(_build(source, "obstacles", Obstacle, o, f"obstacles[{i}]")
                      for i, o in enumerate(obstacles_raw))
    for i, (o, raw) in enumerate(zip(obstacles, obstacles_raw, strict=True)):
        _check_obstacle_shape(source, f"obstacles[{i}]", o, raw)
    patches = _build_array(source, data, "friction_patches", FrictionPatch)
    for i, o in enumerate(data.get("decoys", []) if isinstance(data.get("decoys"), list) else []):
        if isinstance(o, dict) and "center" not in o:
            raise _err(source, f"decoys[{i}]", o, "needs center = [x, y] (m)")
    decoys = _build_array(source, data, "decoys", Decoy)
    return obstacles, patches, decoys


def _check_log_size(source: str, run: RunSpec, ctrl: ControllerParams,
                    perception: PerceptionSpec | None, n_obstacles: int,
                    periods: float) -> None:
    """The log, allocated up front, must fit MAX_LOG_BYTES."""
    geom = ctrl.geometry
    rows = round(periods) + 1
    nq = robots.scene_qpos_size(geom.n_trailers) if run.backend == "mujoco" else None
    widths = log.widths(perception) if perception is not None else (0, 0)
    size = rows * log.row_bytes(geom.n_trailers, n_obstacles, nq, widths)
    if size > MAX_LOG_BYTES:
        raise _err(source, "run.duration", run.duration,
                   f"the log of {rows:,} rows would take {size / 2 ** 30:.1f} GiB with "
                   f"{geom.n_trailers} trailers and {n_obstacles} obstacles; at most "
                   f"{MAX_LOG_BYTES / 2 ** 30:g} GiB (shorten the run or lengthen "
                   "control.sample_time)")


def _check_start(source: str, sc: Scenario) -> None:
    """The resolved scenario's start: on an open path, clear of obstacles, on its backend."""
    ctrl, init, run, obstacles = sc.controller, sc.initial, sc.run, sc.obstacles
    geom, path = ctrl.geometry, sc.path
    length = sc.path_geometry.length
    if not sc.path_geometry.closed and math.isfinite(length):
        toward = length if ctrl.path_speed > 0 else 0.0
        if not 0.0 <= init.path_s <= length or abs(init.path_s - toward) < 1e-6:
            raise _err(source, "initial.path_s", init.path_s,
                       f"must lie on the open path, 0..{length:.6g} m, short of the end the "
                       f"MARV travels to (s = {toward:g} m with control.path_speed = "
                       f"{ctrl.path_speed:g}); start at the other end, "
                       f"{length - toward:.6g} m, to cover the whole path")
    offsets = sc.sensing.obstacle_offsets
    if offsets and len(offsets) != len(obstacles):
        raise _err(source, "sensing.obstacle_offsets", [list(o) for o in offsets],
                   f"needs one [dx, dy] per obstacle ({len(obstacles)})")
    check_backend_support(sc)
    # The start the backends build: on terrain the UAV's formation height is above the ground.
    surface = None if sc.terrain.flat else Surface(sc.terrain)
    start = _initial_chain(sc.path_geometry, init, ctrl, surface)
    problem = checks.hitch_angles(run, ctrl.avoidance) or checks.tip_angle(run) \
        or checks.goal(run, path, sc.path_geometry) \
        or checks.cusp_switch(ctrl.cusp, sc.path_geometry) \
        or checks.boxes_perceivable(obstacles, sc.perception.perceived) \
        or checks.start_clear(obstacles, *start, geom, surface) \
        or terrain_table.start_on_terrain(sc.terrain, start[0], start[1], geom) \
        or terrain_table.path_on_grid(sc.terrain, sc.path_geometry, ctrl, init, run.duration) \
        or checks.uav_start_clear(run, surface, start[2])
    if problem:
        raise _err(source, *problem)


def _check_perception(src: str, p: PerceptionSpec, ctrl: ControllerParams,
                      decoys: tuple[Decoy, ...]) -> None:
    """Ranges of [perception] and [[decoys]] that one field's sign cannot say."""
    _check_decoys(src, decoys)
    sample_time = ctrl.sample_time
    w, h = p.resolution
    if not (1 <= w <= MAX_RESOLUTION and 1 <= h <= MAX_RESOLUTION):
        raise _err(src, "perception.resolution", list(p.resolution),
                   f"width and height must be 1..{MAX_RESOLUTION} px")
    rate = 1.0 / sample_time
    frames = rate / p.rate_hz
    # Only a camera that runs must fit the control rate: a scenario without one
    # is not refused for a rate it never uses.
    if p.enabled and (p.rate_hz > rate * (1 + 1e-9)
                      or abs(frames - round(frames)) > 1e-9 * frames):
        raise _err(src, "perception.rate_hz", p.rate_hz,
                   f"must divide the control rate {rate:g} Hz (1 / control.sample_time) into "
                   f"whole periods, e.g. {rate:g}, {rate / 2:g} or {rate / 5:g}")
    if p.hue_tolerance > math.pi:
        raise _err(src, "perception.hue_tolerance", p.hue_tolerance, "must be <= pi rad (180 deg)")
    for key in ("min_saturation", "min_value"):
        if getattr(p, key) > 1.0:
            raise _err(src, f"perception.{key}", getattr(p, key), "must be within 0..1 (HSV)")
    if p.confirm_ratio > 1.0:
        raise _err(src, "perception.confirm_ratio", p.confirm_ratio,
                   "must be within 0..1 (a share of the frames)")
    if p.drop_rate > 1.0:
        raise _err(src, "perception.drop_rate", p.drop_rate,
                   "must be within 0..1 (a probability per frame; 1 blinds the camera)")
    if p.max_radius <= p.min_radius:
        raise _err(src, "perception.max_radius", p.max_radius,
                   f"must exceed perception.min_radius = {p.min_radius:g} m")
    if p.pixel_noise > 128.0:
        raise _err(src, "perception.pixel_noise", p.pixel_noise, "must be <= 128 (8-bit levels)")
    if p.smoothing > min(w, h):
        raise _err(src, "perception.smoothing", p.smoothing,
                   f"must be at most the image's smaller side ({min(w, h)} px)")
    if 2 * p.border >= min(w, h):
        raise _err(src, "perception.border", p.border,
                   f"must leave pixels inside a {w} x {h} image")
    for key in ("confirm_after", "max_tracks", "max_detections"):
        if getattr(p, key) > 1000:
            raise _err(src, f"perception.{key}", getattr(p, key), "must be <= 1000")
    if p.enabled:
        try:
            bebop = robots.bebop()
        except (KeyError, ValueError) as exc:
            raise _err(src, "perception.enabled", True,
                       f"the UAV model has no usable down camera ({exc})") from None
        _check_obstacle_height(src, p, ctrl, bebop.camera_pos[2])


def _check_obstacle_height(src: str, p: PerceptionSpec, ctrl: ControllerParams,
                           mount_z: float) -> None:
    """The tops the detector looks for must lie below the camera of the formation's UAV."""
    q = formation.desired_formation(0.0, 0.0, 0.0, ctrl.path_speed, ctrl.shape)
    uav_z = float(formation.inverse_transform(q)[5])
    camera_z = uav_z + mount_z
    if not p.obstacle_height < camera_z:
        raise _err(src, "perception.obstacle_height", p.obstacle_height,
                   f"must be below the UAV camera, at {camera_z:.3g} m (the UAV flies at "
                   f"shape.rho sin(shape.beta) = {uav_z:.3g} m, its camera {-mount_z:g} m "
                   "lower): the camera cannot see tops above it")


def _check_decoys(src: str, decoys: tuple[Decoy, ...]) -> None:
    """Each decoy's colour channel lies within 0..1 (a sign check cannot say so)."""
    for i, d in enumerate(decoys):
        if not all(0.0 <= c <= 1.0 for c in d.rgb):
            raise _err(src, f"decoys[{i}].rgb", list(d.rgb),
                       "expected [r, g, b], each within 0..1")



def check_backend_support(sc: Scenario) -> None:
    """Refuse disturbances the scenario's backend cannot simulate.

    Wind, floor friction and friction patches are contact and force physics of
    the MuJoCo scene; the kinematic backend has neither, so setting them there
    is an error rather than a silent no-op.

    Raises:
        ScenarioError: naming the key.
    """
    if sc.run.backend != "kinematic":
        return
    why = "is simulated by the MuJoCo backend only; use run.backend = \"mujoco\" or remove it"
    if sc.wind.active:
        raise _err(sc.source, "wind.velocity", list(sc.wind.velocity), why)
    if sc.ground.friction != GroundSpec().friction:
        raise _err(sc.source, "ground.friction", sc.ground.friction, why)
    if sc.friction_patches:
        raise _err(sc.source, "friction_patches", len(sc.friction_patches), why)


