"""Paths for path following, eq. (10): closest point, tangent, desired velocity.

Every path is parameterised by arc length s (m). phi(s) is the tangent angle of
increasing s (rad, world) and kappa(s) = dphi/ds (1/m). A negative path speed
V_e moves towards decreasing s, which for the MARV means reversing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

END_TOLERANCE = 1e-6  # m of arc length from the end of an open path that counts as reaching it


@dataclass(frozen=True)
class PathPoint:
    """A point of a path.

    Attributes:
        s: arc length, m.
        x: m, world.
        y: m, world.
        phi: tangent angle of increasing s, rad, world.
        kappa: signed curvature dphi/ds, 1/m.
    """

    s: float
    x: float
    y: float
    phi: float
    kappa: float


def desired_velocity(point: PathPoint, speed: float) -> tuple[float, float]:
    """Eq. (10): (V_e cos phi, V_e sin phi).

    Args:
        point: the path point.
        speed: V_e, m/s, signed.

    Returns:
        (vx, vy), m/s, world.
    """
    return speed * math.cos(point.phi), speed * math.sin(point.phi)


def path_polyline(path, samples: int = 600, span: float = 20.0) -> np.ndarray:
    """Points of a path for drawing.

    Args:
        path: a path of this module.
        samples: number of points.
        span: m of an open, infinite path drawn, centred on s = 0.

    Returns:
        (samples, 2) points, m, world, in increasing s.
    """
    length = path.length
    s = (np.linspace(0.0, length, samples) if math.isfinite(length)
         else np.linspace(-span / 2, span / 2, samples))
    return np.array([(p.x, p.y) for p in (path.at(float(v)) for v in s)])


@dataclass(frozen=True)
class CirclePath:
    """Circle, counter-clockwise in increasing s.

    Attributes:
        cx: centre x, m.
        cy: centre y, m.
        radius: m.
    """

    cx: float = 0.0
    cy: float = 0.0
    radius: float = 2.0
    closed = True

    @property
    def length(self) -> float:
        """Perimeter, m."""
        return 2.0 * math.pi * self.radius

    def at(self, s: float) -> PathPoint:
        """Point at arc length s (wrapped onto one lap)."""
        th = s / self.radius
        return PathPoint(s % self.length, self.cx + self.radius * math.cos(th),
                         self.cy + self.radius * math.sin(th), th + math.pi / 2,
                         1.0 / self.radius)

    def closest(self, x: float, y: float, hint: float | None = None) -> PathPoint:
        """Closest point to (x, y); the hint is not needed for a circle."""
        th = math.atan2(y - self.cy, x - self.cx)
        return self.at((th % (2 * math.pi)) * self.radius)

    def at_batch(self, s: np.ndarray) -> PathPoint:
        """``at`` for an array of arc lengths: a PathPoint of arrays."""
        th = s / self.radius
        return PathPoint(np.mod(s, self.length), self.cx + self.radius * np.cos(th),
                         self.cy + self.radius * np.sin(th), th + math.pi / 2,
                         np.full_like(th, 1.0 / self.radius))

    def closest_batch(self, x: np.ndarray, y: np.ndarray, hint: np.ndarray) -> PathPoint:
        """``closest`` for arrays of points: a PathPoint of arrays."""
        # libm's atan2, as ``closest`` uses: numpy's differs in the last bit.
        th = np.fromiter(map(math.atan2, (y - self.cy).tolist(), (x - self.cx).tolist()),
                         float, len(x))
        return self.at_batch(np.mod(th, 2 * math.pi) * self.radius)


@dataclass(frozen=True)
class LinePath:
    """Straight line through (x0, y0) with heading `heading`.

    Attributes:
        x0: m.
        y0: m.
        heading: rad, world.
    """

    x0: float = 0.0
    y0: float = 0.0
    heading: float = 0.0
    closed = False
    length = math.inf

    def at(self, s: float) -> PathPoint:
        """Point at arc length s from (x0, y0)."""
        c, sn = math.cos(self.heading), math.sin(self.heading)
        return PathPoint(s, self.x0 + s * c, self.y0 + s * sn, self.heading, 0.0)

    def closest(self, x: float, y: float, hint: float | None = None) -> PathPoint:
        """Orthogonal projection of (x, y) on the line."""
        c, sn = math.cos(self.heading), math.sin(self.heading)
        return self.at((x - self.x0) * c + (y - self.y0) * sn)

    def at_batch(self, s: np.ndarray) -> PathPoint:
        """``at`` for an array of arc lengths: a PathPoint of arrays."""
        c, sn = math.cos(self.heading), math.sin(self.heading)
        return PathPoint(s, self.x0 + s * c, self.y0 + s * sn, np.full_like(s, self.heading),
                         np.zeros_like(s))

    def closest_batch(self, x: np.ndarray, y: np.ndarray, hint: np.ndarray) -> PathPoint:
        """``closest`` for arrays of points: a PathPoint of arrays."""
        c, sn = math.cos(self.heading), math.sin(self.heading)
        return self.at_batch((x - self.x0) * c + (y - self.y0) * sn)


@dataclass(frozen=True)
class _SampledPath:
    """A closed or open path stored as a dense polyline of (x, y) samples.

    The closest point is searched near the previous one (the hint), so that a
    self-crossing path such as the figure-eight is followed through its crossing.
    """

    xy: np.ndarray
    closed: bool
    search_window: float = 1.0
    _s: np.ndarray = field(init=False, repr=False)
    _phi: np.ndarray = field(init=False, repr=False)
    _kappa: np.ndarray = field(init=False, repr=False)
    _mid: np.ndarray = field(init=False, repr=False)
    _band: int = field(init=False, repr=False)

    def __post_init__(self):
        xy = np.asarray(self.xy, dtype=float)
        pts = np.vstack([xy, xy[:1]]) if self.closed else xy
        seg = np.diff(pts, axis=0)
        ds = np.hypot(seg[:, 0], seg[:, 1])
        s = np.concatenate([[0.0], np.cumsum(ds)])
        phi = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
        # Curvature at each segment from the turn to the next one.
        dphi = (np.roll(phi, -1) - phi + math.pi) % (2 * math.pi) - math.pi
        if not self.closed:
            dphi[-1] = 0.0
        kappa = dphi / np.maximum(0.5 * (ds + np.roll(ds, -1)), 1e-12)
        object.__setattr__(self, "xy", pts)
        object.__setattr__(self, "_s", s)
        object.__setattr__(self, "_phi", phi)
        object.__setattr__(self, "_kappa", kappa)
        # Segment midpoints' arc lengths, and a band of consecutive segments wider
        # than any search window's run (``closest_batch``): midpoints lie at least
        # the shortest segment apart, so a window of 2 search_window holds at
        # most 2 search_window / min(ds) + 1 of them.
        mid = 0.5 * (s[:-1] + s[1:])
        object.__setattr__(self, "_mid", mid)
        object.__setattr__(self, "_band", min(int(2 * self.search_window / ds.min()) + 4,
                                              len(mid)))

    @property
    def length(self) -> float:
        """Total arc length, m."""
        return float(self._s[-1])

    def _on_segment(self, k: int, t: float) -> PathPoint:
        p = self.xy[k] + t * (self.xy[k + 1] - self.xy[k])
        s = self._s[k] + t * (self._s[k + 1] - self._s[k])
        return PathPoint(float(s), float(p[0]), float(p[1]), float(self._phi[k]),
                         float(self._kappa[k]))

    def at(self, s: float) -> PathPoint:
        """Point at arc length s (wrapped if closed, clamped if open)."""
        if self.closed:
            s = s % self.length
        s = min(max(s, 0.0), self.length)
        k = int(np.clip(np.searchsorted(self._s, s, side="right") - 1, 0, len(self._s) - 2))
        seg = self._s[k + 1] - self._s[k]
        return self._on_segment(k, (s - self._s[k]) / seg if seg > 0 else 0.0)

    def closest(self, x: float, y: float, hint: float | None = None) -> PathPoint:
        """Closest point to (x, y), searched within search_window of the hint."""
        a, b = self.xy[:-1], self.xy[1:]
        if hint is None:
            idx = np.arange(len(a))
        else:
            mid = 0.5 * (self._s[:-1] + self._s[1:])
            d = mid - hint
            if self.closed:
                d = (d + 0.5 * self.length) % self.length - 0.5 * self.length
            idx = np.nonzero(np.abs(d) <= self.search_window)[0]
            if idx.size == 0:
                idx = np.arange(len(a))
        ab = b[idx] - a[idx]
        t = np.einsum("ij,ij->i", np.array([x, y]) - a[idx], ab) / np.maximum(
            np.einsum("ij,ij->i", ab, ab), 1e-18)
        t = np.clip(t, 0.0, 1.0)
        proj = a[idx] + t[:, None] * ab
        j = int(np.argmin(np.hypot(proj[:, 0] - x, proj[:, 1] - y)))
        return self._on_segment(int(idx[j]), float(t[j]))

    def _on_segment_batch(self, k: np.ndarray, t: np.ndarray) -> PathPoint:
        a, b = self.xy[k], self.xy[k + 1]
        return PathPoint(self._s[k] + t * (self._s[k + 1] - self._s[k]),
                         a[..., 0] + t * (b[..., 0] - a[..., 0]),
                         a[..., 1] + t * (b[..., 1] - a[..., 1]), self._phi[k], self._kappa[k])

    def at_batch(self, s: np.ndarray) -> PathPoint:
        """``at`` for an array of arc lengths: a PathPoint of arrays."""
        if self.closed:
            s = np.mod(s, self.length)
        s = np.minimum(np.maximum(s, 0.0), self.length)
        k = np.clip(np.searchsorted(self._s, s, side="right") - 1, 0, len(self._s) - 2)
        seg = self._s[k + 1] - self._s[k]
        t = np.where(seg > 0, (s - self._s[k]) / np.where(seg > 0, seg, 1.0), 0.0)
        return self._on_segment_batch(k, t)

    def closest_batch(self, x: np.ndarray, y: np.ndarray, hint: np.ndarray) -> PathPoint:
        """``closest`` for arrays of points, each searched near its own hint.

        The segments within search_window of a hint are a run of consecutive
        indices (cyclic on a closed path): each row searches a band that
        holds its run, masked to exactly the segments ``closest`` searches, in
        the same order, so the result is ``closest``'s. A row with no segment
        in its window searches the whole path, as ``closest`` does.
        """
        mid, band = self._mid, self._band
        n_seg = len(mid)
        L = self.length
        lo = (np.mod(hint - self.search_window, L) if self.closed
              else hint - self.search_window)
        start = np.searchsorted(mid, lo, side="left") - 2
        if not self.closed:  # keep the whole band on the path: clipping would shorten it
            start = np.clip(start, 0, n_seg - band)
        idx = start[:, None] + np.arange(band)
        if self.closed:
            idx = np.sort(np.mod(idx, n_seg), axis=1)
        d = mid[idx] - hint[:, None]
        if self.closed:
            d = (d + 0.5 * L) % L - 0.5 * L
        inside = np.abs(d) <= self.search_window
        a, b = self.xy[idx], self.xy[idx + 1]
        abx, aby = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
        t = ((x[:, None] - a[..., 0]) * abx + (y[:, None] - a[..., 1]) * aby) / np.maximum(
            abx * abx + aby * aby, 1e-18)
        t = np.clip(t, 0.0, 1.0)
        dist = np.hypot(a[..., 0] + t * abx - x[:, None], a[..., 1] + t * aby - y[:, None])
        j = np.argmin(np.where(inside, dist, np.inf), axis=1)
        rows = np.arange(len(x))
        out = self._on_segment_batch(idx[rows, j], t[rows, j])
        for r in np.nonzero(~inside.any(axis=1))[0]:  # nothing near the hint: search it all
            p = self.closest(float(x[r]), float(y[r]), None)
            for name in ("s", "x", "y", "phi", "kappa"):
                getattr(out, name)[r] = getattr(p, name)
        return out


def figure_eight_path(cx: float = 0.0, cy: float = 0.0, half_width: float = 3.0,
                      samples: int = 4000) -> _SampledPath:
    """Lemniscate of Gerono, x = A sin(t), y = A sin(t) cos(t), through (cx, cy).

    Args:
        cx: centre x, m.
        cy: centre y, m.
        half_width: A, m (lobes are A wide and A tall in all).
        samples: polyline resolution.

    Returns:
        A closed sampled path.
    """
    t = np.linspace(0.0, 2 * math.pi, samples, endpoint=False)
    xy = np.stack([cx + half_width * np.sin(t), cy + half_width * np.sin(t) * np.cos(t)], 1)
    return _SampledPath(xy, closed=True)


def polyline_path(waypoints, closed: bool = False) -> _SampledPath:
    """Polyline through waypoints (at least two).

    Args:
        waypoints: (M, 2) sequence of (x, y), m.
        closed: join the last waypoint back to the first.

    Returns:
        The path.

    Raises:
        ValueError: fewer than two waypoints, or two equal consecutive ones.
    """
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 2:
        raise ValueError(f"a polyline needs at least 2 (x, y) waypoints, got {wp.tolist()}")
    pts = np.vstack([wp, wp[:1]]) if closed else wp
    if np.any(np.hypot(*np.diff(pts, axis=0).T) < 1e-9):
        raise ValueError("consecutive polyline waypoints must differ")
    return _SampledPath(wp, closed=closed)
