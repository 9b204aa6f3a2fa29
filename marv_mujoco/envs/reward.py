"""The environments' reward: named terms, each reported in ``info["reward_terms"]``."""

from __future__ import annotations

from dataclasses import dataclass, fields
from types import MappingProxyType

import numpy as np

from marv_mujoco.status import RunStatus

# m: a path error of this size costs `path_error` per step, as much as travelling at
# the path speed earns; so the paper's 0.5 m avoidance detours about break even.
PATH_ERROR_SCALE = 0.5
FORMATION_SCALE = 0.1  # m: a UAV this far from its formation point costs `formation`
# The squared-error measures stop growing here (at 1 m of path error, 0.2 m of
# formation error): a UAV or a PoI far off then costs a bounded amount per step,
# and the returns stay on the scale of the episode's length.
ERROR_CAP = 4.0

# Term -> what it measures, per step (the weight multiplies it; penalties are negative).
TERMS = MappingProxyType({
    "progress": "arc length the true PoI advanced along the path in the direction of travel, "
                "per \\|V_e\\| T_s (1 at the path speed)",
    "path_error": "-min((e / 0.5 m)^2, 4), e the true PoI's distance to the path",
    "hitch_margin": "-(max \\|gamma_i\\| / run.jackknife_limit)^2",
    "effort": "-(sum of the squared commands, each as a fraction of its ctrlrange half-width)",
    "jackknife": "-1 at the step a hitch angle passes run.jackknife_limit",
    "collision": "-1 at every step a vehicle touches an obstacle",
    "formation": "-min((d / 0.1 m)^2, 4), d the UAV's measured distance to its formation "
                 "point",
})
UAV_TERMS = MappingProxyType({
    "formation": "-min((d / 0.1 m)^2, 4), d the UAV's measured distance to its formation "
                 "point",
    "effort": "-(sum of the squared UAV commands, each as a fraction of its ctrlrange "
              "half-width)",
    "collision": "-1 at every step the UAV touches an obstacle",
})


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (each term is weight x a dimensionless measure).

    Attributes:
        progress: per |V_e| T_s of arc length the PoI advanced along the path in
            the direction of travel during the step (1 at the path speed).
        path_error: per min((e / 0.5 m)^2, ERROR_CAP), e the true PoI's distance
            to the path.
        hitch_margin: per (max |gamma_i| / run.jackknife_limit)^2.
        effort: per sum of squared commands, each as a fraction of its
            actuator's ctrlrange half-width.
        jackknife: once, when a hitch angle passes run.jackknife_limit.
        collision: once per step with a vehicle touching an obstacle.
        formation: per min((d / 0.1 m)^2, ERROR_CAP), d the UAV's measured distance to its
            formation point (the single-agent reward only; the two-agent
            environment gives it to the ``uav`` agent).
    """

    progress: float = 1.0
    path_error: float = 1.0
    hitch_margin: float = 0.5
    effort: float = 0.01
    jackknife: float = 100.0
    collision: float = 100.0
    formation: float = 1.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v >= 0):
                raise ValueError(f"reward weight {f.name} = {v!r}: must be a finite number >= 0")


@dataclass(frozen=True)
class UavRewardWeights:
    """Weights of the ``uav`` agent's reward terms (the two-agent environment).

    Attributes:
        formation: per min((d / 0.1 m)^2, ERROR_CAP), d the UAV's distance to its
            formation point.
        effort: per sum of squared UAV commands, each as a fraction of its
            ctrlrange half-width.
        collision: once per step with the UAV touching an obstacle.
    """

    formation: float = 1.0
    effort: float = 0.01
    collision: float = 100.0

    __post_init__ = RewardWeights.__post_init__


@dataclass(frozen=True)
class StepOutcome:
    """What one environment step did, as the rewards see it.

    Attributes:
        progress: m along the path in the direction of travel.
        path_error: m, true PoI to path, at the step's end.
        max_gamma: rad, largest |gamma_i| at the step's end.
        tractor_effort: sum of squared normalised tractor commands of the step.
        uav_effort: the same for the UAV's four commands.
        status: the verdict that ended the episode here, if any.
        marv_contact: the tractor or a trailer touches an obstacle at the step's end.
        uav_contact: the UAV does.
        uav_formation_error: m, measured distance of the UAV to its formation point.
    """

    progress: float
    path_error: float
    max_gamma: float
    tractor_effort: float
    uav_effort: float
    status: RunStatus | None
    marv_contact: bool
    uav_contact: bool
    uav_formation_error: float


def marv_terms(o: StepOutcome, w: RewardWeights, step_length: float,
               jackknife_limit: float) -> dict[str, float]:
    """The ``marv`` agent's signed terms: the chain's progress, errors and its own effort.

    Args:
        o: the step's outcome.
        w: the weights.
        step_length: |V_e| T_s, m.
        jackknife_limit: rad.

    Returns:
        term name -> value (penalties negative).
    """
    return {
        "progress": w.progress * o.progress / step_length,
        "path_error": -w.path_error * min((o.path_error / PATH_ERROR_SCALE) ** 2, ERROR_CAP),
        "hitch_margin": -w.hitch_margin * (o.max_gamma / jackknife_limit) ** 2,
        "effort": -w.effort * o.tractor_effort,
        "jackknife": -w.jackknife if o.status is RunStatus.JACKKNIFE else 0.0,
        "collision": -w.collision if o.marv_contact else 0.0,
    }


def uav_terms(o: StepOutcome, w: UavRewardWeights) -> dict[str, float]:
    """The ``uav`` agent's signed terms: its formation error, effort and contacts."""
    return {
        "formation": -w.formation * min((o.uav_formation_error / FORMATION_SCALE) ** 2,
                                        ERROR_CAP),
        "effort": -w.effort * o.uav_effort,
        "collision": -w.collision if o.uav_contact else 0.0,
    }


def reward_terms(o: StepOutcome, w: RewardWeights, step_length: float,
                 jackknife_limit: float) -> dict[str, float]:
    """The single-agent terms: the ``marv`` agent's, plus the UAV's share.

    Both robots' effort and contacts count, and the UAV's formation error is a
    term of its own. The reward is their sum.
    """
    terms = marv_terms(o, w, step_length, jackknife_limit)
    terms["effort"] = -w.effort * (o.tractor_effort + o.uav_effort)
    terms["collision"] = -w.collision if (o.marv_contact or o.uav_contact) else 0.0
    terms["formation"] = -w.formation * min((o.uav_formation_error / FORMATION_SCALE) ** 2,
                                            ERROR_CAP)
    return terms
