"""``MarvUavParallelEnv``: the formation as two agents, ``marv`` and ``uav`` (PettingZoo).

Both agents act every control period on one ``MarvFormationEnv`` in ``"full"``
mode: ``marv`` gives the tractor's (u_0ref, w_0ref), ``uav`` the Bebop's four
normalised body commands. Each sees its own blocks of the observation and
earns its own reward (``reward.marv_terms``, ``reward.uav_terms``). An
episode ends for both at once.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from .formation_env import MarvFormationEnv, checked_action
from .reward import RewardWeights, UavRewardWeights, marv_terms, uav_terms

MARV_BLOCKS = ("path_lateral_error", "heading_error", "gamma", "tractor_velocity",
               "heading_rates", "path_ahead", "obstacles")
UAV_BLOCKS = ("uav_position_error", "uav_velocity", "uav_yaw_error", "tractor_velocity",
              "heading_rates")


class MarvUavParallelEnv(ParallelEnv):
    """Two agents on one formation.

    Args:
        uav_reward: weights of the ``uav`` agent's terms (None: ``UavRewardWeights()``).
        **kwargs: ``MarvFormationEnv``'s (all but ``action_mode``; ``reward``
            weighs the ``marv`` agent's terms).
    """

    # render_fps is the instance's: one frame per control period of its scenario.
    metadata = {"name": "marv_uav_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, uav_reward: UavRewardWeights | None = None, **kwargs):
        if "action_mode" in kwargs:
            raise ValueError("the two-agent environment has its own actions; drop action_mode")
        self.possible_agents = ["marv", "uav"]
        self.env = MarvFormationEnv(action_mode="full", **kwargs)
        self.uav_reward = uav_reward or UavRewardWeights()
        self.marv_reward: RewardWeights = self.env.reward_weights
        self.render_mode = self.env.render_mode
        self.metadata = {**type(self).metadata, "render_fps": self.env.metadata["render_fps"]}
        sl = self.env.obs_spec.slices
        self._index = {"marv": np.concatenate([np.arange(sl[b].start, sl[b].stop)
                                               for b in MARV_BLOCKS]),
                       "uav": np.concatenate([np.arange(sl[b].start, sl[b].stop)
                                              for b in UAV_BLOCKS])}
        full = self.env.action_space
        self._obs_spaces = {a: spaces.Box(-np.inf, np.inf, (len(i),), np.float64)
                            for a, i in self._index.items()}
        self._act_spaces = {"marv": spaces.Box(full.low[:2], full.high[:2], dtype=np.float64),
                            "uav": spaces.Box(full.low[2:], full.high[2:], dtype=np.float64)}
        self.agents: list[str] = []

    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's observation: its blocks (``MARV_BLOCKS``, ``UAV_BLOCKS``) of the layout."""
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """``marv``: (u_0ref m/s, w_0ref rad/s); ``uav``: normalised body (vx, vy, vz, yaw rate)."""
        return self._act_spaces[agent]

    def _split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        return {a: obs[i].copy() for a, i in self._index.items()}

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode for both agents; returns (observations, infos)."""
        obs, info = self.env.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return self._split(obs), {a: dict(info) for a in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        """Both agents' actions for one control period.

        Raises:
            ValueError: an agent's action is missing, of the wrong shape, non-finite
                or outside its space, or an action names an agent that is not
                in the episode.
            RuntimeError: the episode has ended (call reset()).
        """
        a = self._check_actions(actions) if self.agents else np.zeros(6)  # ended: the env says so
        obs, _, term, trunc, info = self.env.step(a)
        o = self.env.outcome if info.get("reward_terms") else None
        terms = {"marv": {}, "uav": {}} if o is None else {
            "marv": marv_terms(o, self.marv_reward, self.env.step_length,
                               self.env.scenario.run.jackknife_limit, self.env._stall_bounds),
            "uav": uav_terms(o, self.uav_reward)}
        rewards = {ag: float(sum(terms[ag].values())) for ag in self.agents}
        infos = {ag: {**info, "reward_terms": terms[ag]} for ag in self.agents}
        out = (self._split(obs), rewards, {ag: term for ag in self.agents},
               {ag: trunc for ag in self.agents}, infos)
        if term or trunc:
            self.agents = []
        return out

    def _check_actions(self, actions) -> np.ndarray:
        """The full environment's action: every agent's, each checked against its own space."""
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict agent -> action, got "
                             f"{type(actions).__name__}")
        unknown = [repr(a) for a in actions if a not in self.agents]
        if unknown:
            raise ValueError(f"action for unknown agent(s) {', '.join(unknown)}: the agents are "
                             f"{', '.join(self.agents)}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for agent(s) {', '.join(missing)}")
        return np.concatenate([self._check_action(ag, actions[ag]) for ag in self.agents])

    def _check_action(self, agent: str, action) -> np.ndarray:
        """One agent's action, checked against its own space."""
        return checked_action(action, self._act_spaces[agent], f"{agent}'s action",
                              "its space takes")

    def render(self):
        """The current frame (``MarvFormationEnv.render``)."""
        return self.env.render()

    def close(self):
        """Free the renderer."""
        self.env.close()


def parallel_env(**kwargs) -> MarvUavParallelEnv:
    """PettingZoo's factory of the parallel form: ``MarvUavParallelEnv(**kwargs)``."""
    return MarvUavParallelEnv(**kwargs)


def env(**kwargs) -> AECEnv:
    """PettingZoo's factory of the agent-by-agent (AEC) form of ``parallel_env(**kwargs)``.

    ``marv`` acts first, then ``uav``; the formation steps once both have
    (``pettingzoo.utils.conversions.parallel_to_aec``).
    """
    return parallel_to_aec(parallel_env(**kwargs))
