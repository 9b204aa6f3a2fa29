"""Scenarios: TOML files resolved into typed, validated parameters.

A scenario file has these tables (all optional but [path]); every key maps to
one field of a dataclass in ``controllers.params`` (the one home of the
paper's values) or to the run set-up below. Angles may be given in degrees by
suffixing the key with ``_deg``. Faults and disturbances have their own
tables, all off when absent: ``[sensing]`` (``marv_mujoco.sensing``),
``[limits]`` (``marv_mujoco.actuation``), ``[wind]``, ``[ground]`` and
``[[friction_patches]]`` (``marv_mujoco.disturbances``, MuJoCo backend only).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
import reprlib
import stat
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from marv_mujoco import controller_kinds, log
from marv_mujoco import scenario_checks as checks
from marv_mujoco.actuation import ActuatorLimits
from marv_mujoco.controllers import chain, formation, interface, maneuver
from marv_mujoco.controllers.params import (
    DEG,
    LQ_CURVATURES,
    Ablation,
    AvoidanceDesign,
    BebopModel,
    ControllerParams,
    CuspDesign,
    FormationGains,
    FormationShape,
    ForwardLaw,
    GainAdjustment,
    LqDesign,
    MarvGeometry,
    Obstacle,
    PioneerCompensatorGains,
    PioneerModel,
    PotentialParams,
    UavGains,
)
from marv_mujoco.controllers.paths import CirclePath, LinePath, figure_eight_path, polyline_path
from marv_mujoco.disturbances import FrictionPatch, GroundSpec, WindSpec
from marv_mujoco.models import robots
from marv_mujoco.perception.spec import MAX_RESOLUTION, SOURCES, Decoy, PerceptionSpec
from marv_mujoco.sensing import PRESETS, SensingSpec, with_preset
from marv_mujoco.status import RunStatus

# The built-in scenarios are the files of the scenarios folder; paper-circle,
# the paper's experiment and the default, first.
BACKENDS = ("mujoco", "kinematic")  # contact physics; the paper's own simulation
BUILTIN = tuple(sorted((f.name[:-5] for f in (resources.files("marv_mujoco") / "scenarios")
                        .iterdir() if f.name.endswith(".toml")),
                       key=lambda name: (name != "paper-circle", name)))
# Largest magnitude of any number in a scenario (m, s, gains): far beyond any
# real set-up, and small enough that products and squares of a few of them
# (potentials, chain positions, compensator terms) cannot overflow.
MAX_MAGNITUDE = 1e6
MIN_POSITIVE = 1e-6  # smallest value of a field that must be > 0, the mirror of MAX_MAGNITUDE
MAX_STEPS = 1_000_000  # control periods of one run
# Integration steps of one run (RK4 steps, or MuJoCo physics steps): about half an
# hour on one core of the development machine.
MAX_PHYSICS_STEPS = 100_000_000
# Bytes of the log, allocated up front; writing the outputs holds about twice that.
MAX_LOG_BYTES = 2 ** 31
# A run name is one path component on every platform: Windows' reserved device
# names and characters, and at most this many bytes of UTF-8.
MAX_NAME_BYTES = 100
_RESERVED_NAMES = frozenset({"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)),
                             *(f"LPT{i}" for i in range(1, 10))})
_RESERVED_CHARS = frozenset('<>:"/\\|?*')
# Ranges of integer fields other than +-MAX_MAGNITUDE: the seed is what numpy's
# generators accept; the LQ schedule's size is odd and bounded (params.LQ_CURVATURES).
_INT_RANGES = {"run.seed": range(2 ** 63), "lq.curvatures": LQ_CURVATURES}


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names file, key, value and what is allowed."""


@dataclass(frozen=True)
class SegmentSpec:
    """One segment of a ``kind = "segments"`` path, ``[[path.segments]]``.

    Attributes:
        kind: line, arc or polyline.
        direction: forward (the tractor leads; reference element its axle) or
            backward (reversing; reference element the PoI).
        start: (x, y), m, line: where it begins.
        end: (x, y), m, line: where it ends.
        center: (x, y), m, arc.
        radius: m, arc.
        start_angle: rad, arc: polar angle of its first point about the centre.
        sweep: rad, arc, signed: positive turns counter-clockwise about the centre.
        waypoints: ((x, y), ...), m, polyline, in travel order.
    """

    kind: str = "line"
    direction: str = "forward"
    start: tuple[float, float] = (0.0, 0.0)
    end: tuple[float, float] = (1.0, 0.0)
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 1.0
    start_angle: float = 0.0
    sweep: float = 0.0
    waypoints: tuple[tuple[float, float], ...] = ()

    def build(self) -> maneuver.Segment:
        """The ``controllers.maneuver.Segment``."""
        if self.kind == "line":
            return maneuver.line_segment(self.start, self.end, self.direction)
        if self.kind == "arc":
            return maneuver.arc_segment(self.center, self.radius, self.start_angle, self.sweep,
                                        self.direction)
        return maneuver.polyline_segment(self.waypoints, self.direction)


@dataclass(frozen=True)
class ControllerSpec:
    """Which controller drives, ``[controller]`` (``controllers.interface``).

    Attributes:
        kind: "paper", "lq", or an import path "package.module:Class" of a class
            that satisfies the controller protocol (docs/control-interface.md).
    """

    kind: str = "paper"


@dataclass(frozen=True)
class PathSpec:
    """The path as written in the scenario.

    Attributes:
        kind: circle, line, figure-eight, polyline or segments (a manoeuvre with
            cusps, ``controllers.maneuver``).
        center: (x, y), m, circle and figure-eight.
        radius: m, circle.
        half_width: m, figure-eight lobe size.
        start: (x, y), m, line.
        heading: rad, line.
        waypoints: ((x, y), ...), m, polyline.
        closed: polyline closed into a loop.
        segments: the segments of a manoeuvre, in order.
    """

    kind: str = "circle"
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 2.0
    half_width: float = 3.0
    start: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    waypoints: tuple[tuple[float, float], ...] = ()
    closed: bool = False
    segments: tuple[SegmentSpec, ...] = ()

    def build(self):
        """The path object of ``controllers.paths``."""
        if self.kind == "circle":
            return CirclePath(self.center[0], self.center[1], self.radius)
        if self.kind == "line":
            return LinePath(self.start[0], self.start[1], self.heading)
        if self.kind == "figure-eight":
            return figure_eight_path(self.center[0], self.center[1], self.half_width)
        if self.kind == "segments":
            return maneuver.Maneuver(tuple(seg.build() for seg in self.segments))
        return polyline_path(self.waypoints, self.closed)


@dataclass(frozen=True)
class InitialSpec:
    """Initial poses.

    The reference element (the PoI reversing, the tractor's axle midpoint
    driving forward) starts on the path at arc length `path_s`, the chain
    aligned with the path so that it travels in the direction of V_e, bent by
    `gamma`; the UAV starts hovering at its formation point.

    Attributes:
        path_s: m, arc length (manoeuvre progress on a segments path) of the
            reference element's start.
        lateral_offset: m, the reference element's start offset to the left of the path.
        heading_offset: rad, added to the chain's heading.
        gamma: (N,) initial hitch angles, rad (empty: straight).
    """

    path_s: float = 0.0
    lateral_offset: float = 0.0
    heading_offset: float = 0.0
    gamma: tuple[float, ...] = ()


@dataclass(frozen=True)
class RunSpec:
    """Run set-up.

    Attributes:
        name: scenario name.
        duration: s of simulated time (110 s: paper-circle's lap of 83.8 s at
            0.15 m/s, its two detours of about 10 s, and a margin).
        seed: seed of every fault's random stream (``marv_mujoco.streams``).
        backend: mujoco (contact physics) or kinematic (the paper's own simulation).
        dt: s, integration step of the kinematic backend (<= 0.01).
        mujoco_timestep: s, MuJoCo's physics step (<= 0.005).
        jackknife_limit: rad, |gamma| beyond which the run stops (95 deg).
        divergence_path_error: m, PoI-to-path distance beyond which the run stops.
        stop_on: which of the failures "collision" and "stalled" end the run where
            they happen (both fail it either way).
        stall_time: s; the run has stalled when the PoI advanced less than
            stall_fraction |V_e| stall_time along the path in the last stall_time s.
        stall_fraction: of the distance V_e would have covered (dimensionless).
        goal: (x, y), m, world: where the PoI must end the path (empty: no goal).
        goal_heading: rad, world: the last trailer's heading at the goal (None: the
            heading is not judged, only the position).
        goal_tolerance: m: the PoI's final distance from the goal that reaches it.
        goal_heading_tolerance: rad: the final heading error that reaches it.
    """

    name: str = "scenario"
    duration: float = 110.0
    seed: int = 0
    backend: str = "mujoco"
    dt: float = 0.01
    mujoco_timestep: float = 0.001
    jackknife_limit: float = 95.0 * DEG
    divergence_path_error: float = 5.0
    stop_on: tuple[str, ...] = (RunStatus.COLLISION.value, RunStatus.STALLED.value)
    stall_time: float = 20.0
    stall_fraction: float = 0.1
    goal: tuple[float, ...] = ()
    goal_heading: float | None = None
    goal_tolerance: float = 0.15
    goal_heading_tolerance: float = 0.1


@dataclass(frozen=True)
class Scenario:
    """A resolved scenario: everything a run needs.

    Attributes:
        run, controller, path, initial: the tables above.
        path_geometry: the path object of ``controllers.paths`` built from
            `path` (closest point, tangent, length).
        obstacles: the true obstacles (what the simulator places).
        sensing: measurement faults and the obstacles' position error.
        limits: actuator limits of the robots.
        wind: wind on the UAV (MuJoCo backend).
        ground: floor friction (MuJoCo backend).
        friction_patches: low- (or high-) friction ground patches (MuJoCo backend).
        perception: the UAV camera's detector and map (``marv_mujoco.perception``).
        decoys: flat coloured patches on the floor that only the camera sees.
        controller_spec: which controller drives (``[controller]``).
    """

    run: RunSpec
    controller: ControllerParams
    path: PathSpec
    initial: InitialSpec
    obstacles: tuple[Obstacle, ...]
    source: str = "<memory>"
    raw: dict = field(default_factory=dict, repr=False, compare=False)
    sensing: SensingSpec = field(default_factory=SensingSpec)
    limits: ActuatorLimits = field(default_factory=ActuatorLimits)
    wind: WindSpec = field(default_factory=WindSpec)
    ground: GroundSpec = field(default_factory=GroundSpec)
    friction_patches: tuple[FrictionPatch, ...] = ()
    perception: PerceptionSpec = field(default_factory=PerceptionSpec)
    decoys: tuple[Decoy, ...] = ()
    controller_spec: ControllerSpec = field(default_factory=ControllerSpec)
    path_geometry: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        # Built once here, and again by dataclasses.replace: it always follows `path`.
        object.__setattr__(self, "path_geometry", self.path.build())


# table name -> (dataclass, attribute of ControllerParams or None)
_TABLES: dict[str, tuple[type, str | None]] = {
    "run": (RunSpec, None),
    "path": (PathSpec, None),
    "initial": (InitialSpec, None),
    "marv": (MarvGeometry, "geometry"),
    "pioneer": (PioneerModel, "pioneer"),
    "bebop": (BebopModel, "bebop"),
    "formation": (FormationGains, "formation"),
    "shape": (FormationShape, "shape"),
    "pioneer_gains": (PioneerCompensatorGains, "pioneer_gains"),
    "gain_adjustment": (GainAdjustment, "gain_adjustment"),
    "potential": (PotentialParams, "potential"),
    "avoidance": (AvoidanceDesign, "avoidance"),
    "uav": (UavGains, "uav"),
    "ablation": (Ablation, "ablation"),
    "forward": (ForwardLaw, "forward"),
    "cusp": (CuspDesign, "cusp"),
    "lq": (LqDesign, "lq"),
    "controller": (ControllerSpec, None),
    "control": (None, None),
    "obstacles": (Obstacle, None),
    "sensing": (SensingSpec, None),
    "limits": (ActuatorLimits, None),
    "wind": (WindSpec, None),
    "ground": (GroundSpec, None),
    "friction_patches": (FrictionPatch, None),
    "perception": (PerceptionSpec, None),
    "decoys": (Decoy, None),
}
# Tables of the run set-up beside the controller's (resolved into Scenario fields).
_SETUP_TABLES = ("sensing", "limits", "wind", "ground", "perception")
_ARRAYS = ("obstacles", "friction_patches", "decoys")
_CONTROL_KEYS = {"path_speed": float, "sample_time": float}

# Fields that must be > 0, by table. Everything else only has to be finite.
_POSITIVE = {
    "run": {"duration", "dt", "mujoco_timestep", "jackknife_limit", "divergence_path_error",
            "stall_time", "goal_tolerance", "goal_heading_tolerance"},
    "path": {"radius", "half_width"},
    "marv": {"hitch_offsets", "trailer_lengths", "poi_offset"},
    "pioneer": set(),
    "bebop": {"K"},
    "formation": {"K1f", "K2f"},
    "shape": {"rho"},
    "pioneer_gains": {"ku", "kw"},
    "gain_adjustment": {"w0_threshold", "psi_rate_threshold", "last_psi_rate_threshold"},
    "potential": {"n", "a_obs", "b_obs", "K_obs", "U_d"},
    "avoidance": {"onset_ratio", "max_speed_ratio", "steady_gamma_limit", "release_ratio",
                  "element_clearance", "hitch_hold", "hitch_band"},
    "uav": {"Kd", "yaw_gain"},
    "forward": {"lookahead", "gain"},
    "cusp": {"acceleration", "switch_distance"},
    "lq": {"q_lateral", "q_heading", "q_gamma", "r_curvature", "curvatures"},
    "segments": {"radius"},
    "control": {"sample_time"},
    "obstacles": {"radius", "height"},
    "limits": {"tractor_wheel_speed", "tractor_track", "tractor_rotation_speed", "uav_command"},
    "wind": {"gust_time_constant"},
    "ground": {"friction"},
    "friction_patches": {"size", "friction"},
    "perception": {"rate_hz", "resolution", "hue_tolerance", "min_radius", "max_radius",
                   "roundness", "obstacle_height", "confirm_after", "gate", "smoothing",
                   "max_tracks", "max_detections"},
    "decoys": {"size"},
}
_NON_NEGATIVE = {"run": {"stall_fraction"},
                 "gain_adjustment": {"lambda_K1f", "lambda_ku", "lambda_kw"},
                 "avoidance": {"min_tangential_speed"},
                 "sensing": {"position_std", "heading_std", "velocity_std", "rate_std",
                             "delay_steps", "drop_rate", "command_drop_rate",
                             "obstacle_position_std"},
                 "limits": {"tractor_acceleration", "tractor_rotation_acceleration"},
                 "wind": {"gust_std"},
                 "perception": {"min_saturation", "min_value", "border", "self_mask_margin",
                                "confirm_ratio",
                                "forget_after", "pixel_noise", "drop_rate"},
                 "decoys": {"rgb"}}
_WHY_BELOW_ONE = {"drop_rate": "a probability per control period",
                  "command_drop_rate": "a probability per control period",
                  "U_d": "the potential of eq. (20) never exceeds 1, so U > U_d could never "
                         "hold and its level set has no radius",
                  "stall_fraction": "of the distance V_e covers; 1 or more stalls every run"}
_BELOW_ONE = {"sensing": {"drop_rate", "command_drop_rate"}, "run": {"stall_fraction"},
              "potential": {"U_d"}}
# Entries of the tuple fields whose length the annotation does not fix.
_LENGTHS = {("formation", "K1f"): 6, ("formation", "K2f"): 6}
_CHOICES = {("path", "kind"): ("circle", "line", "figure-eight", "polyline", "segments"),
            ("segments", "kind"): ("line", "arc", "polyline"),
            ("segments", "direction"): (maneuver.FORWARD, maneuver.BACKWARD),
            ("run", "backend"): BACKENDS,
            ("avoidance", "elements"): ("poi", "all"),
            ("run", "stop_on"): (RunStatus.COLLISION.value, RunStatus.STALLED.value),
            ("sensing", "preset"): tuple(PRESETS),
            ("perception", "obstacles"): SOURCES}


def _show(value: Any) -> str:
    """A short repr for messages: deep or huge junk must not flood (or overflow) them."""
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxdict, r.maxstring, r.maxlong, r.maxother = 3, 8, 6, 60, 40, 60
    return r.repr(value)


def _key(name: Any) -> str:
    """A key as TOML would write it: bare if it can be, else quoted."""
    return name if isinstance(name, str) and re.fullmatch(r"[A-Za-z0-9_-]+", name) \
        else json.dumps(str(name))


def _err(src: str, key: str, value: Any, allowed: str) -> ScenarioError:
    return ScenarioError(f"{src}: {key} = {_show(value)}: {allowed}")


def _field_types(cls) -> dict[str, Any]:
    hints = {f.name: f.type for f in dataclasses.fields(cls) if f.init}
    return hints


def _number(c: Any) -> bool:
    """Whether `c` is a real number, finite and within +-MAX_MAGNITUDE.

    The comparison is exact, so a 400-digit integer is refused instead of
    overflowing float().
    """
    return isinstance(c, (int, float)) and not isinstance(c, bool) and -MAX_MAGNITUDE <= c \
        <= MAX_MAGNITUDE


def _coerce(src: str, key: str, value: Any, type_str: str):
    """Check `value` against the annotation string of a dataclass field."""
    t = type_str.replace(" ", "")
    is_num = _number(value)
    if t == "bool":
        if not isinstance(value, bool):
            raise _err(src, key, value, "expected true or false")
        return value
    if t == "str":
        if not isinstance(value, str):
            raise _err(src, key, value, "expected a string")
        return value
    if t == "int":
        if not (isinstance(value, int) and not isinstance(value, bool)):
            raise _err(src, key, value, "expected an integer")
        allowed = _INT_RANGES.get(key, range(-int(MAX_MAGNITUDE), int(MAX_MAGNITUDE) + 1))
        if value not in allowed:
            kind = "an integer" if allowed.step == 1 else \
                ("an odd" if allowed.start % 2 else "an even") + " integer"
            raise _err(src, key, value, f"must be {kind} in {allowed[0]}..{allowed[-1]}")
        return value
    if t in ("float", "float|None"):
        if not is_num:
            raise _err(src, key, value, f"expected a finite number within +-{MAX_MAGNITUDE:g}")
        return float(value)
    if t == "tuple[int,int]":
        if not isinstance(value, list) or len(value) != 2 or not all(
                isinstance(c, int) and not isinstance(c, bool) for c in value):
            raise _err(src, key, value, "expected exactly 2 integers")
        return tuple(value)
    if t == "tuple[str,...]":
        if not isinstance(value, list) or not all(isinstance(c, str) for c in value):
            raise _err(src, key, value, "expected a list of strings")
        return tuple(value)
    if t.startswith("tuple[tuple[float,float]"):
        if not isinstance(value, list) or not all(
                isinstance(p, list) and len(p) == 2 and all(
                    _number(c) for c in p) for p in value):
            raise _err(src, key, value, "expected a list of [x, y] pairs of finite numbers "
                       f"within +-{MAX_MAGNITUDE:g}")
        return tuple((float(p[0]), float(p[1])) for p in value)
    if t.startswith("tuple["):
        inner = t[len("tuple["):-1].split(",")
        if not isinstance(value, list) or not all(_number(c) for c in value):
            raise _err(src, key, value,
                       f"expected a list of finite numbers within +-{MAX_MAGNITUDE:g}")
        if "..." not in inner and len(value) != len(inner):
            raise _err(src, key, value, f"expected exactly {len(inner)} numbers")
        return tuple(float(c) for c in value)
    raise _err(src, key, value, f"unsupported field type {type_str}")  # pragma: no cover


def _check_sign(src: str, table: str, key: str, name: str, value: Any) -> None:
    vals = value if isinstance(value, tuple) else (value,)
    flat = [c for v in vals for c in (v if isinstance(v, tuple) else (v,))]
    if name in _POSITIVE.get(table, ()) and any(c is not None and c <= 0 for c in flat):
        raise _err(src, key, value, "must be > 0")
    if name in _POSITIVE.get(table, ()) and any(c is not None and c < MIN_POSITIVE for c in flat):
        raise _err(src, key, value, f"must be >= {MIN_POSITIVE:g} (lengths, gains and steps "
                   "are divided by or raised to powers)")
    if name in _NON_NEGATIVE.get(table, ()) and any(c is not None and c < 0 for c in flat):
        raise _err(src, key, value, "must be >= 0")
    if name in _BELOW_ONE.get(table, ()) and any(c is not None and c >= 1 for c in flat):
        raise _err(src, key, value, "must be < 1 (" + _WHY_BELOW_ONE.get(name, "a fraction") + ")")


def _build(src: str, table: str, cls, data: Any, prefix: str):
    if not isinstance(data, dict):
        raise _err(src, prefix, data, "expected a table")
    types = _field_types(cls)
    kwargs = {}
    for key, value in data.items():
        full = f"{prefix}.{_key(key)}"
        name, scale = key, 1.0
        if key not in types and isinstance(key, str) and key.endswith("_deg") \
                and key[:-4] in types:
            name, scale = key[:-4], DEG
        if name not in types:
            raise _err(src, full, value, f"unknown key; allowed keys of [{table}]: "
                       + ", ".join(sorted(types)) + " (numbers also as <key>_deg)")
        if name in kwargs:  # `hue` and `hue_deg`: one key given twice
            raise _err(src, full, value, f"{prefix}.{name} is given twice, as {name} and "
                       f"{name}_deg; give one")
        v = _coerce(src, full, value, str(types[name]))
        if scale != 1.0:
            if isinstance(v, tuple):
                v = tuple(c * scale for c in v)
            elif isinstance(v, float):
                v = v * scale
            else:
                raise _err(src, full, value, "only numbers can be given in degrees")
        want = _LENGTHS.get((table, name))
        if want is not None and len(v) != want:
            raise _err(src, full, value, f"expected exactly {want} numbers")
        choices = _CHOICES.get((table, name))
        if choices and any(c not in choices for c in (v if isinstance(v, tuple) else (v,))):
            raise _err(src, full, value, "allowed: " + ", ".join(choices))
        _check_sign(src, table, full, name, v)
        kwargs[name] = v
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{src}: [{prefix}]: {exc}") from None


def _build_path(src: str, data: Any) -> PathSpec:
    """[path], with its [[path.segments]] built one by one."""
    if not isinstance(data, dict):
        raise _err(src, "path", data, "expected a table")
    raw = data.get("segments")
    spec = _build(src, "path", PathSpec, {k: v for k, v in data.items() if k != "segments"},
                  "path")
    if spec.kind != "segments":
        if raw:  # an empty list is what a resolved scenario of another kind writes
            raise _err(src, "path.segments", raw, 'only with path.kind = "segments"')
        return spec
    if not isinstance(raw, list) or not raw:
        raise _err(src, "path.segments", raw, 'path.kind = "segments" needs an array of '
                   "tables [[path.segments]], at least one")
    segs = []
    for i, d in enumerate(raw):
        key = f"path.segments[{i}]"
        seg = _build(src, "segments", SegmentSpec, d, key)
        if seg.kind == "polyline" and len(seg.waypoints) < 2:
            raise _err(src, f"{key}.waypoints", [list(w) for w in seg.waypoints],
                       "a polyline needs at least 2 waypoints")
        if seg.kind == "line" and math.dist(seg.start, seg.end) < 1e-6:
            raise _err(src, f"{key}.end", list(seg.end), "must differ from start")
        if seg.kind == "arc" and abs(seg.sweep) * seg.radius < 1e-6:
            raise _err(src, f"{key}.sweep", seg.sweep, "must be non-zero")
        segs.append(seg)
    return dataclasses.replace(spec, segments=tuple(segs))


def _is_folder_name(name: str) -> bool:
    """Whether `name` can be one path component on any platform (runs/NAME)."""
    try:
        size = len(name.encode("utf-8"))
    except UnicodeEncodeError:  # a lone surrogate
        return False
    return (0 < size <= MAX_NAME_BYTES and name not in (".", "..")
            and name.split(".")[0].upper() not in _RESERVED_NAMES
            and not name.endswith((".", " "))
            and not any(c in _RESERVED_CHARS or ord(c) < 0x20 or ord(c) == 0x7f for c in name))


def _initial_chain(path, init: InitialSpec, ctrl: ControllerParams):
    """Tractor pose, gammas and UAV start for the scenario's initial conditions."""
    geom = ctrl.geometry
    pt = path.at(init.path_s)
    nx, ny = -math.sin(pt.phi), math.cos(pt.phi)
    ref = np.array([pt.x + init.lateral_offset * nx, pt.y + init.lateral_offset * ny])
    # The chain faces increasing s: V_e < 0 reverses it along the path, V_e > 0
    # drives it forward. The reference element starts on the path: the PoI
    # reversing, the tractor's axle forward.
    heading = math.remainder(pt.phi + init.heading_offset, 2 * math.pi)
    gamma = np.asarray(init.gamma if init.gamma else (0.0,) * geom.n_trailers, float)
    travel = maneuver.direction(path, init.path_s, ctrl.path_speed)
    if travel > 0:
        psi = chain.headings(heading, gamma)
        p, yaw = ref, float(psi[0])
    else:
        p, psi = chain.place_by_poi(ref, heading, gamma, geom)
        yaw = heading
    q = formation.desired_formation(ref[0], ref[1], pt.phi, travel, ctrl.shape)
    uav_pos = formation.inverse_transform(q)[3:]  # the UAV on its formation point
    return np.array([p[0], p[1], psi[0]]), gamma, uav_pos, yaw


def initial_conditions(sc: Scenario):
    """(tractor_pose (3,), gamma (N,), uav_pos (3,), uav_yaw) of a scenario."""
    return _initial_chain(sc.path_geometry, sc.initial, sc.controller)


def parse(data: dict, source: str = "<memory>") -> Scenario:
    """Validate a scenario document (already parsed TOML) and resolve it.

    Args:
        data: the TOML document as a dict.
        source: file name for error messages.

    Returns:
        The resolved scenario.

    Raises:
        ScenarioError: naming the file, the key, the bad value and what is allowed.
    """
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
        if table == "control" or table in _ARRAYS or table not in data:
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
    run = parts.get("run", RunSpec())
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
    path = parts.get("path", PathSpec())
    if path.kind == "segments" and ctrl.path_speed < 0:
        raise _err(source, "control.path_speed", ctrl.path_speed,
                   'must be > 0 with path.kind = "segments": it is the cruise speed, and each '
                   "segment's direction says which way the MARV drives")
    if path.kind == "polyline" and len(path.waypoints) < 2:
        raise _err(source, "path.waypoints", [list(w) for w in path.waypoints],
                   "a polyline needs at least 2 waypoints")
    init = parts.get("initial", InitialSpec())
    if init.gamma and len(init.gamma) != geom.n_trailers:
        raise _err(source, "initial.gamma", list(init.gamma),
                   f"needs {geom.n_trailers} entries, one per trailer")
    obstacles_raw = data.get("obstacles", [])
    if not isinstance(obstacles_raw, list):
        raise _err(source, "obstacles", obstacles_raw, "expected an array of tables [[obstacles]]")
    for i, o in enumerate(obstacles_raw):
        if isinstance(o, dict) and not {"x", "y"} <= o.keys():
            raise _err(source, f"obstacles[{i}]", o, "needs x and y (m)")
    obstacles = tuple(_build(source, "obstacles", Obstacle, o, f"obstacles[{i}]")
                      for i, o in enumerate(obstacles_raw))
    patches = _build_array(source, data, "friction_patches", FrictionPatch)
    for i, o in enumerate(data.get("decoys", []) if isinstance(data.get("decoys"), list) else []):
        if isinstance(o, dict) and "center" not in o:
            raise _err(source, f"decoys[{i}]", o, "needs center = [x, y] (m)")
    decoys = _build_array(source, data, "decoys", Decoy)
    _check_perception(source, parts.get("perception", PerceptionSpec()), ctrl, decoys)
    rows = round(periods) + 1
    nq = robots.scene_qpos_size(geom.n_trailers) if run.backend == "mujoco" else None
    widths = log.widths(parts["perception"]) if "perception" in parts else (0, 0)
    size = rows * log.row_bytes(geom.n_trailers, len(obstacles), nq, widths)
    if size > MAX_LOG_BYTES:
        raise _err(source, "run.duration", run.duration,
                   f"the log of {rows:,} rows would take {size / 2 ** 30:.1f} GiB with "
                   f"{geom.n_trailers} trailers and {len(obstacles)} obstacles; at most "
                   f"{MAX_LOG_BYTES / 2 ** 30:g} GiB (shorten the run or lengthen "
                   "control.sample_time)")
    setup = {t: parts[t] for t in _SETUP_TABLES if t in parts}
    try:
        sc = Scenario(run, ctrl, path, init, obstacles, source, data, friction_patches=patches,
                      decoys=decoys, controller_spec=parts.get("controller", ControllerSpec()),
                      **setup)
    except ValueError as exc:  # the path cannot be built
        if path.kind == "segments":
            raise _err(source, "path.segments", len(path.segments), str(exc)) from None
        raise _err(source, "path.waypoints", [list(w) for w in path.waypoints], str(exc)) from None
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
    problem = checks.hitch_angles(run, ctrl.avoidance) or checks.goal(run, path, sc.path_geometry) \
        or checks.start_clear(obstacles, *_initial_chain(sc.path_geometry, init, ctrl), geom)
    if problem:
        raise _err(source, *problem)
    return sc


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
    if p.rate_hz > rate * (1 + 1e-9) or abs(frames - round(frames)) > 1e-9 * frames:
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


def _build_array(src: str, data: dict, name: str, cls) -> tuple:
    raw = data.get(name, [])
    if not isinstance(raw, list):
        raise _err(src, name, raw, f"expected an array of tables [[{name}]]")
    return tuple(_build(src, name, cls, o, f"{name}[{i}]") for i, o in enumerate(raw))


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


def scenario_path(name_or_path: str) -> Path:
    """Resolve a built-in scenario name or a file path."""
    if name_or_path in BUILTIN:
        return Path(str(resources.files("marv_mujoco") / "scenarios" / f"{name_or_path}.toml"))
    return Path(name_or_path)


MAX_FILE_BYTES = 16 * 2 ** 20  # a scenario or sweep file larger than this is not one


def read_toml(path: Path, what: str, error: type[ScenarioError] = ScenarioError) -> dict:
    """Read a TOML file of ours (a scenario, a sweep), with one clear error for each failure.

    Args:
        path: the file.
        what: what it should be, for messages ("scenario", "sweep").
        error: the ScenarioError subclass to raise.

    Returns:
        The parsed document.

    Raises:
        ScenarioError (or `error`): missing, not a regular file (a folder, a FIFO, a
            device), unreadable, too large, not UTF-8, not TOML, or nested too deeply.
    """
    try:
        st = path.stat()
    except FileNotFoundError:
        raise error(f"{path}: no such {what} file") from None
    except OSError as exc:
        raise error(f"{path}: cannot read the {what} file: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{path}: is a folder, not a {what} file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{path}: is not a regular file (a FIFO, a device or a socket), "
                    f"not a {what} file")
    if st.st_size > MAX_FILE_BYTES:
        raise error(f"{path}: {st.st_size:,} bytes is too large for a {what} file "
                    f"(at most {MAX_FILE_BYTES:,})")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"{path}: cannot read the {what} file: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        return tomllib.loads(text.removeprefix("\ufeff"))  # a byte-order mark is not TOML's
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per nesting level
        raise error(f"{path}: not valid TOML: arrays or inline tables nested too "
                    "deeply") from None


def load(name_or_path: str = "paper-circle") -> Scenario:
    """Load a built-in scenario by name, or a TOML file by path.

    Args:
        name_or_path: a name of BUILTIN or a path.

    Returns:
        The resolved scenario.

    Raises:
        ScenarioError: unreadable file, bad TOML or invalid content.
    """
    p = scenario_path(name_or_path)
    if not p.exists() and not p.is_symlink() and name_or_path not in BUILTIN:
        raise ScenarioError(f"{name_or_path}: no such scenario file; built-in scenarios: "
                            + ", ".join(BUILTIN))
    return parse(read_toml(p, "scenario"), str(p))


ARRAY_KEY = re.compile(r"^(obstacles|friction_patches)\[(\d+)\]\.(\w+)$")


def set_key(doc: dict, key: str, value: Any) -> None:
    """Set one dotted key in a scenario document (parsed TOML), in place.

    ``table.key`` or ``obstacles[i].key`` / ``friction_patches[i].key``. A key
    may be written in rad or in degrees (``_deg``); only the form being set is
    kept, so the document never holds both.

    Args:
        doc: the document.
        key: the dotted key.
        value: its new value (a tuple becomes a TOML array).

    Raises:
        ScenarioError: the key is not ``table.key`` or names an array entry the
            document does not have.
    """
    m = ARRAY_KEY.match(key)
    if m:
        entries = doc.get(m.group(1), [])
        i = int(m.group(2))
        if not isinstance(entries, list) or i >= len(entries):
            raise ScenarioError(f"{key}: the scenario has {len(entries)} {m.group(1)}")
        table, name = entries[i], m.group(3)
    else:
        tname, sep, name = key.partition(".")
        if not sep or not tname or not name or "." in name:
            raise ScenarioError(f"{key}: expected table.key")
        table = doc.setdefault(tname, {})
    table.pop(name[:-4] if name.endswith("_deg") else f"{name}_deg", None)
    table[name] = list(value) if isinstance(value, tuple) else value


def with_settings(sc: Scenario, settings: dict[str, Any], origin: str) -> Scenario:
    """The scenario with dotted keys set, validated exactly as its file would be.

    Args:
        sc: a scenario loaded from a document (``sc.raw``).
        settings: dotted key -> value, e.g. ``{"run.duration": 5.0}``.
        origin: what set them, for messages (e.g. ``--duration``).

    Returns:
        The re-resolved scenario.

    Raises:
        ScenarioError: naming the origin, the key, the value and what is allowed.
    """
    if parse(copy.deepcopy(sc.raw), sc.source) != sc:
        # Changed by dataclasses.replace: its document no longer says what it is,
        # and setting keys on that document would silently undo the change.
        raise ValueError(f"{sc.source}: the scenario differs from its document (changed "
                         "outside with_settings/with_run); set keys with those instead")
    doc = copy.deepcopy(sc.raw)
    for key, value in settings.items():
        set_key(doc, key, value)
    return parse(doc, f"{sc.source} with {origin}")


def with_run(sc: Scenario, origin: str, **fields: Any) -> Scenario:
    """The scenario with fields of its [run] table changed, validated as its file would be.

    The one way to switch a scenario's backend, duration or seed: a changed
    field is checked with every rule that depends on it (``dataclasses.replace``
    on ``sc.run`` would skip them).

    Args:
        sc: a scenario loaded from a document (``sc.raw``).
        origin: what changed them, for messages (e.g. ``--backend``).
        **fields: RunSpec field -> value, in the file's units (angles in rad).

    Returns:
        The re-resolved scenario.

    Raises:
        ScenarioError: naming the origin, the key, the value and what is allowed.
    """
    return with_settings(sc, {f"run.{name}": value for name, value in fields.items()}, origin)


def with_seed(sc: Scenario, seed: int) -> Scenario:
    """The scenario with another seed, for one episode of many (no re-resolution).

    The seed enters no rule but its own range, so it is checked alone, and the
    document is updated with it: the scenario still says what it is.

    Raises:
        ScenarioError: the seed is not an integer in 0..2**63 - 1.
    """
    seed = _coerce(sc.source, "run.seed", seed, "int")
    raw = copy.deepcopy(sc.raw)
    set_key(raw, "run.seed", seed)
    return dataclasses.replace(sc, run=dataclasses.replace(sc.run, seed=seed), raw=raw)


def dumps(sc: Scenario) -> str:
    """The resolved scenario as TOML text, loadable again (angles in rad)."""
    def drop_none(v):
        if isinstance(v, dict):
            return {k: drop_none(c) for k, c in v.items() if c is not None}
        if isinstance(v, list):
            return [drop_none(c) for c in v]
        return v
    return (f"# Resolved scenario (from {sc.source!r}); angles in rad.\n"
            + tomli_w.dumps(drop_none(to_dict(sc))))


def to_dict(sc: Scenario) -> dict:
    """The resolved scenario as plain data (for the run's copy of it)."""
    def conv(v):
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v) if f.init}
        if isinstance(v, tuple):
            return [conv(c) for c in v]
        return v
    return {"run": conv(sc.run), "control": {"path_speed": sc.controller.path_speed,
                                             "sample_time": sc.controller.sample_time},
            **{t: conv(getattr(sc.controller, a)) for t, (_c, a) in _TABLES.items() if a},
            "path": conv(sc.path), "initial": conv(sc.initial),
            **{t: conv(getattr(sc, t)) for t in _SETUP_TABLES},
            "obstacles": [conv(o) for o in sc.obstacles],
            "friction_patches": [conv(p) for p in sc.friction_patches],
            "decoys": [conv(d) for d in sc.decoys], "controller": conv(sc.controller_spec)}



def key_type(table: str, key: str) -> str:
    """The annotation of one scenario key, for tools that set keys by name (sweeps).

    Args:
        table: a table of the scenario file (``obstacles`` for an obstacle's keys).
        key: a key of that table (``_deg`` suffixes allowed for numbers).

    Returns:
        The field's type as written in its dataclass, e.g. ``float`` or ``tuple[float, ...]``.

    Raises:
        KeyError: no such table or key; the message lists what is allowed.
    """
    if table not in _TABLES:
        raise KeyError(f"unknown table {table!r}; allowed: " + ", ".join(_TABLES))
    if table == "control":
        types = {k: "float" for k in _CONTROL_KEYS}
    else:
        types = {k: str(v) for k, v in _field_types(_TABLES[table][0]).items()}
    if key not in types and key.endswith("_deg") and key[:-4] in types:
        key = key[:-4]
    if key not in types:
        raise KeyError(f"unknown key {key!r} of [{table}]; allowed: " + ", ".join(sorted(types)))
    return types[key]


def coerce_value(source: str, key: str, value: Any, type_str: str) -> Any:
    """Check one value against a key's type (see ``key_type``), as the loader would.

    Args:
        source: file name for the message.
        key: the key as the user wrote it.
        value: the value to check.
        type_str: from ``key_type``.

    Returns:
        The value as the loader would store it.

    Raises:
        ScenarioError: naming ``source``, ``key`` and what is allowed.
    """
    return _coerce(source, key, value, type_str)


def key_choices(table: str, key: str) -> tuple[str, ...] | None:
    """The allowed values of a string key (e.g. run.backend), or None if any value goes."""
    return _CHOICES.get((table, key))
