"""The paper's controller as a policy of ``MarvFormationEnv``, for baselines and checks."""

from __future__ import annotations

import numpy as np

from marv_mujoco.controllers import ControllerMemory, step


class PaperPolicy:
    """The paper's whole stack (``controllers.step``) giving the ``"full"`` action.

    The observation vector is relative to the PoI and loses the world pose
    that the paper's laws take, so the policy reads the measured state behind
    it (``env.unwrapped.measured_state``, the sensing layer's output: the
    same state the observation comes from). Its commands are clipped to the
    action space, which is the actuators' ctrlrange: the command links clip
    to the same range, so the executed commands are those of ``marv-sim run``.

    Args:
        env: a ``MarvFormationEnv`` (or a wrapper of one) in ``"full"`` mode.
    """

    def __init__(self, env):
        base = env.unwrapped
        if base.action_mode != "full":
            raise ValueError(f"PaperPolicy gives the 'full' action; the environment's mode is "
                             f"{base.action_mode!r}")
        self.env = base
        self._mem = None
        self._episode = None

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The action for the current step (the observation is not needed beyond its state)."""
        env = self.env
        if env.elapsed_steps == 0 or self._episode is not env.plant:
            self._mem = ControllerMemory(path_s=env.scenario.initial.path_s)
            self._episode = env.plant
        out = step(env.measured_state, self._mem, env.plant.config)
        self._mem = out.memory
        sp = env.action_space
        return np.clip(np.concatenate([out.commands.tractor, out.commands.uav]), sp.low, sp.high)
