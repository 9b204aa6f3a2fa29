"""What an environment is given that it cannot use is refused naming the real fault."""

import pytest

pytest.importorskip("gymnasium")

from marv_mujoco.envs import MarvFormationEnv  # noqa: E402
from marv_mujoco.scenario import ScenarioError  # noqa: E402


def test_a_seed_out_of_range_is_named_not_blamed_on_the_randomisation():
    env = MarvFormationEnv(backend="kinematic")
    with pytest.raises(ScenarioError) as err:
        env.reset(seed=2**70)
    msg = str(err.value)
    assert "run.seed = 1180591620717411303424: must be an integer" in msg
    assert "draws of the randomisation" not in msg
    env.reset(seed=2**63 - 1)  # the largest seed a run takes


GOAL_NO_HEADING = """
[run]
name = "goal-back"
duration = 60.0
goal = [-4.0, 0.5]
[control]
path_speed = -0.15
[path]
kind = "polyline"
waypoints = [[-4.0, 0.0], [0.0, 0.0]]
[initial]
path_s = 4.0
"""


def test_the_batched_env_judges_a_goal_without_heading_as_the_single_env(tmp_path):
    # No obstacles (the batched reset built an array of shape (0,) for (0, 4)), and a
    # goal without run.goal_heading: judged on position only, as judge.goal_met does
    # (the batched judge subtracted None from the heading).
    import numpy as np

    from marv_mujoco.envs import MarvFormationVectorEnv, PaperPolicy

    path = tmp_path / "goal.toml"
    path.write_text(GOAL_NO_HEADING)
    env = MarvFormationEnv(scenario=str(path), backend="kinematic", action_mode="full")
    obs, _ = env.reset(seed=0)
    policy, actions = PaperPolicy(env), []
    for _ in range(600):
        actions.append(policy(obs))
        obs, _, done, cut, info = env.step(actions[-1])
        if done or cut:
            break
    assert info["status"] == "missed_goal", info["reason"]
    vec = MarvFormationVectorEnv(num_envs=1, scenario=str(path))
    vec.reset(seed=0)
    steps = 0
    for a in actions:
        _, _, done, _, vinfo = vec.step(np.asarray(a)[None, :])
        steps += 1
        if done[0]:
            break
    assert steps == len(actions) and vinfo["status"][0] == "missed_goal"


@pytest.mark.parametrize("kwargs, says", [
    ({"n_obstacles": 1.5}, "n_obstacles = 1.5 must be an integer in 0..1000"),
    ({"n_obstacles": 10**9}, "n_obstacles = 1000000000 must be an integer"),
    ({"n_obstacles": True}, "n_obstacles = True must be an integer"),
    ({"lookahead": -1.0}, "lookahead = -1.0 must be a tuple of finite arc lengths"),
    ({"lookahead": (float("inf"),)}, "lookahead = (inf,) must be a tuple"),
    ({"lookahead": ("a",)}, "lookahead = ('a',) must be a tuple"),
    ({"n_trailers": 0}, "n_trailers = 0 must be an integer >= 1"),
])
def test_an_observation_spec_outside_its_meaning_is_refused_naming_the_field(kwargs, says):
    # 1.5 obstacles made a float observation size; 10**9 a 4e9-float observation at
    # reset; a float lookahead a bare TypeError.
    from marv_mujoco.envs import ObservationSpec

    with pytest.raises(ValueError, match=r"^observation: ") as err:
        ObservationSpec(kwargs.pop("n_trailers", 2), **kwargs)
    assert says in str(err.value)
