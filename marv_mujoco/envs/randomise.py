"""What ``reset`` draws: ranges of obstacle, start, fault and wind settings.

Every draw becomes a scenario setting (``scenario.with_settings``), so a drawn
episode is validated exactly as a scenario file would be, and a range that
cannot start is refused by the scenario's own error, naming the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from marv_mujoco.scenario import Scenario, ScenarioError, with_seed, with_settings

MAX_DRAWS = 100  # draws of one reset before a refused draw is reported


@dataclass(frozen=True)
class Randomisation:
    """Ranges drawn uniformly at each reset; (0, 0) and 0 draw nothing.

    Attributes:
        obstacle_shift: m, each obstacle's centre moves to a uniform point of a
            disc of this radius about its scenario position.
        lateral_offset: (low, high) m, ``initial.lateral_offset``.
        heading_offset: (low, high) rad, ``initial.heading_offset``.
        position_std: (low, high) m, ``sensing.position_std``.
        command_drop_rate: (low, high), ``sensing.command_drop_rate``.
        wind_speed: (low, high) m/s, steady wind from a uniform direction
            (``wind.velocity``; MuJoCo backend only).
    """

    obstacle_shift: float = 0.0
    lateral_offset: tuple[float, float] = (0.0, 0.0)
    heading_offset: tuple[float, float] = (0.0, 0.0)
    position_std: tuple[float, float] = (0.0, 0.0)
    command_drop_rate: tuple[float, float] = (0.0, 0.0)
    wind_speed: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            vals = (v,) if f.name == "obstacle_shift" else tuple(v)
            ok = len(vals) == (1 if f.name == "obstacle_shift" else 2) and \
                all(isinstance(x, int | float) and math.isfinite(x) for x in vals)
            if not ok or (len(vals) == 2 and vals[0] > vals[1]) or \
                    (f.name == "obstacle_shift" and v < 0):
                allowed = "a finite number >= 0" if f.name == "obstacle_shift" else \
                    "(low, high) finite, low <= high"
                raise ValueError(f"randomisation {f.name} = {v!r}: allowed {allowed}")

    @property
    def active(self) -> bool:
        """Whether a reset draws anything."""
        return self.obstacle_shift > 0 or any(True for _ in self._ranges())

    def _ranges(self):
        return ((f.name, getattr(self, f.name)) for f in fields(self)
                if f.name != "obstacle_shift" and getattr(self, f.name) != (0.0, 0.0))

    def draw(self, rng: np.random.Generator, sc: Scenario) -> dict:
        """Scenario settings for one episode (dotted key -> value).

        Args:
            rng: the episode's generator.
            sc: the base scenario.
        """
        out = {}
        if self.obstacle_shift > 0:
            for i, o in enumerate(sc.obstacles):
                r = self.obstacle_shift * math.sqrt(rng.random())
                a = 2.0 * math.pi * rng.random()
                out[f"obstacles[{i}].x"] = o.x + r * math.cos(a)
                out[f"obstacles[{i}].y"] = o.y + r * math.sin(a)
        for name, (lo, hi) in self._ranges():
            out.update(_setting(name, float(rng.uniform(lo, hi)), 2.0 * math.pi * rng.random()))
        return out

    def corners(self) -> tuple[dict, dict]:
        """Settings at the low and at the high end of every range (wind along +x)."""
        return tuple({k: v for name, r in self._ranges() for k, v in _setting(name, r[end]).items()}
                     for end in (0, 1))


_KEYS = {"lateral_offset": "initial.lateral_offset", "heading_offset": "initial.heading_offset",
         "position_std": "sensing.position_std", "command_drop_rate": "sensing.command_drop_rate"}


def _setting(name: str, value: float, direction: float = 0.0) -> dict:
    if name == "wind_speed":
        return {"wind.velocity": (value * math.cos(direction), value * math.sin(direction))}
    return {_KEYS[name]: float(value)}


def episode_scenario(sc: Scenario, settings: dict, seed: int) -> Scenario:
    """The base scenario with an episode's settings and seed, validated as a file would be.

    Raises:
        ScenarioError: the scenario refuses the settings (naming the key).
    """
    if not settings:
        return with_seed(sc, seed)
    if not sc.raw:
        raise ScenarioError("randomisation needs a scenario loaded from a file or a name "
                            "(its settings are re-validated)")
    return with_settings(sc, {**settings, "run.seed": seed}, "the environment's randomisation")


def draw_scenario(rnd: Randomisation, rng: np.random.Generator, sc: Scenario,
                  seed: int) -> tuple[Scenario, dict]:
    """One episode's scenario: a draw the scenario accepts, and its settings.

    A draw the scenario refuses (an obstacle moved onto the MARV's start, say)
    is drawn again from the same generator, so the outcome stays a function of
    the seed.

    Raises:
        ScenarioError: the seed is out of range, or MAX_DRAWS draws in a row
            were refused (the last reason).
    """
    with_seed(sc, seed)  # the seed's own range first: no draw can mend a refused seed
    for _ in range(MAX_DRAWS):
        settings = rnd.draw(rng, sc)
        try:
            return episode_scenario(sc, settings, seed), settings
        except ScenarioError as exc:
            last = exc
    raise ScenarioError(f"{MAX_DRAWS} draws of the randomisation in a row were refused; "
                        f"the last: {last}")
