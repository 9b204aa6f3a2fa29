"""The environments' reward terms from a hand-made step outcome: each term's value, scale, cap and sign."""

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from marv_mujoco.envs.reward import (
    ERROR_CAP,
    FORMATION_SCALE,
    PATH_ERROR_SCALE,
    TERMS,
    RewardWeights,
    StallBounds,
    StepOutcome,
    UavRewardWeights,
    marv_terms,
    max_effort,
    reward_terms,
    stall_bounds,
    stall_cost,
    step_cost_bound,
    uav_terms,
)
from marv_mujoco.status import RunStatus

LIMIT = math.radians(95.0)
STEP = 0.015  # |V_e| T_s, m
W = RewardWeights(progress=2.0, path_error=3.0, hitch_margin=5.0, effort=7.0, jackknife=11.0,
                  collision=13.0, formation=17.0, stall=31.0)
UW = UavRewardWeights(formation=19.0, effort=23.0, collision=29.0)
# Hand-made bounds: a 10-period window, 1.5 progress measures in it, efforts up to 2 and 4.
B = StallBounds(window=10, progress=1.5, tractor_effort=2.0, uav_effort=4.0)


def outcome(**kw):
    base = dict(progress=0.0, path_error=0.0, max_gamma=0.0, tractor_effort=0.0,
                uav_effort=0.0, status=None, marv_contact=False, uav_contact=False,
                uav_formation_error=0.0)
    return StepOutcome(**{**base, **kw})


def test_a_quiet_step_on_the_path_earns_nothing_and_costs_nothing():
    assert set(marv_terms(outcome(), W, STEP, LIMIT, B).values()) == {0.0}
    assert set(uav_terms(outcome(), UW).values()) == {0.0}
    assert set(reward_terms(outcome(), W, STEP, LIMIT, B).values()) == {0.0}


@pytest.mark.parametrize("progress", [STEP, 0.5 * STEP, -STEP])
def test_progress_is_weighted_per_step_length(progress):
    got = marv_terms(outcome(progress=progress), W, STEP, LIMIT, B)["progress"]
    assert got == pytest.approx(W.progress * progress / STEP)


@pytest.mark.parametrize("e, measure", [(0.25, 0.25), (0.5, 1.0), (0.9, 3.24), (1.0, 4.0),
                                        (3.0, ERROR_CAP)])
def test_the_path_error_costs_its_squared_scale_up_to_the_cap(e, measure):
    assert PATH_ERROR_SCALE == 0.5 and ERROR_CAP == 4.0
    got = marv_terms(outcome(path_error=e), W, STEP, LIMIT, B)["path_error"]
    assert got == pytest.approx(-W.path_error * measure)


@pytest.mark.parametrize("gamma", [0.0, 0.5 * LIMIT, LIMIT, 1.2 * LIMIT])
def test_the_hitch_margin_costs_the_squared_share_of_the_jackknife_limit(gamma):
    got = marv_terms(outcome(max_gamma=gamma), W, STEP, LIMIT, B)["hitch_margin"]
    assert got == pytest.approx(-W.hitch_margin * (gamma / LIMIT) ** 2)


def test_the_marv_pays_its_own_effort_and_the_single_agent_reward_both_robots():
    o = outcome(tractor_effort=0.3, uav_effort=0.2)
    assert marv_terms(o, W, STEP, LIMIT, B)["effort"] == pytest.approx(-W.effort * 0.3)
    assert uav_terms(o, UW)["effort"] == pytest.approx(-UW.effort * 0.2)
    assert reward_terms(o, W, STEP, LIMIT, B)["effort"] == pytest.approx(-W.effort * 0.5)


@pytest.mark.parametrize("status", [s for s in RunStatus])
def test_only_a_jackknife_costs_the_jackknife_term(status):
    terms = marv_terms(outcome(status=status), W, STEP, LIMIT, B)
    assert terms["jackknife"] == (-W.jackknife if status is RunStatus.JACKKNIFE else 0.0)
    assert reward_terms(outcome(status=status), W, STEP, LIMIT, B)["jackknife"] == \
        terms["jackknife"]


@pytest.mark.parametrize("marv, uav", [(False, False), (True, False), (False, True),
                                       (True, True)])
def test_contacts_cost_each_agent_its_own_and_the_single_agent_either(marv, uav):
    o = outcome(marv_contact=marv, uav_contact=uav)
    assert marv_terms(o, W, STEP, LIMIT, B)["collision"] == (-W.collision if marv else 0.0)
    assert uav_terms(o, UW)["collision"] == (-UW.collision if uav else 0.0)
    assert reward_terms(o, W, STEP, LIMIT, B)["collision"] == \
        (-W.collision if marv or uav else 0.0)


@pytest.mark.parametrize("d, measure", [(0.05, 0.25), (0.1, 1.0), (0.15, 2.25), (0.2, 4.0),
                                        (1.0, ERROR_CAP)])
def test_the_formation_error_costs_its_squared_scale_up_to_the_cap(d, measure):
    assert FORMATION_SCALE == 0.1
    o = outcome(uav_formation_error=d)
    assert uav_terms(o, UW)["formation"] == pytest.approx(-UW.formation * measure)
    assert reward_terms(o, W, STEP, LIMIT, B)["formation"] == pytest.approx(-W.formation * measure)
    assert "formation" not in marv_terms(o, W, STEP, LIMIT, B)


def test_the_single_agent_terms_are_the_marv_terms_and_the_formation():
    o = outcome(progress=0.01, path_error=0.3, max_gamma=0.4, tractor_effort=0.1,
                status=RunStatus.JACKKNIFE, uav_formation_error=0.05)
    marv, single = marv_terms(o, W, STEP, LIMIT, B), reward_terms(o, W, STEP, LIMIT, B)
    assert list(single) == list(TERMS)  # the documented terms, in their order
    assert set(single) == {*marv, "formation"}
    for k in ("progress", "path_error", "hitch_margin", "jackknife"):
        assert single[k] == marv[k]


@pytest.mark.parametrize("weights", [RewardWeights, UavRewardWeights])
@pytest.mark.parametrize("bad", [-1.0, -1e-9, math.nan, math.inf, "1", None])
def test_a_weight_must_be_a_finite_number_at_least_zero(weights, bad):
    name = dataclasses.fields(weights)[-1].name
    with pytest.raises(ValueError, match=rf"reward weight {name} = .*: must be a finite number "
                                         r">= 0"):
        weights(**{name: bad})


@pytest.mark.parametrize("weights", [RewardWeights, UavRewardWeights])
def test_zero_and_integer_weights_are_allowed(weights):
    for f in dataclasses.fields(weights):
        assert getattr(weights(**{f.name: 0}), f.name) == 0
        assert getattr(weights(**{f.name: 3}), f.name) == 3


# --- the stall term: what the bounded terms can cost over the window and the steps left --


def test_the_step_cost_bound_is_each_bounded_term_at_its_most():
    # marv: path_error 3 x 4, hitch_margin 5 x 1, effort 7 x 2 (the tractor's bound)
    assert step_cost_bound(W, B, uav=False) == pytest.approx(3 * 4 + 5 + 7 * 2)
    # single agent: and the UAV's effort 7 x 4 and formation 17 x 4
    assert step_cost_bound(W, B, uav=True) == pytest.approx(31 + 7 * 4 + 17 * 4)


@pytest.mark.parametrize("uav, bound", [(False, 31.0), (True, 127.0)])
def test_the_stall_cost_covers_the_window_and_the_steps_left_and_the_window_progress(uav, bound):
    assert stall_cost(W, B, 5, uav) == pytest.approx((10 + 5) * bound + 2.0 * 1.5)
    assert stall_cost(W, B, 0, uav) == pytest.approx(10 * bound + 3.0)
    np.testing.assert_allclose(stall_cost(W, B, np.array([0, 5]), uav),
                               [10 * bound + 3.0, 15 * bound + 3.0])


def test_a_stall_costs_its_weight_times_the_stall_cost_once_and_nothing_otherwise():
    o = outcome(stalled=True, steps_left=5, status=RunStatus.STALLED)
    assert marv_terms(o, W, STEP, LIMIT, B)["stall"] == pytest.approx(-31.0 * (15 * 31 + 3))
    assert reward_terms(o, W, STEP, LIMIT, B)["stall"] == pytest.approx(-31.0 * (15 * 127 + 3))
    # the status alone is no stall: the term follows the checks' finding (stalled)
    quiet = outcome(status=RunStatus.STALLED, steps_left=5)
    assert marv_terms(quiet, W, STEP, LIMIT, B)["stall"] == 0.0
    assert reward_terms(quiet, W, STEP, LIMIT, B)["stall"] == 0.0
    # a stall that does not end the episode (run.stop_on) still pays
    going_on = outcome(stalled=True, steps_left=0)
    assert reward_terms(going_on, W, STEP, LIMIT, B)["stall"] == pytest.approx(-31.0 * 1273)
    assert "stall" not in uav_terms(o, UW)


def test_at_a_stall_weight_of_one_stopping_returns_no_more_than_going_on_at_worst():
    w = dataclasses.replace(W, stall=1.0)
    worst = outcome(path_error=9.0, max_gamma=LIMIT, tractor_effort=2.0, uav_effort=4.0,
                    uav_formation_error=9.0)
    for uav, terms in ((False, marv_terms), (True, reward_terms)):
        per_step = sum(terms(worst, w, STEP, LIMIT, B).values())
        assert per_step == pytest.approx(-step_cost_bound(w, B, uav))
        # stalling: at most the window's progress, then the stall step, 7 steps before the end
        stalled = w.progress * B.progress + \
            sum(terms(outcome(stalled=True, steps_left=7), w, STEP, LIMIT, B).values())
        going_on = (B.window + 7) * per_step  # no progress and every bounded term at its most
        assert stalled == pytest.approx(going_on)  # the bound is tight at weight 1


@pytest.mark.parametrize("ctrl_range, most", [
    (((-1.5, -6.0), (1.5, 6.0)), 2.0),        # symmetric: each command at most its half-width
    (((-1.0,), (3.0,)), 9.0 / 4.0),           # the far corner: 3 over a half-width of 2
    (((-4.0, 0.0), (0.0, 2.0)), 4.0 + 4.0),   # one-sided ranges: the corner is twice the half
])
def test_the_effort_bound_is_the_farthest_corner_of_each_range(ctrl_range, most):
    assert max_effort(ctrl_range) == pytest.approx(most)


def test_the_stall_bounds_take_the_judges_window_and_the_stalled_progress():
    sc = SimpleNamespace(run=SimpleNamespace(stall_fraction=0.1, stall_time=20.0),
                         controller=SimpleNamespace(sample_time=0.1))
    b = stall_bounds(sc, 200, ((-1.5, -6.0), (1.5, 6.0)), ((-1.0,), (3.0,)))
    assert b == StallBounds(200, pytest.approx(20.0), 2.0, 2.25)
