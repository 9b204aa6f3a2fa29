"""The ``map.*`` sweep keys: a generated map (``planning.maps``) written into a scenario.

``map.draw`` (the draw's seed, an integer >= 0), ``map.density`` (a key of
``planning.maps.DENSITIES``, default ``medium``) and ``map.method`` (default
``planned``) turn a planned base scenario into one run on one draw:

- ``planned``: the base's planned path from the draw's start pose to its goal,
  around its obstacles, in its map's bounds (the planner plus tracking);
- ``poi`` / ``all``: the baselines, which have no planner: a ``segments`` path
  of one backward line from the start's PoI to the goal, with
  ``avoidance.elements`` set to the method and the obstacle potential on
  (``ablation.avoidance``, whatever the base says); the chain starts where the
  planned run does (the line's start, turned by ``initial.heading_offset``).

The draw depends on the seed, the density and the chain (``marv.n_trailers``
resizes it first), and on the base's [planner] clearance and limits; the
same draw is made once per expansion (``Cache``).
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import chain
from marv_mujoco.planning import maps
from marv_mujoco.planning.from_scenario import limits

DRAW_KEY = "map.draw"
DENSITY_KEY = "map.density"
METHOD_KEY = "map.method"
MAP_KEYS = (DRAW_KEY, DENSITY_KEY, METHOD_KEY)
METHODS = ("planned", "poi", "all")
DEFAULTS = MappingProxyType({DENSITY_KEY: "medium", METHOD_KEY: "planned"})
KEY_TYPES = MappingProxyType({DRAW_KEY: "int", DENSITY_KEY: "str", METHOD_KEY: "str"})


def allowed(key: str, value: Any) -> str:
    """What is wrong with a map key's value ('' when it is allowed)."""
    if key == DRAW_KEY and value < 0:
        return "must be an integer >= 0 (the draw's seed)"
    if key == DENSITY_KEY and value not in maps.DENSITIES:
        return "allowed: " + ", ".join(maps.DENSITIES)
    if key == METHOD_KEY and value not in METHODS:
        return "allowed: " + ", ".join(METHODS)
    return ""


class Cache:
    """The draws made during one expansion, by what they depend on."""

    def __init__(self):
        self.draws: dict[tuple, maps.MapDraw] = {}

    def get(self, seed: int, density: str, sc) -> maps.MapDraw:
        """The draw of a seed and density for a parsed planned scenario's chain and planner."""
        lim = limits(sc)
        key = (seed, density, sc.controller.geometry, lim, sc.planner)
        if key not in self.draws:
            self.draws[key] = maps.draw(seed, density, sc.controller.geometry, lim, sc.planner)
        return self.draws[key]


def apply_map(doc: dict, values: dict[str, Any], cache: Cache, source: str) -> None:
    """Write the draw that `values` name into a planned scenario document, in place.

    Args:
        doc: the job's document, every other key applied.
        values: the job's ``map.*`` values (``map.draw`` among them).
        cache: the expansion's draws.
        source: the job's name, for messages.

    Raises:
        ScenarioError: the document is not a valid planned scenario.
    """
    sc = scn.parse(doc, source)
    if sc.path.kind != "planned":
        raise scn.ScenarioError(f"{source}: path.kind = {sc.path.kind!r}: the map.* keys need "
                                'a base with path.kind = "planned"')
    v = {**DEFAULTS, **values}
    d = cache.get(int(v[DRAW_KEY]), v[DENSITY_KEY], sc)
    doc["obstacles"] = [_obstacle_doc(o) for o in d.obstacles]
    run = doc.setdefault("run", {})
    run.pop("goal_heading_deg", None)
    run.update(goal=[d.goal.x, d.goal.y], goal_heading=d.goal.heading)
    init = doc.setdefault("initial", {})
    for k in ("pose", "pose_deg", "gamma", "gamma_deg"):
        init.pop(k, None)
    if v[METHOD_KEY] == "planned":
        init["pose"] = list(d.start_pose)
        doc.setdefault("planner", {})["bounds"] = list(maps.map_bounds())
        return
    _line_baseline(doc, d, sc.controller.geometry, v[METHOD_KEY])


def _line_baseline(doc: dict, d: maps.MapDraw, geometry, elements: str) -> None:
    """The baseline: one backward line from the start's PoI to the goal, no planner."""
    x, y, heading = d.start_pose
    psi = chain.headings(heading, [0.0] * geometry.n_trailers)
    poi = chain.poi_of(x, y, psi, geometry)
    doc.pop("planner", None)
    doc["path"] = {"kind": "segments", "segments": [
        {"kind": "line", "direction": "backward", "start": [float(poi[0]), float(poi[1])],
         "end": [d.goal.x, d.goal.y]}]}
    # Reversing, the chain starts facing away from the line: turn it to the start's heading.
    along = math.atan2(d.goal.y - poi[1], d.goal.x - poi[0]) + math.pi
    init = doc["initial"]
    init.pop("heading_offset_deg", None)
    init["heading_offset"] = math.remainder(heading - along, 2 * math.pi)
    doc.setdefault("avoidance", {})["elements"] = elements
    doc.setdefault("ablation", {})["avoidance"] = True  # the local law is all they have


def _obstacle_doc(o) -> dict:
    """An ``[[obstacles]]`` entry of a pillar or a wall."""
    if o.is_box:
        return {"x": o.x, "y": o.y, "shape": "box", "size": list(o.size), "yaw": o.yaw,
                "height": o.height}
    return {"x": o.x, "y": o.y, "radius": o.radius, "height": o.height}
