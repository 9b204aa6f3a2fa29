"""One control period in one place: the runner and the environment drive runner.Plant alike."""

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.controllers.state import Commands
from marv_mujoco.runner import Plant, simulate


def short(duration=1.0):
    return scn.with_settings(scn.load("paper-circle"), {"run.backend": "kinematic",
                                                        "run.duration": duration}, "test")


def test_last_progress_is_the_progress_of_the_last_instant_judged():
    plant = Plant(short())
    assert plant.judge.last_progress() == 0.0  # nothing judged yet
    plant.sense()
    hold = Commands(np.array([-0.1, 0.0]), np.zeros(4))
    for k in range(5):
        assert plant.check(hold) is None
        assert plant.judge.last_progress() == plant.judge.progress[k]
        plant.step(hold)
    assert plant.judge.last_progress() > 0.0  # reversing along V_e < 0 is progress


def test_a_period_transmits_records_then_advances_and_senses():
    plant = Plant(short())
    plant.sense()
    t0 = plant.true_state.t
    seen = []
    act = plant.step(Commands(np.zeros(2), np.zeros(4)), lambda a: seen.append(
        (a, plant.true_state.t)))
    assert seen == [(act, t0)]  # recorded before the advance
    assert plant.true_state.t == pytest.approx(t0 + plant.sample_time)
    last = plant.true_state
    plant.step(Commands(np.zeros(2), np.zeros(4)), advance=False)
    assert plant.true_state is last  # the last instant: transmitted only


def test_the_environment_and_the_runner_end_a_full_run_with_one_reason():
    from marv_mujoco.envs.formation_env import MarvFormationEnv

    sc = short(1.0)
    env = MarvFormationEnv(sc, action_mode="poi")
    env.reset(seed=0)
    info, truncated = {}, False
    while not truncated:
        _obs, _r, terminated, truncated, info = env.step(np.array([-0.15, 0.0]))
        assert not terminated
    res = simulate(sc)
    assert info["reason"] == res.reason == "ran the full 1 s"


def test_the_states_the_plant_hands_out_are_read_only():
    sc = scn.with_settings(short(), {"sensing.position_std": 0.01}, "test")  # measured != true
    plant = Plant(sc)
    true_state, measured, _fresh = plant.sense()
    assert measured is not true_state
    for s in (true_state, measured):
        for a in (s.marv.psi, s.marv.psi_rate, s.uav.pos, s.uav.vel):
            with pytest.raises(ValueError, match="read-only"):
                a[0] = 0.0
