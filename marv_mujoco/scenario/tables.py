"""The scenario's tables: frozen dataclasses of a resolved scenario, and its limits."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from importlib import resources
from typing import Any

import numpy as np

from marv_mujoco.actuation import ActuatorLimits
from marv_mujoco.controllers import chain, maneuver
from marv_mujoco.controllers.params import (
    DEG,
    ControllerParams,
    Obstacle,
)
from marv_mujoco.controllers.paths import CirclePath, LinePath, figure_eight_path, polyline_path
from marv_mujoco.disturbances import FrictionPatch, GroundSpec, WindSpec
from marv_mujoco.goal_element import POI, poi_goal
from marv_mujoco.sensing import SensingSpec
from marv_mujoco.status import RunStatus
from marv_mujoco.terrain import TerrainSpec

from .perception import Decoy, PerceptionSpec
from .planner_table import PlannerSpec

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
PLANNED = "planned"  # the path kind the runner plans (``PathSpec.planned``)
STAND_IN_LENGTH = 1e-3  # m, the shortest stand-in line of a planned path (``Scenario``)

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
        kind: circle, line, figure-eight, polyline, segments (a manoeuvre with
            cusps, ``controllers.maneuver``) or planned (the runner plans a
            manoeuvre from ``[initial] pose`` to ``[run] goal``, ``[planner]``).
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

    @property
    def planned(self) -> bool:
        """The runner plans this path (``kind = "planned"``)."""
        return self.kind == PLANNED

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
        pose: (x, y, heading) of the tractor's axle midpoint, m, m, rad, world
            (``pose_deg``: the heading in degrees); a planned path's start, and
            only its (empty otherwise).
    """

    path_s: float = 0.0
    lateral_offset: float = 0.0
    heading_offset: float = 0.0
    gamma: tuple[float, ...] = ()
    pose: tuple[float, ...] = ()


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
        goal: (x, y), m, world: where the goal's element must end the path (empty:
            no goal).
        goal_heading: rad, world: the goal element's heading at the goal, the last
            trailer's for the PoI and the tractor's psi_0 for the tractor (None: the
            heading is not judged, only the position).
        goal_element: which point the goal is of: "poi" (the PoI and the last
            trailer's heading) or "tractor" (the tractor's axle midpoint, the
            point ``[initial] pose`` places, and its heading); ``goal_element``.
        goal_tolerance: m: the element's final distance from the goal that reaches it.
        goal_heading_tolerance: rad: the final heading error that reaches it.
        tip_angle: rad: a body (tractor or trailer) whose |roll| or |pitch| passes it
            has tipped, and the run stops (TOML ``tip_angle_deg``; 30 deg, a
            conventional limit below the least stable body's static tip-over angle:
            the Pioneer's sideways, atan(half track / centre-of-mass height) =
            atan(0.165 / 0.136) = 50.5 deg; an unloaded trailer's is 61.7 deg).
        wheel_off_time: s: a wheel off the ground for longer than this has tipped
            its body, and the run stops (0.5 s: 7.5 cm of travel at 0.15 m/s, longer
            than a hop off a bump's crest); judged on a [terrain] only (the flat
            floor's hitches have no roll hinge: there only the angles count).
        uav_clearance: m: the least height of the UAV hull's bottom above the terrain
            under its centre; lower is a collision with the ground (0.05 m).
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
    goal_element: str = POI
    goal_tolerance: float = 0.15
    goal_heading_tolerance: float = 0.1
    tip_angle: float = 30.0 * DEG
    wheel_off_time: float = 0.5
    uav_clearance: float = 0.05


@dataclass(frozen=True)
class TrailerLoad:
    """One ``[[trailers]]`` entry: the load a trailer carries (MuJoCo backend's physics).

    Attributes:
        payload_mass: kg, a solid box added to the trailer's body (0: none).
        payload_com: (offset, height), m: the load's centre of mass along the
            trailer from its axle midpoint (forward +), and above the axle midpoint.
    """

    payload_mass: float = 0.0
    payload_com: tuple[float, float] = (0.0, 0.0)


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
        terrain: the ground's shape (``[terrain]``; default the flat floor).
        trailers: each trailer's load, in chain order (``[[trailers]]``; empty: none).
        planner: how a planned path is made (``[planner]``; read by planned paths only).
        planned: the manoeuvre a planner made for a planned path (``with_plan``);
            None before the run plans.
        path_geometry: for a planned path, `planned`, or before it is planned a
            straight backward line from the start's PoI to the goal: a stand-in
            for the checks made at load time (its end, the terrain's grid), never
            driven (the runner plans first, ``planned_run``).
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
    terrain: TerrainSpec = field(default_factory=TerrainSpec)
    trailers: tuple[TrailerLoad, ...] = ()
    planner: PlannerSpec = field(default_factory=PlannerSpec)
    planned: Any = field(default=None, repr=False, compare=False)
    path_geometry: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        # Built once here, and again by dataclasses.replace: it always follows `path`.
        if not self.path.planned:
            geometry = self.path.build()
        else:
            geometry = self.planned if self.planned is not None else self._stand_in()
        object.__setattr__(self, "path_geometry", geometry)

    def with_plan(self, path: maneuver.Maneuver) -> Scenario:
        """The planned scenario driving `path` (a planner's ``Plan.maneuver``)."""
        return replace(self, planned=path)

    def _stand_in(self) -> maneuver.Maneuver:
        """A planned path before it is planned: backward from the start's PoI to the goal.

        The goal's PoI: a tractor goal's is that of the straight chain with the
        tractor there (``goal_element.poi_goal``).
        """
        pose, geom = self.initial.pose, self.controller.geometry
        gamma = self.initial.gamma or (0.0,) * geom.n_trailers
        psi = chain.headings(pose[2], np.asarray(gamma, float))
        poi = chain.poi_of(pose[0], pose[1], psi, geom)
        run = self.run
        heading = run.goal_heading if run.goal_heading is not None else psi[-1]
        end = poi_goal(run.goal_element, *run.goal, heading, geom)
        if math.dist(poi, end) < STAND_IN_LENGTH:  # a line needs two points apart
            end = (poi[0] - STAND_IN_LENGTH * math.cos(psi[-1]),
                   poi[1] - STAND_IN_LENGTH * math.sin(psi[-1]))
        return maneuver.Maneuver((maneuver.line_segment(poi, end, maneuver.BACKWARD),))


