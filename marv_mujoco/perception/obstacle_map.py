"""The obstacle map: detections fused over time into tracked, confirmed obstacles.

Obstacles are static, so each track is a constant estimated by a Kalman
filter with no process noise: centre and radius fused with the inverse-
variance weights of the detections (each detection's variance is one pixel's
footprint squared, ``Detection.sigma``). Association is greedy nearest
neighbour within ``gate`` (pairs in order of distance, ties by index, so it is
deterministic). A track is confirmed once it has ``confirm_after``
detections and was detected in at least ``confirm_ratio`` of the frames
that could have shown it since it appeared (a flat patch that passes the
shape test in the odd frame never is); it is then kept for the whole run.
A tentative track that goes more than ``forget_after`` frames in a row
without a detection while its centre is in view is dropped. Only
confirmed tracks reach the controller, in the order they were confirmed, so
an obstacle's index never changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

from marv_mujoco.controllers.params import Obstacle
from marv_mujoco.scenario.perception import PerceptionSpec

from .detect import Detection


@dataclass(frozen=True)
class Track:
    """One tracked obstacle.

    Attributes:
        slot: its place in the logged map (0..max_tracks-1).
        x: m, world, estimated centre.
        y: m.
        radius: m, estimated.
        var: m^2, variance of each centre coordinate.
        hits: detections fused.
        looks: frames since it appeared that detected it or had its centre in view.
        misses: frames in a row it was in view and not detected.
        confirmed_at: s, when it was confirmed (None while tentative).
        order: its index among the confirmed obstacles (-1 while tentative).
    """

    slot: int
    x: float
    y: float
    radius: float
    var: float
    hits: int = 1
    looks: int = 1
    misses: int = 0
    confirmed_at: float | None = None
    order: int = -1

    @property
    def sigma(self) -> float:
        """m, standard deviation of each centre coordinate."""
        return math.sqrt(self.var)

    def fused(self, d: Detection) -> Track:
        """The track after one more detection (inverse-variance weights)."""
        r = d.sigma ** 2
        k = self.var / (self.var + r)
        return replace(self, x=self.x + k * (d.x - self.x), y=self.y + k * (d.y - self.y),
                       radius=self.radius + k * (d.radius - self.radius),
                       var=self.var * r / (self.var + r), hits=self.hits + 1,
                       looks=self.looks + 1, misses=0)


class ObstacleMap:
    """Tracks built from a run's detections.

    Args:
        spec: gate, confirm_after, confirm_ratio, forget_after, max_tracks, obstacle_height.
    """

    def __init__(self, spec: PerceptionSpec):
        self.spec = spec
        self.tracks: list[Track] = []
        self.n_confirmed = 0
        self.overflow = 0  # detections dropped because every slot was taken
        self._obstacles: tuple[Obstacle, ...] = ()

    def update(self, detections: tuple[Detection, ...], t: float,
               in_view: Callable[[float, float], bool]) -> None:
        """Fuse one frame's detections.

        Args:
            detections: this frame's.
            t: s, the frame's time.
            in_view: whether a world point (on the plane of the tops) could be
                detected in this frame (inside the image, clear of the MARV).
        """
        sp = self.spec
        pairs = sorted((math.hypot(d.x - tr.x, d.y - tr.y), i, j)
                       for i, d in enumerate(detections) for j, tr in enumerate(self.tracks))
        used_d, used_t = set(), set()
        tracks = list(self.tracks)
        for dist, i, j in pairs:
            if dist > sp.gate or i in used_d or j in used_t:
                continue
            used_d.add(i)
            used_t.add(j)
            tracks[j] = tracks[j].fused(detections[i])
        for j, tr in enumerate(tracks):
            if j not in used_t and in_view(tr.x, tr.y):
                tracks[j] = replace(tr, misses=tr.misses + 1, looks=tr.looks + 1)
        tracks = [tr for tr in tracks if tr.confirmed_at is not None
                  or tr.misses <= sp.forget_after]
        free = sorted(set(range(sp.max_tracks)) - {tr.slot for tr in tracks})
        for i, d in enumerate(detections):
            if i in used_d:
                continue
            if not free:
                self.overflow += 1
                continue
            tracks.append(Track(free.pop(0), d.x, d.y, d.radius, d.sigma ** 2))
        for j, tr in enumerate(tracks):
            if tr.confirmed_at is None and tr.hits >= sp.confirm_after \
                    and tr.hits >= sp.confirm_ratio * tr.looks:
                tracks[j] = replace(tr, confirmed_at=t, order=self.n_confirmed)
                self.n_confirmed += 1
        self.tracks = tracks
        confirmed = sorted((tr for tr in tracks if tr.order >= 0), key=lambda tr: tr.order)
        self._obstacles = tuple(Obstacle(tr.x, tr.y, tr.radius, sp.obstacle_height)
                                for tr in confirmed)

    def obstacles(self) -> tuple[Obstacle, ...]:
        """The confirmed obstacles, in the order they were confirmed."""
        return self._obstacles
