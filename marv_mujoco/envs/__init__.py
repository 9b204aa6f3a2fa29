"""Gymnasium and PettingZoo environments over the closed loop (the ``envs`` extra).

``import marv_mujoco.envs`` registers ``marv_mujoco/MarvFormation-v0``; its
vector entry point (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``)
is the batched kinematic environment.
"""

import gymnasium as gym

from .formation_env import ACTION_MODES, MarvFormationEnv
from .observation import ObservationSpec
from .policy import PaperPolicy
from .randomise import Randomisation
from .reward import RewardWeights, UavRewardWeights

ENV_ID = "marv_mujoco/MarvFormation-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="marv_mujoco.envs.formation_env:make_env",
                 vector_entry_point="marv_mujoco.envs.vector:MarvFormationVectorEnv")

__all__ = ["ACTION_MODES", "ENV_ID", "MarvFormationEnv", "ObservationSpec", "PaperPolicy",
           "Randomisation", "RewardWeights", "UavRewardWeights"]
