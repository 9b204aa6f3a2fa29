"""Dubins paths: the shortest curvature-bounded paths between two poses, one direction.

The planner's analytic expansion shoots one from a search node to the goal:
the driven point (the tractor's axle forward, the PoI backward) follows it,
and the chain is then rolled out and checked like any primitive. Each of
the six words (LSL, RSR, LSR, RSL, RLR, LRL) is computed in the frame of the
line between the poses, scaled to a unit radius, and kept only when
driving it lands on the goal: a word that does not exist is dropped.
"""

from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi


def _mod(a: float) -> float:
    return a % TWO_PI


def _words(alpha: float, beta: float, d: float):
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    out = []
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out.append(("LSL", _mod(-alpha + tmp), math.sqrt(p2), _mod(beta - tmp)))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out.append(("RSR", _mod(alpha - tmp), math.sqrt(p2), _mod(-beta + tmp)))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", _mod(-alpha + tmp), p, _mod(-beta + tmp)))
    p2 = -2 + d * d + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", _mod(alpha - tmp), p, _mod(beta - tmp)))
    c = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(c) <= 1:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2)
        out.append(("RLR", t, p, _mod(alpha - beta - t + p)))
    c = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
    if abs(c) <= 1:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(-alpha + math.atan2(-ca + cb, d + sa - sb) + p / 2)
        out.append(("LRL", t, p, _mod(beta - alpha - t + p)))
    return out


def drive(pose, pieces) -> tuple[float, float, float]:
    """The pose reached from `pose` (x, y, heading) along (curvature, length) pieces."""
    x, y, th = pose
    for k, s in pieces:
        half = 0.5 * k * s
        chord = s if abs(half) < 1e-12 else 2.0 * math.sin(half) / k
        x, y, th = x + chord * math.cos(th + half), y + chord * math.sin(th + half), th + k * s
    return x, y, th


def _candidates(start, goal, radius: float):
    """Every word's (length, pieces) from `start` towards `goal`, not yet checked to land, and d."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / radius
    phi = math.atan2(dy, dx)
    alpha, beta = _mod(start[2] - phi), _mod(goal[2] - phi)
    turn = {"L": 1.0 / radius, "R": -1.0 / radius, "S": 0.0}
    out = []
    for word, t, p, q in _words(alpha, beta, d):
        pieces = [(turn[c], v * radius) for c, v in zip(word, (t, p, q), strict=True)
                  if v * radius > 1e-9]
        out.append((sum(v for _k, v in pieces), pieces))
    return out, d


def _lands(start, goal, pieces, tolerance: float, d: float) -> bool:
    end = drive(start, pieces)
    err = (math.hypot(end[0] - goal[0], end[1] - goal[1]),
           abs(math.remainder(end[2] - goal[2], TWO_PI)))
    return max(err) <= tolerance * max(1.0, d)


def paths(start, goal, radius: float, tolerance: float = 1e-6):
    """Every Dubins path from `start` to `goal`, shortest first.

    Args:
        start: (x, y, heading) of the driven point, m and rad (travel heading).
        goal: (x, y, heading), likewise.
        radius: m, the smallest turning radius.
        tolerance: m (and rad) by which a word must land on the goal.

    Returns:
        A list of (length, pieces), pieces being (curvature 1/m, length m)
        with zero-length pieces left out.
    """
    cands, d = _candidates(start, goal, radius)
    return sorted([c for c in cands if _lands(start, goal, c[1], tolerance, d)],
                  key=lambda e: e[0])


def shortest(start, goal, radius: float, tolerance: float = 1e-6) -> float:
    """M, the length of ``paths``' first path (inf if none), driving only the words it needs.

    The words are tried shortest first and the first that lands is the
    answer: the search asks this of every node it pushes.
    """
    cands, d = _candidates(start, goal, radius)
    for length, pieces in sorted(cands, key=lambda e: e[0]):
        if _lands(start, goal, pieces, tolerance, d):
            return length
    return math.inf
