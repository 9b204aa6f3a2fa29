"""Manoeuvres: paths made of segments, each driven forward or backward, with cusps between.

A manoeuvre is a sequence of segments (line, arc, polyline). Consecutive
segments of one direction form a *leg*, followed as one polyline; between
legs lies a cusp, where the speed ramps to zero and the law switches. Each
leg has a reference element: the tractor's axle forward, the PoI backward.

A leg's polyline runs in the direction the chain faces: the travel direction
forward, against it backward. So each leg is an ordinary path of
``controllers.paths``, followed forward at V > 0 or reversed at V < 0.

Progress along the manoeuvre is one arc length from 0 to ``length``: the
legs' lengths laid end to end, each counted in its travel direction. The
runner and the judge see the manoeuvre as an open path of that length.

The speed profile (``params.CuspDesign``, ``speed_limit``) ramps at a from the
creep speed v_c = a T_s / 2 at a leg's start, up to |V_e|, and down to v_c
where the leg ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from . import chain, paths

FORWARD, BACKWARD = "forward", "backward"
JOIN_TOLERANCE = 1e-3  # m: a segment must start where the one before it ends
# m between samples: the polyline's closest-point search looks at segments whose
# midpoints lie near the last one, so no sample spacing may approach its window.
ARC_STEP = 0.01


@dataclass(frozen=True)
class Segment:
    """One piece of a manoeuvre, as written in the scenario.

    Attributes:
        points: (M, 2) samples in travel order, m, world.
        direction: "forward" or "backward".
        kind: "line", "arc" or "polyline" (for reports).
    """

    points: np.ndarray
    direction: str
    kind: str = "polyline"

    @property
    def length(self) -> float:
        """M."""
        return float(np.sum(np.hypot(*np.diff(self.points, axis=0).T)))


def _densify(points) -> np.ndarray:
    """The polyline through `points` with samples at most ARC_STEP apart."""
    pts = np.asarray(points, float)
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, int(math.ceil(math.dist(a, b) / ARC_STEP)))
        out.append(a + np.outer(np.arange(1, n + 1) / n, b - a))
    return np.vstack(out)


def line_segment(start, end, direction: str) -> Segment:
    """A straight segment from `start` to `end` (m, world)."""
    return Segment(_densify([start, end]), direction, "line")


def arc_segment(center, radius: float, start_angle: float, sweep: float,
                direction: str) -> Segment:
    """An arc of a circle.

    Args:
        center: (x, y), m.
        radius: m.
        start_angle: rad, the polar angle of the first point about the centre.
        sweep: rad, signed: positive turns counter-clockwise about the centre.
        direction: "forward" or "backward".
    """
    n = max(2, int(math.ceil(abs(sweep) * radius / ARC_STEP)) + 1)
    a = start_angle + np.linspace(0.0, sweep, n)
    pts = np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])
    return Segment(pts, direction, "arc")


def polyline_segment(waypoints, direction: str) -> Segment:
    """A polyline through `waypoints` (m, world), in travel order."""
    return Segment(_densify(waypoints), direction, "polyline")


@dataclass(frozen=True)
class Leg:
    """Consecutive segments of one direction, followed as one path.

    Attributes:
        path: the polyline, oriented the way the chain faces.
        sign: +1 forward, -1 backward.
        start: m of manoeuvre progress where the leg begins.
        length: m.
    """

    path: object
    sign: int
    start: float
    length: float

    def progress(self, s: float) -> float:
        """Distance travelled along the leg at the leg path's arc length s, m."""
        return s if self.sign > 0 else self.length - s

    def local(self, progress: float) -> float:
        """The leg path's arc length at a distance travelled, m."""
        return progress if self.sign > 0 else self.length - progress


@dataclass(frozen=True)
class Maneuver:
    """A path of segments with cusps, seen by the runner as one open path.

    Attributes:
        segments: the segments in order.
        free_cusps: a leg may begin away from where the one before it ends. A
            planned manoeuvre's legs are each followed by their own reference
            point (the tractor's axle forward, the PoI backward), so its legs
            join where the chain is, not where one point is; a typed one joins.
        legs: derived, the same-direction runs.
        segment_ends: derived, (S,) manoeuvre progress at each segment's end, m.
    """

    segments: tuple[Segment, ...]
    free_cusps: bool = False
    legs: tuple[Leg, ...] = field(init=False)
    segment_ends: np.ndarray = field(init=False, repr=False)
    closed = False

    def __post_init__(self):
        if not self.segments:
            raise ValueError("a manoeuvre needs at least one segment")
        for i, (a, b) in enumerate(zip(self.segments[:-1], self.segments[1:], strict=True)):
            gap = float(np.hypot(*(b.points[0] - a.points[-1])))
            if self.free_cusps and a.direction != b.direction:
                continue
            if gap > JOIN_TOLERANCE:
                raise ValueError(f"segment {i + 1} starts {gap:.3f} m from the end of segment "
                                 f"{i} (at most {JOIN_TOLERANCE:g} m)")
        legs, start, ends = [], 0.0, []
        i = 0
        while i < len(self.segments):
            j = i
            while j + 1 < len(self.segments) and \
                    self.segments[j + 1].direction == self.segments[i].direction:
                j += 1
            pts = [self.segments[i].points]
            for seg in self.segments[i + 1:j + 1]:
                pts.append(seg.points[1:])
            xy = np.vstack(pts)
            keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-9])
            xy = xy[keep]
            sign = 1 if self.segments[i].direction == FORWARD else -1
            path = paths.polyline_path(xy if sign > 0 else xy[::-1])
            length = path.length
            acc = start
            for seg in self.segments[i:j + 1]:
                acc += seg.length
                ends.append(min(acc, start + length))
            legs.append(Leg(path, sign, start, length))
            start += length
            i = j + 1
        ends[-1] = start
        object.__setattr__(self, "legs", tuple(legs))
        object.__setattr__(self, "segment_ends", np.array(ends))

    @property
    def length(self) -> float:
        """Total progress of the manoeuvre, m."""
        return self.legs[-1].start + self.legs[-1].length

    def leg_at(self, s: float) -> int:
        """Index of the leg that progress s lies on (a cusp belongs to the leg after it)."""
        for i in range(len(self.legs) - 1, -1, -1):
            if s >= self.legs[i].start:
                return i
        return 0

    def direction_at(self, s: float) -> int:
        """+1 where the MARV drives forward at progress s, -1 where it reverses."""
        return self.legs[self.leg_at(s)].sign

    def at(self, s: float) -> paths.PathPoint:
        """The point at progress s; phi is the way the chain faces there.

        The returned arc length is the progress s (clamped to 0..length).
        """
        s = min(max(s, 0.0), self.length)
        leg = self.legs[self.leg_at(s)]
        p = leg.path.at(leg.local(s - leg.start))
        return paths.PathPoint(s, p.x, p.y, p.phi, p.kappa)

    def closest(self, x: float, y: float, hint: float | None = None) -> paths.PathPoint:
        """Closest point of the leg the hint lies on (the first leg without a hint)."""
        leg = self.legs[self.leg_at(0.0 if hint is None else hint)]
        local_hint = None if hint is None else leg.local(hint - leg.start)
        p = leg.path.closest(x, y, local_hint)
        return paths.PathPoint(leg.start + leg.progress(p.s), p.x, p.y, p.phi, p.kappa)

    def polyline(self) -> np.ndarray:
        """(M, 2) every segment's samples in travel order, for drawing."""
        return np.vstack([self.segments[0].points] + [s.points[1:] for s in self.segments[1:]])

    def segment_index(self, progress: np.ndarray) -> np.ndarray:
        """The segment each progress value lies on (progress past the end: the last)."""
        idx = np.searchsorted(self.segment_ends, np.asarray(progress), side="right")
        return np.minimum(idx, len(self.segments) - 1)


def speed_limit(speed: float, last: float, remaining: float, design,
                sample_time: float, final: bool = False) -> float:
    """|v| for this period on a leg: the cusp ramps of ``params.CuspDesign``.

    The speed changes by at most a T_s per period, and brakes so that it is
    down to the creep speed v_c = a T_s / 2 when the leg's reference element
    reaches the switch distance d_s (the path's end itself on the last leg):
    with d the distance left, and looking one period ahead,
    |v| <= sqrt(v_c^2 + 2 a (d - d_s - |v_last| T_s)).

    Args:
        speed: |V_e|, m/s, the cruise speed.
        last: |v| of the last period on this leg, m/s (0 at its start: the leg
            then starts at v_c, and the step from -v_c to +v_c is a T_s).
        remaining: m left to the leg's end.
        design: a ``params.CuspDesign``.
        sample_time: T_s, s.
        final: the last leg, which ends at the path's end rather than at a cusp.

    Returns:
        m/s, >= v_c.
    """
    a = design.acceleration
    step = a * sample_time
    creep = 0.5 * step
    margin = 0.0 if final else design.switch_distance
    room = max(remaining - margin - last * sample_time, 0.0)
    target = min(speed, math.sqrt(creep * creep + 2.0 * a * room))
    if last <= 0.0:
        return min(target, creep)
    return max(creep, min(max(target, last - step), last + step))


@dataclass(frozen=True)
class ManeuverMemory:
    """What a controller driving a manoeuvre carries between periods.

    Attributes:
        leg: index of the leg being driven.
        speed: |v| of the last period, m/s (0 before the leg's first).
        inner: the memory of the law driving the leg (``common.ControllerMemory``).
        u0: the tractor's kinematic speed reference u_0ref of the last period, m/s.
    """

    leg: int
    speed: float
    inner: object
    u0: float = 0.0


def start_memory(man: Maneuver, progress: float | None, inner) -> ManeuverMemory:
    """The first period's memory.

    Args:
        man: the manoeuvre.
        progress: m, where the run starts (None: 0).
        inner: the leg law's first memory (a ``common.ControllerMemory``); its
            search hint is replaced by the leg's.
    """
    s = 0.0 if progress is None else progress
    i = man.leg_at(s)
    leg = man.legs[i]
    return ManeuverMemory(i, 0.0, replace(inner, path_s=leg.local(s - leg.start)))


def first_memory(config, first):
    """The first memory of a controller made of a reversing law and a forward one.

    Args:
        config: the ``common.ControllerConfig``.
        first: the laws' first memory (a ``common.ControllerMemory``).

    Returns:
        `first` on a plain path; on a manoeuvre, a :class:`ManeuverMemory` around it.
    """
    if isinstance(config.path, Maneuver):
        return start_memory(config.path, config.start_s, first)
    return first


def step(state, memory, config, backward_law, forward_law):
    """One period of a controller made of a reversing law and a forward one.

    On a manoeuvre the leg decides which law drives (``drive``); on any other
    path the sign of V_e does.

    Args:
        state: the measured ``SystemState``.
        memory: the last period's (from ``first_memory`` at the start).
        config: the ``common.ControllerConfig``.
        backward_law: ``law(state, memory, cfg, path=, speed=)`` reversing.
        forward_law: the same forward.
    """
    if isinstance(config.path, Maneuver):
        return drive(state, memory, config, backward_law, forward_law)
    if config.params.path_speed > 0:
        return forward_law(state, memory, config)
    return backward_law(state, memory, config)


def drive(state, memory: ManeuverMemory, cfg, backward_law, forward_law):
    """One period on a manoeuvre: pick the leg, its speed and its law.

    Args:
        state: the measured ``SystemState``.
        memory: the last period's.
        cfg: the ``common.ControllerConfig`` whose path is a :class:`Maneuver`.
        backward_law: ``law(state, memory, cfg, path=, speed=)`` for legs driven
            in reverse (the reference element is the PoI).
        forward_law: the same for legs driven forward (the tractor's axle).

    Returns:
        The law's output with ``path_s`` the manoeuvre progress and
        ``memory`` a :class:`ManeuverMemory`.
    """
    man, P = cfg.path, cfg.params
    i, inner, last = memory.leg, memory.inner, memory.speed
    m = state.marv
    leg = man.legs[i]
    ref = reference_point(m, leg.sign, P.geometry)
    remaining = leg.length - leg.progress(leg.path.closest(*ref, inner.path_s).s)
    if remaining <= P.cusp.switch_distance and i + 1 < len(man.legs):
        i, last = i + 1, 0.0
        leg = man.legs[i]
        # The reference element changes at a cusp, and the new one lies anywhere
        # along the new leg (the PoI ~ the chain's length in): search it all.
        inner = replace(inner, path_s=None, side=0, dominant=-1)
        ref = reference_point(m, leg.sign, P.geometry)
        remaining = leg.length - leg.progress(leg.path.closest(*ref, None).s)
    cruise = abs(P.path_speed)
    v = speed_limit(cruise, last, remaining, P.cusp, P.sample_time, i + 1 == len(man.legs))
    law = forward_law if leg.sign > 0 else backward_law
    out = law(state, inner, cfg, path=leg.path, speed=leg.sign * v)
    if v < cruise:  # ramping: the tractor's speed reference obeys the ramp too
        out, v = _ramp_tractor(out, v, memory.u0, P.cusp.acceleration * P.sample_time,
                               leg.sign, cruise,
                               lambda speed: law(state, inner, cfg, path=leg.path,
                                                 speed=leg.sign * speed))
    return replace(out, path_s=leg.start + leg.progress(out.path_s),
                   memory=ManeuverMemory(i, v, out.memory,
                                         float(out.tractor_kinematic_ref[0])))


def _ramp_tractor(out, v: float, u0_last: float, step: float, sign: int, cruise: float, run):
    """The law's output at the |v| nearest the profile's whose u_0ref moves at most `step`.

    The path speed ramps at a, but the chain's geometry scales it on the way to
    the tractor (u_0 = u_N cos gamma + ..., eq. (5)), so near a cusp the
    tractor's speed reference could step by more than a T_s. The laws'
    sign * u_0ref grows with |v| from 0, so a bisection on |v| finds the speed
    whose u_0ref is the nearest the ramp allows.

    Args:
        out: the law's output at |v| = v.
        v: the profile's |v|, m/s.
        u0_last: the last period's u_0ref, m/s.
        step: a T_s, m/s.
        sign: +1 forward, -1 backward.
        cruise: |V_e|, m/s, the largest |v|.
        run: |v| -> the law's output.

    Returns:
        (output, |v|) to use.
    """
    def u0(o):
        return sign * float(o.tractor_kinematic_ref[0])

    want = u0(out)
    target = min(max(want, sign * u0_last - step), sign * u0_last + step)
    if abs(want - target) <= 1e-12 * max(1.0, abs(target)):
        return out, v
    if target <= 0.0:  # the tractor still runs the old way faster than one step: creep
        m = 1e-9 * v
        return run(m), m
    lo, hi = (0.0, v) if want > target else (v, cruise)
    best, best_m = (None, lo) if want > target else (out, v)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        trial = run(mid)
        if u0(trial) <= target:
            lo, best, best_m = mid, trial, mid
        else:
            hi = mid
    if best is None:
        best_m = 1e-9 * v
        best = run(best_m)
    return best, best_m


def direction(path, s: float, speed: float) -> int:
    """+1 where the MARV drives forward, -1 where it reverses.

    Args:
        path: a manoeuvre (its leg at progress s decides) or any other path.
        s: m, arc length (manoeuvre progress).
        speed: V_e, m/s: its sign decides on a path that is not a manoeuvre.
    """
    if isinstance(path, Maneuver):
        return path.direction_at(s)
    return 1 if speed > 0 else -1


def reference_point(m, sign: int, geom) -> tuple[float, float]:
    """The reference element: the tractor's axle midpoint forward, the PoI backward (m, world).

    Args:
        m: a ``state.MarvState``.
        sign: +1 forward, -1 backward (``direction``).
        geom: chain lengths.
    """
    if sign > 0:
        return m.x0, m.y0
    return chain.poi_of(m.x0, m.y0, np.asarray(m.psi, float), geom)


def end_progress(path, speed: float) -> float | None:
    """The arc length (manoeuvre progress) of the end the MARV travels to, m.

    Args:
        path: a manoeuvre or any other path.
        speed: V_e, m/s: on a plain open path its sign picks the end (a manoeuvre
            always runs from 0 to its length).

    Returns:
        None on a path without an end: a closed one, or an endless line.
    """
    if path.closed or not math.isfinite(path.length):
        return None
    return path.length if speed > 0 or isinstance(path, Maneuver) else 0.0


def short_of_end(path, s, speed: float) -> bool | np.ndarray:
    """Whether progress s lies short of the end, on the stretch that the end's element follows.

    That stretch is a manoeuvre's last leg (the whole of any other open path):
    at a cusp the new element's progress jumps, and an element that starts at
    or past the end of a short last leg projects onto the end without having
    driven there.

    Args:
        path: a manoeuvre or any other path.
        s: m, arc length(s) (manoeuvre progress), a scalar or an array.
        speed: V_e, m/s.

    Returns:
        A bool, or a bool array of s's shape (all False on a path without an end).
    """
    end = end_progress(path, speed)
    if end is None:
        return np.zeros(np.shape(s), bool) if np.ndim(s) else False
    start = path.legs[-1].start if isinstance(path, Maneuver) else -math.inf
    return (s >= start) & (abs(s - end) > paths.END_TOLERANCE)


def end_arrivals(path, s, speed: float) -> np.ndarray:
    """(T,) whether each instant's progress arrives at the path's end.

    Instant k arrives when its progress is within ``paths.END_TOLERANCE`` of the
    end and instant k - 1 was short of it on the last leg (``short_of_end``):
    the element drove there. The first instant never arrives.

    Args:
        path: a manoeuvre or any other path.
        s: (T,) m, progress at each instant.
        speed: V_e, m/s.
    """
    s = np.asarray(s, float)
    end = end_progress(path, speed)
    out = np.zeros(s.shape, bool)
    if end is None or len(s) < 2:
        return out
    out[1:] = (np.abs(s[1:] - end) <= paths.END_TOLERANCE) & short_of_end(path, s[:-1], speed)
    return out
