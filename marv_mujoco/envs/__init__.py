"""Gymnasium and PettingZoo environments over the closed loop (the ``envs`` extra).

``import marv_mujoco.envs`` registers ``marv_mujoco/MarvFormation-v0``; its
vector entry point (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``)
is the batched kinematic environment. The classes: ``MarvFormationEnv`` (one
formation), ``MarvFormationVectorEnv`` (B of them on the kinematic backend),
``MarvUavParallelEnv`` (two agents, PettingZoo; ``parallel_env()`` and
``env()`` are PettingZoo's factories of its parallel and AEC forms).
"""

import gymnasium as gym

from .formation_env import ACTION_MODES, MarvFormationEnv, make_env
from .observation import ObservationSpec
from .parallel import MarvUavParallelEnv, env, parallel_env
from .policy import PaperPolicy
from .randomise import Randomisation
from .reward import RewardWeights, UavRewardWeights
from .vector import MarvFormationVectorEnv

ENV_ID = "marv_mujoco/MarvFormation-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="marv_mujoco.envs.formation_env:make_env",
                 vector_entry_point="marv_mujoco.envs.vector:MarvFormationVectorEnv")

__all__ = ["ACTION_MODES", "ENV_ID", "MarvFormationEnv", "MarvFormationVectorEnv",
           "MarvUavParallelEnv", "ObservationSpec", "PaperPolicy", "Randomisation",
           "RewardWeights", "UavRewardWeights", "env", "make_env", "parallel_env"]
