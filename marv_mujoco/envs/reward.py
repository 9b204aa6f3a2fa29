"""The environments' reward: named terms, each reported in ``info["reward_terms"]``.

A stall pays a penalty of its own (``stall_cost``), derived from the other
terms' bounds so that stopping never returns more than going on: a chain
that stops is paid at most the stalled window's little progress and then
``stall_cost``, which exceeds what the bounded terms can cost over that
window and every step the episode had left.
"""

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
    "stall": "-(the most the bounded terms can cost in one step x (stall window + steps left) "
             "+ the progress weight x the most progress a stalled window makes), at the step "
             "the run's checks find a stall (reward.stall_cost)",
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
        stall: per ``stall_cost``, once, when the run's checks find a stall;
            at 1 or more stopping never returns more than going on.
    """

    progress: float = 1.0
    path_error: float = 1.0
    hitch_margin: float = 0.5
    effort: float = 0.01
    jackknife: float = 100.0
    collision: float = 100.0
    formation: float = 1.0
    stall: float = 1.0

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
        stalled: the run's checks found a stall at this step (whether or not it
            ends the episode, ``run.stop_on``).
        steps_left: control periods the episode had left after this step.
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
    stalled: bool = False
    steps_left: int = 0


@dataclass(frozen=True)
class StallBounds:
    """One scenario's bounds that a stall's penalty is derived from.

    Attributes:
        window: control periods of the stall window (the judge's).
        progress: the most the progress measure (per |V_e| T_s) sums to over a
            window that stalls: run.stall_fraction run.stall_time / T_s.
        tractor_effort: the most the tractor's effort measure reaches in a step
            (the executed commands lie within their ctrlrange).
        uav_effort: the same for the UAV's four commands.
    """

    window: int
    progress: float
    tractor_effort: float
    uav_effort: float


def max_effort(ctrl_range) -> float:
    """The most the effort measure reaches for commands within ``ctrl_range`` (2, n)."""
    total = 0.0
    for lo, hi in zip(ctrl_range[0], ctrl_range[1], strict=True):
        total += max(lo * lo, hi * hi) / (0.5 * (hi - lo)) ** 2
    return float(total)


def stall_bounds(sc, window: int, tractor_range, uav_range) -> StallBounds:
    """The scenario's ``StallBounds``: window from the judge, the ranges of the robots."""
    run = sc.run
    return StallBounds(window, run.stall_fraction * run.stall_time / sc.controller.sample_time,
                       max_effort(tractor_range), max_effort(uav_range))


def step_cost_bound(w: RewardWeights, b: StallBounds, uav: bool) -> float:
    """The most the bounded penalty terms can cost in one step that ends no episode.

    path_error and formation stop at ERROR_CAP, hitch_margin at 1 (a larger
    hitch angle is a jackknife), effort at ``b``'s; a step that goes on has
    no jackknife and, where it detours, no collision.

    Args:
        w: the weights.
        b: the bounds.
        uav: include the UAV's terms (effort and formation; the single-agent
            reward) or not (the ``marv`` agent's).
    """
    cost = w.path_error * ERROR_CAP + w.hitch_margin + w.effort * b.tractor_effort
    if uav:
        cost += w.effort * b.uav_effort + w.formation * ERROR_CAP
    return cost


def stall_cost(w: RewardWeights, b: StallBounds, steps_left, uav: bool):
    """The stall term's measure (``TERMS["stall"]``), for steps_left a number or an array.

    A chain that stalls earned at most ``w.progress * b.progress`` over the
    stall window (and no more from the other terms, which are <= 0); a chain
    that went on instead, without stalling, jackknifing or colliding, made
    progress >= 0 and lost at most ``step_cost_bound`` per step over that
    window and the steps left. This exceeds the difference.
    """
    return (b.window + steps_left) * step_cost_bound(w, b, uav) + w.progress * b.progress


def marv_terms(o: StepOutcome, w: RewardWeights, step_length: float,
               jackknife_limit: float, bounds: StallBounds) -> dict[str, float]:
    """The ``marv`` agent's signed terms: the chain's progress, errors and its own effort.

    Args:
        o: the step's outcome.
        w: the weights.
        step_length: |V_e| T_s, m.
        jackknife_limit: rad.
        bounds: the scenario's, for the stall term.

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
        "stall": -w.stall * stall_cost(w, bounds, o.steps_left, False) if o.stalled else 0.0,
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
                 jackknife_limit: float, bounds: StallBounds) -> dict[str, float]:
    """The single-agent terms (``TERMS``, in order): the ``marv`` agent's, plus the UAV's share.

    Both robots' effort and contacts count, and the UAV's formation error is a
    term of its own (so the stall's bound counts them too). The reward is
    their sum.
    """
    terms = marv_terms(o, w, step_length, jackknife_limit, bounds)
    del terms["stall"]  # the single agent's bound counts the UAV's terms too
    terms["effort"] = -w.effort * (o.tractor_effort + o.uav_effort)
    terms["collision"] = -w.collision if (o.marv_contact or o.uav_contact) else 0.0
    terms["formation"] = -w.formation * min((o.uav_formation_error / FORMATION_SCALE) ** 2,
                                            ERROR_CAP)
    terms["stall"] = -w.stall * stall_cost(w, bounds, o.steps_left, True) if o.stalled else 0.0
    return terms
