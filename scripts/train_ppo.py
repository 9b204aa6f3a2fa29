"""Train PPO (Stable-Baselines3) on the batched kinematic environment, then compare with the paper.

Usage: python scripts/train_ppo.py [--timesteps 1000000] [--envs 64] [--seed 0] [--out runs/ppo]

Needs the ``rl`` extra (``pip install -e '.[rl]'``; Stable-Baselines3 brings
PyTorch). It trains in the ``"full"`` action mode (tractor and UAV commands
within +-POLICY_BOX, rescaled to [-1, 1]) on ``paper-circle`` with the start
and the obstacles drawn at every reset, normalising observations and rewards,
and then drives
the nominal ``paper-circle`` once with the trained policy and once with
``PaperPolicy``, on the kinematic backend, and writes both outcomes to
OUT/ppo.json (and the policy to OUT/ppo.zip, its observation normalisation to
OUT/vecnormalize.pkl).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

from marv_mujoco.envs import MarvFormationEnv, PaperPolicy, Randomisation
from marv_mujoco.envs.vector import MarvFormationVectorEnv

# The policy's [-1, 1] maps onto this box, about twice the paper's largest commands on
# paper-circle (0.23 m/s, 0.54 rad/s; UAV 0.37, 0.25, 0.001, 0.11): the actuators'
# ranges (1.5 m/s, 6 rad/s, 2) are so wide that random commands fold the chain at once.
POLICY_BOX = np.array([0.4, 1.0, 0.6, 0.6, 0.3, 0.3])
TRAIN_RANDOMISATION = Randomisation(obstacle_shift=0.3, lateral_offset=(-0.1, 0.1),
                                    heading_offset=(-0.15, 0.15))


class BatchVecEnv(VecEnv):
    """Stable-Baselines3's VecEnv over ``MarvFormationVectorEnv``.

    SB3 resets an ended row within the same step and keeps the last
    observation in ``terminal_observation``; the batch resets ended rows with
    its ``reset_mask``. Actions in [-1, 1] are mapped onto +-POLICY_BOX.
    """

    def __init__(self, venv: MarvFormationVectorEnv):
        import gymnasium as gym
        self.venv = venv
        self._mid, self._half = np.zeros(6), POLICY_BOX
        box = gym.spaces.Box(-1.0, 1.0, POLICY_BOX.shape, np.float32)
        obs_space = gym.spaces.Box(-np.inf, np.inf, venv.single_observation_space.shape,
                                   np.float32)
        super().__init__(venv.num_envs, obs_space, box)
        self._actions = None
        self._seed = None

    def reset(self):
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        return obs.astype(np.float32)

    def step_async(self, actions):
        self._actions = self._mid + self._half * np.clip(actions, -1.0, 1.0)

    def step_wait(self):
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        done = term | trunc
        infos = [{} for _ in range(self.num_envs)]
        if done.any():
            for i in np.nonzero(done)[0]:
                infos[i] = {"terminal_observation": obs[i].astype(np.float32),
                            "TimeLimit.truncated": bool(trunc[i] and not term[i]),
                            "status": info["status"][i]}
            obs, _ = self.venv.reset(options={"reset_mask": done})
        return obs.astype(np.float32), rew.astype(np.float32), done, infos

    def seed(self, seed=None):
        self._seed = seed
        return [seed]

    def close(self):
        pass

    def get_attr(self, name, indices=None):
        return [getattr(self.venv, name)] * self.num_envs

    def set_attr(self, name, value, indices=None):
        setattr(self.venv, name, value)

    def env_method(self, name, *args, indices=None, **kwargs):
        return [getattr(self.venv, name)(*args, **kwargs)] * self.num_envs

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * self.num_envs


def episode(policy) -> dict:
    """One nominal paper-circle episode on the kinematic backend, driven by policy(env, obs)."""
    env = MarvFormationEnv("paper-circle", backend="kinematic")
    obs, _ = env.reset(seed=0)
    total, n, errs, gam = 0.0, 0, [], 0.0
    while True:
        obs, r, term, trunc, info = env.step(policy(env, obs))
        total += r
        n += 1
        errs.append(info["path_error"])
        gam = max(gam, env.outcome.max_gamma)
        if term or trunc:
            break
    laps = env.plant.judge.last_progress() / env.plant.config.path.length
    return {"status": info["status"], "reason": info["reason"], "steps": n,
            "return": total, "laps": float(laps), "path_error_rms_m": float(np.sqrt(np.mean(
                np.square(errs)))), "max_abs_gamma_deg": math.degrees(gam)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--timesteps", type=int, default=1_000_000)
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/ppo")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    vec = BatchVecEnv(MarvFormationVectorEnv(args.envs, randomisation=TRAIN_RANDOMISATION))
    vec.seed(args.seed)
    norm = VecNormalize(VecMonitor(vec), gamma=0.99)  # the monitor logs episode returns
    # A small initial spread (std 0.22 of the half range): wide random commands fold
    # the chain within half a second, and nothing is learnt from 5-step episodes.
    model = PPO("MlpPolicy", norm, n_steps=128, batch_size=2048, n_epochs=5, gamma=0.99,
                gae_lambda=0.95, learning_rate=3e-4, ent_coef=0.0, seed=args.seed, verbose=1,
                policy_kwargs={"log_std_init": -1.5}, device="cpu")
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    train_s = time.perf_counter() - t0
    model.save(out / "ppo.zip")
    norm.save(str(out / "vecnormalize.pkl"))  # the observation statistics the policy needs
    norm.training = False

    low_mid, half = vec._mid, vec._half

    def ppo(env, obs):
        o = norm.normalize_obs(obs[None].astype(np.float32))
        a, _ = model.predict(o, deterministic=True)
        return np.clip(low_mid + half * np.clip(a[0], -1, 1), env.action_space.low,
                       env.action_space.high)

    paper = {}

    def paper_policy(env, obs):
        if "p" not in paper:
            paper["p"] = PaperPolicy(env)
        return paper["p"](obs)

    result = {"timesteps": args.timesteps, "envs": args.envs, "train_seconds": train_s,
              "ppo": episode(ppo), "paper": episode(paper_policy)}
    (out / "ppo.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
