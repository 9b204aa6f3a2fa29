"""The environments' reward terms from a hand-made step outcome: each term's value, scale, cap and sign."""

import dataclasses
import math

import pytest

from marv_mujoco.envs.reward import (
    ERROR_CAP,
    FORMATION_SCALE,
    PATH_ERROR_SCALE,
    RewardWeights,
    StepOutcome,
    UavRewardWeights,
    marv_terms,
    reward_terms,
    uav_terms,
)
from marv_mujoco.status import RunStatus

LIMIT = math.radians(95.0)
STEP = 0.015  # |V_e| T_s, m
W = RewardWeights(progress=2.0, path_error=3.0, hitch_margin=5.0, effort=7.0, jackknife=11.0,
                  collision=13.0, formation=17.0)
UW = UavRewardWeights(formation=19.0, effort=23.0, collision=29.0)


def outcome(**kw):
    base = dict(progress=0.0, path_error=0.0, max_gamma=0.0, tractor_effort=0.0,
                uav_effort=0.0, status=None, marv_contact=False, uav_contact=False,
                uav_formation_error=0.0)
    return StepOutcome(**{**base, **kw})


def test_a_quiet_step_on_the_path_earns_nothing_and_costs_nothing():
    assert set(marv_terms(outcome(), W, STEP, LIMIT).values()) == {0.0}
    assert set(uav_terms(outcome(), UW).values()) == {0.0}
    assert set(reward_terms(outcome(), W, STEP, LIMIT).values()) == {0.0}


@pytest.mark.parametrize("progress", [STEP, 0.5 * STEP, -STEP])
def test_progress_is_weighted_per_step_length(progress):
    got = marv_terms(outcome(progress=progress), W, STEP, LIMIT)["progress"]
    assert got == pytest.approx(W.progress * progress / STEP)


@pytest.mark.parametrize("e, measure", [(0.25, 0.25), (0.5, 1.0), (0.9, 3.24), (1.0, 4.0),
                                        (3.0, ERROR_CAP)])
def test_the_path_error_costs_its_squared_scale_up_to_the_cap(e, measure):
    assert PATH_ERROR_SCALE == 0.5 and ERROR_CAP == 4.0
    got = marv_terms(outcome(path_error=e), W, STEP, LIMIT)["path_error"]
    assert got == pytest.approx(-W.path_error * measure)


@pytest.mark.parametrize("gamma", [0.0, 0.5 * LIMIT, LIMIT, 1.2 * LIMIT])
def test_the_hitch_margin_costs_the_squared_share_of_the_jackknife_limit(gamma):
    got = marv_terms(outcome(max_gamma=gamma), W, STEP, LIMIT)["hitch_margin"]
    assert got == pytest.approx(-W.hitch_margin * (gamma / LIMIT) ** 2)


def test_the_marv_pays_its_own_effort_and_the_single_agent_reward_both_robots():
    o = outcome(tractor_effort=0.3, uav_effort=0.2)
    assert marv_terms(o, W, STEP, LIMIT)["effort"] == pytest.approx(-W.effort * 0.3)
    assert uav_terms(o, UW)["effort"] == pytest.approx(-UW.effort * 0.2)
    assert reward_terms(o, W, STEP, LIMIT)["effort"] == pytest.approx(-W.effort * 0.5)


@pytest.mark.parametrize("status", [s for s in RunStatus])
def test_only_a_jackknife_costs_the_jackknife_term(status):
    terms = marv_terms(outcome(status=status), W, STEP, LIMIT)
    assert terms["jackknife"] == (-W.jackknife if status is RunStatus.JACKKNIFE else 0.0)
    assert reward_terms(outcome(status=status), W, STEP, LIMIT)["jackknife"] == \
        terms["jackknife"]


@pytest.mark.parametrize("marv, uav", [(False, False), (True, False), (False, True),
                                       (True, True)])
def test_contacts_cost_each_agent_its_own_and_the_single_agent_either(marv, uav):
    o = outcome(marv_contact=marv, uav_contact=uav)
    assert marv_terms(o, W, STEP, LIMIT)["collision"] == (-W.collision if marv else 0.0)
    assert uav_terms(o, UW)["collision"] == (-UW.collision if uav else 0.0)
    assert reward_terms(o, W, STEP, LIMIT)["collision"] == \
        (-W.collision if marv or uav else 0.0)


@pytest.mark.parametrize("d, measure", [(0.05, 0.25), (0.1, 1.0), (0.15, 2.25), (0.2, 4.0),
                                        (1.0, ERROR_CAP)])
def test_the_formation_error_costs_its_squared_scale_up_to_the_cap(d, measure):
    assert FORMATION_SCALE == 0.1
    o = outcome(uav_formation_error=d)
    assert uav_terms(o, UW)["formation"] == pytest.approx(-UW.formation * measure)
    assert reward_terms(o, W, STEP, LIMIT)["formation"] == pytest.approx(-W.formation * measure)
    assert "formation" not in marv_terms(o, W, STEP, LIMIT)


def test_the_single_agent_terms_are_the_marv_terms_and_the_formation():
    o = outcome(progress=0.01, path_error=0.3, max_gamma=0.4, tractor_effort=0.1,
                status=RunStatus.JACKKNIFE, uav_formation_error=0.05)
    marv, single = marv_terms(o, W, STEP, LIMIT), reward_terms(o, W, STEP, LIMIT)
    assert list(single) == [*marv, "formation"]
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
