"""What the planner is asked (a problem) and what it answers (a plan)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from marv_mujoco import goal_element
from marv_mujoco.controllers import chain, maneuver
from marv_mujoco.controllers.params import MarvGeometry, Obstacle


class NoPlanError(RuntimeError):
    """No plan within the budget; the message is the reason, for the run's status."""


@dataclass(frozen=True)
class ChainStart:
    """The chain's pose where a plan begins.

    Attributes:
        x: m, world, the tractor's axle midpoint.
        y: m, world.
        psi: (N+1,) headings, rad, tractor first.
    """

    x: float
    y: float
    psi: tuple[float, ...]

    @classmethod
    def from_pose(cls, pose, gamma) -> ChainStart:
        """The chain from the tractor's axle pose (x, y, heading) and its hitch angles, rad."""
        psi = chain.headings(float(pose[2]), np.asarray(gamma, float))
        return cls(float(pose[0]), float(pose[1]), tuple(float(p) for p in psi))


@dataclass(frozen=True)
class Goal:
    """Where the chain must arrive.

    Attributes:
        x: m, world, the PoI's position: the search's target (for a tractor goal
            the PoI of the straight chain with the tractor at its goal, ``of_element``).
        y: m, world.
        heading: rad, the last trailer's heading (the way the chain faces; a
            tractor goal's heading, which its straight chain shares).
        parked: every hitch straight at arrival (within the spec's goal_gamma).
        element: which point must arrive (``goal_element``): "poi" (the PoI at
            (x, y) and the last trailer's heading) or "tractor" (its axle where the
            straight chain puts it, and its heading psi_0).
    """

    x: float
    y: float
    heading: float
    parked: bool = True
    element: str = goal_element.POI

    @classmethod
    def of_element(cls, element: str, x: float, y: float, heading: float, parked: bool,
                   geometry: MarvGeometry) -> Goal:
        """The goal of `element` at (x, y), m, world, facing `heading`, rad.

        A tractor goal is searched for as the PoI of its straight chain
        (``goal_element.poi_goal``), which a parked arrival reaches exactly;
        ``search`` then judges arrival by the tractor's own pose.
        """
        px, py = goal_element.poi_goal(element, x, y, heading, geometry)
        return cls(px, py, float(heading), parked, element)


@dataclass(frozen=True)
class Limits:
    """What the chain may do while it follows a plan.

    Attributes:
        speed: m/s, |V| of the reference point (the path speed).
        wheel_speed: m/s, the Pioneer's largest wheel speed.
        track: m, the Pioneer's wheel track.
        turn_rate: rad/s, the Pioneer's largest |w_0|.
        gamma: rad, the largest planned |gamma_i|.
    """

    speed: float
    wheel_speed: float
    track: float
    turn_rate: float
    gamma: float


@dataclass(frozen=True)
class Problem:
    """One planning question.

    Attributes:
        start: the chain where the plan begins.
        goal: where it must arrive.
        obstacles: what the plan must clear (cylinders and boxes).
        geometry: the chain's lengths.
        hull: the chain's collision hull (``chain.Hull``).
        limits: speed, turn and hitch-angle limits.
        bounds: m, (x_min, x_max, y_min, y_max) of the map.
    """

    start: ChainStart
    goal: Goal
    obstacles: tuple[Obstacle, ...]
    geometry: MarvGeometry
    hull: chain.Hull
    limits: Limits
    bounds: tuple[float, float, float, float]


@dataclass(frozen=True)
class Plan:
    """A planned manoeuvre and the chain along it.

    Attributes:
        segments: the reference point's path, one ``maneuver.Segment`` per
            primitive run: forward segments are the tractor's axle, backward
            ones the PoI, in travel order.
        s: (K,) progress of each sample along the manoeuvre, m.
        direction: (K,) +1 forward, -1 backward, at each sample.
        axles: (K, N+1, 2) planned axle midpoints, m, world, tractor first.
        psi: (K, N+1) planned headings, rad.
        poi: (K, 2) planned PoI, m, world.
        planning_time: s of wall-clock time the search took.
        expansions: nodes the search expanded.
        maneuver: derived, the path the tracking controllers follow.
    """

    segments: tuple[maneuver.Segment, ...]
    s: np.ndarray
    direction: np.ndarray
    axles: np.ndarray
    psi: np.ndarray
    poi: np.ndarray
    planning_time: float = 0.0
    expansions: int = 0
    maneuver: maneuver.Maneuver = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "maneuver",
                           maneuver.Maneuver(self.segments, free_cusps=True))

    @property
    def length(self) -> float:
        """M of reference-point travel."""
        return self.maneuver.length

    @property
    def cusps(self) -> int:
        """Changes of direction."""
        return len(self.maneuver.legs) - 1

    @property
    def gamma(self) -> np.ndarray:
        """(K, N) the planned hitch-angle profile, rad."""
        return chain.hitch_angles_batch(self.psi)
