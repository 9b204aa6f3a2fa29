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
