"""``MarvFormationEnv``: the closed loop of ``marv-sim run`` as a Gymnasium environment.

One ``step`` is one control period T_s: the action becomes the robots'
commands, they pass the command links (drops, actuator limits, ctrlranges),
the backend advances T_s, the sensing layer measures, and the run's own
checks (``judge``) decide whether the episode ends. The plant is the runner's
(``runner.Plant``), so an episode senses, transmits and judges exactly as a
run does.
"""

from __future__ import annotations

import dataclasses
import math
import os

import gymnasium as gym
import numpy as np

from marv_mujoco.backends import BACKENDS, BackendDivergedError
from marv_mujoco.controllers import ControllerMemory, chain, step
from marv_mujoco.controllers.state import Commands
from marv_mujoco.models import robots
from marv_mujoco.runner import Plant
from marv_mujoco.scenario import (
    Scenario,
    ScenarioError,
    check_backend_support,
    load,
    with_run,
)
from marv_mujoco.status import RunStatus

from .observation import ObservationSpec, observe
from .randomise import Randomisation, draw_scenario, episode_scenario
from .reward import RewardWeights, StepOutcome, reward_terms, stall_bounds

ACTION_MODES = ("full", "tractor", "poi")
RENDER_MODES = ("rgb_array",)


def _box(low, high) -> gym.spaces.Box:
    return gym.spaces.Box(np.asarray(low, np.float64), np.asarray(high, np.float64),
                          dtype=np.float64)


def checked_action(action, space, name: str, takes: str, where: str = "") -> np.ndarray:
    """An action as float64, checked against a Box space, or one ValueError naming it.

    Args:
        action: what the agent gave.
        space: its ``gymnasium.spaces.Box``.
        name: what it is, for messages ("action", "uav's action").
        takes: what takes the space's shape, for the shape message.
        where: appended to the out-of-range message.

    Raises:
        ValueError: not numeric, of another shape, not finite, or outside the box.
    """
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} {action!r} is not numeric: {exc}") from None
    if a.shape != space.shape:
        raise ValueError(f"{name} of shape {a.shape}: {takes} {space.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} {a.tolist()} is not finite")
    out = (a < space.low) | (a > space.high)
    if np.any(out):
        i = int(np.argmax(out))
        raise ValueError(f"{name.replace('action', f'action[{i}]')} = {a[i]:g} is outside "
                         f"[{space.low[i]:g}, {space.high[i]:g}]{where}")
    return a


class MarvFormationEnv(gym.Env):
    """The MARV + UAV formation on a scenario's path, on either backend.

    Action modes (float64 boxes; an action outside its box raises ValueError):

    - ``"full"``: (u_0ref m/s, w_0ref rad/s, then the Bebop's normalised body
      commands vx, vy, vz, yaw rate), bounded by the actuators' ctrlranges.
    - ``"tractor"``: (u_0ref, w_0ref) within the Pioneer's ctrlrange; the UAV
      keeps the formation with the paper's laws (eqs. (9), (13), (34)), fed
      forward with the PoI velocity that the commanded tractor gives.
    - ``"poi"``: the PoI's velocity reference (along, across) in m/s, in the
      last trailer's frame (x along its heading), each within
      +-avoidance.max_speed_ratio |V_e|; the paper's inverse kinematics
      (eqs. (17)-(19)), transmission (eq. (5)), gain adjustment and dynamic
      compensation (eqs. (26)-(34)) do the rest, the UAV included.

    Args:
        scenario: a built-in name, a TOML path or a ``Scenario``.
        backend: "kinematic" or "mujoco"; None keeps the scenario's.
        action_mode: one of ``ACTION_MODES``.
        render_mode: None or "rgb_array".
        randomisation: what ``reset`` draws (None: nothing).
        reward: the reward's weights (None: ``RewardWeights()``).
        observation: the observation's lookahead and obstacle count (N is the
            scenario's).
        camera: "chase" or "overview", for ``render``.

    Raises:
        ValueError: an unknown action mode, backend or render mode.
        ScenarioError: an unknown scenario, or a randomisation range whose
            ends the scenario refuses (it names the key).
    """

    # render_fps is the instance's (``__init__``): one frame per control period.
    metadata = {"render_modes": list(RENDER_MODES)}

    def __init__(self, scenario: str | os.PathLike | Scenario = "paper-circle",
                 backend: str | None = None, action_mode: str = "full",
                 render_mode: str | None = None, randomisation: Randomisation | None = None,
                 reward: RewardWeights | None = None,
                 observation: ObservationSpec | None = None, camera: str = "chase"):
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode = {action_mode!r}: allowed {', '.join(ACTION_MODES)}")
        _check_render_mode(render_mode, RENDER_MODES)
        if camera not in ("chase", "overview"):
            raise ValueError(f"camera = {camera!r}: allowed chase, overview")
        sc = scenario if isinstance(scenario, Scenario) else load(os.fspath(scenario))
        if backend is not None:
            if backend not in BACKENDS:
                raise ValueError(f"backend = {backend!r}: allowed {', '.join(BACKENDS)}")
            sc = with_run(sc, "the environment's backend", backend=backend)
        self.base_scenario = sc
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / sc.controller.sample_time}
        self.action_mode = action_mode
        self.render_mode = render_mode
        self.randomisation = randomisation = randomisation or Randomisation()
        self.reward_weights = reward or RewardWeights()
        self.camera = camera
        self.obs_spec = observation or ObservationSpec(sc.controller.geometry.n_trailers)
        if self.obs_spec.n_trailers != sc.controller.geometry.n_trailers:
            raise ValueError(f"observation n_trailers = {self.obs_spec.n_trailers}: the "
                             f"scenario has {sc.controller.geometry.n_trailers}")
        if sc.perception.perceived:
            # The environments have no camera in the loop: they would avoid the oracle's list.
            raise ScenarioError(f"{sc.source}: perception.obstacles = \"perceived\": the "
                                "environments do not run perception; use \"oracle\" or "
                                "marv_mujoco.runner.simulate")
        boxes = [i for i, o in enumerate(sc.obstacles) if o.is_box]
        if boxes:
            # The observation and the batched contact check know discs only.
            raise ScenarioError(f"{sc.source}: obstacles[{boxes[0]}].shape = \"box\": the "
                                "environments (and the batched kinematic backend) take "
                                "cylinders only; use marv_mujoco.runner.simulate")
        if sc.controller_spec.kind != "paper" or sc.path.kind == "segments" or sc.path.planned:
            # The action replaces the paper stack's PoI velocity on one reversing path (a
            # planned one is planned by the runner only).
            raise ScenarioError(f"{sc.source}: controller.kind = {sc.controller_spec.kind!r}, "
                                f"path.kind = {sc.path.kind!r}: the environments drive the "
                                "paper's stack on one path; use marv_mujoco.runner.simulate")
        if randomisation.active and not sc.raw:
            raise ScenarioError("randomisation needs a scenario loaded from a file or a name "
                                "(its draws are validated as the file's settings)")
        for corner in randomisation.corners():  # refused here as a scenario file would be
            if corner:
                check_backend_support(episode_scenario(sc, corner, sc.run.seed))
        self._tractor_range = np.array(robots.pioneer().ctrl_range, float)
        self._uav_range = np.array(robots.bebop().ctrl_range, float)
        self.action_space = self._action_space(sc)
        n = self.obs_spec.size
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float64)
        self.plant: Plant | None = None
        self.scenario = sc
        self._renderer = None
        self._ended: str | None = "call reset() first"

    # -- spaces ---------------------------------------------------------------
    def _action_space(self, sc: Scenario) -> gym.spaces.Box:
        if self.action_mode == "full":
            return _box([*self._tractor_range[0], *self._uav_range[0]],
                        [*self._tractor_range[1], *self._uav_range[1]])
        if self.action_mode == "tractor":
            return _box(self._tractor_range[0], self._tractor_range[1])
        cap = sc.controller.avoidance.max_speed_ratio * abs(sc.controller.path_speed)
        return _box([-cap, -cap], [cap, cap])

    # -- episode --------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode.

        Args:
            seed: seeds the draws; the scenario's ``run.seed`` (sensing, link and
                wind streams) becomes this seed, or a draw when None.
            options: unused (accepted for the Gymnasium API).

        Returns:
            (observation, info).
        """
        super().reset(seed=seed)
        run_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31))
        self.scenario, settings = draw_scenario(self.randomisation, self.np_random,
                                                self.base_scenario, run_seed)
        self.plant = Plant(self.scenario)
        self._hint = self.scenario.initial.path_s
        self._mem = ControllerMemory(path_s=self.scenario.initial.path_s)
        self.elapsed_steps = 0
        self._ended = None
        self._stall_bounds = stall_bounds(self.scenario, self.plant.judge.window,
                                          self._tractor_range, self._uav_range)
        self._judge_first = None  # the judge's first failure, as last seen
        self.plant.sense()
        self._sense()
        verdict = self._judge(Commands(np.zeros(2), np.zeros(4)))
        if verdict is not None:  # the scenario starts in a failed state
            self._ended = verdict.reason
        drawn = {k: np.asarray(v, float) for k, v in settings.items()}
        return self._obs.copy(), self._info(verdict, {}, drawn)

    def _sense(self) -> None:
        """The observation of what the plant sensed last."""
        self.true_state, self.measured_state = self.plant.true_state, self.plant.measured
        self._obs, self._hint = observe(self.measured_state, self.plant.config, self.obs_spec,
                                        self._hint)

    def _judge(self, commands: Commands):
        p = self.plant
        verdict = p.check(commands)
        self._path_s, self._path_error, self._contacts = p.path_s, p.path_error, p.contacts
        return verdict

    def step(self, action):
        """Hold one action for T_s.

        Returns:
            (observation, reward, terminated, truncated, info); info has
            ``reward_terms``, ``status`` ("" while the episode goes on),
            ``reason``, ``t``, ``path_s`` and ``path_error`` (true, m) and the
            executed ``tractor_command`` and ``uav_command``.

        Raises:
            ValueError: an action of the wrong shape, non-finite or outside the
                action space.
            RuntimeError: the episode has ended (call reset()).
        """
        if self._ended is not None:
            raise RuntimeError(f"the episode has ended ({self._ended}); call reset()")
        a = self._check_action(action)
        commands = self._to_commands(a)
        p = self.plant
        before = p.judge.last_progress()
        try:
            act = p.step(commands)
            self.elapsed_steps += 1
            self._sense()
            if not np.all(np.isfinite(self._obs)):
                raise BackendDivergedError(f"non-finite observation at t = "
                                           f"{self.true_state.t:.1f} s")
        except BackendDivergedError as exc:
            self._ended = f"diverged: {exc}"
            info = {"status": RunStatus.DIVERGED.value, "reason": self._ended,
                    "reward_terms": {}}
            return np.nan_to_num(self._obs), 0.0, True, False, info
        verdict = self._judge(commands)
        err = self._obs[self.obs_spec.slices["uav_position_error"]]
        self.outcome = StepOutcome(
            progress=float(p.judge.last_progress() - before),
            path_error=self._path_error,
            max_gamma=max(abs(g) for g in chain.hitch_angles(self.true_state.marv.psi)),
            tractor_effort=_effort(act.commands.tractor, self._tractor_range),
            uav_effort=_effort(act.commands.uav, self._uav_range),
            status=None if verdict is None else verdict.status,
            marv_contact=any(c.vehicle == "marv" for c in self._contacts),
            uav_contact=any(c.vehicle == "uav" for c in self._contacts),
            uav_formation_error=math.sqrt(err[0] * err[0] + err[1] * err[1] + err[2] * err[2]))
        terms = self._reward_terms()
        terminated = verdict is not None
        truncated = not terminated and self.elapsed_steps >= p.n_steps
        if terminated:
            self._ended = verdict.reason
        info = self._info(verdict, terms, {}, act.commands)
        if truncated:
            status, self._ended = p.final()
            info.update(status=status.value, reason=self._ended)
        return self._obs.copy(), float(sum(terms.values())), terminated, truncated, info

    def _reward_terms(self) -> dict[str, float]:
        """The step's terms (``reward.reward_terms``), with the stall the checks found here.

        A stall is found where it ends the episode (``run.stop_on`` names it) or
        where the judge records it as the run's first failure and goes on.
        """
        first = self.plant.judge.first
        new_stall = first is not None and first is not self._judge_first and \
            first.status is RunStatus.STALLED
        self._judge_first = first
        stops = RunStatus.STALLED.value in self.scenario.run.stop_on
        stalled = new_stall or (stops and self.outcome.status is RunStatus.STALLED)
        self.outcome = dataclasses.replace(self.outcome, stalled=stalled,
                                           steps_left=self.plant.n_steps - self.elapsed_steps)
        return reward_terms(self.outcome, self.reward_weights, self.step_length,
                            self.scenario.run.jackknife_limit, self._stall_bounds)

    def _info(self, verdict, terms: dict, drawn: dict, executed: Commands | None = None) -> dict:
        info = {"status": "" if verdict is None else verdict.status.value,
                "reason": "" if verdict is None else verdict.reason,
                "reward_terms": terms, "t": float(self.true_state.t),
                "path_s": float(self._path_s), "path_error": float(self._path_error)}
        if executed is not None:
            info["tractor_command"] = np.array(executed.tractor, float)
            info["uav_command"] = np.array(executed.uav, float)
        if drawn:
            info["drawn"] = drawn
        return info

    @property
    def step_length(self) -> float:
        """|V_e| T_s, m: the arc length of one step at the path speed."""
        c = self.scenario.controller
        return abs(c.path_speed) * c.sample_time

    # -- actions --------------------------------------------------------------
    def _check_action(self, action) -> np.ndarray:
        return checked_action(action, self.action_space, "action",
                              f"the {self.action_mode!r} mode takes",
                              f" ({self.action_mode!r} mode)")

    def _to_commands(self, a: np.ndarray) -> Commands:
        if self.action_mode == "full":
            return Commands(a[:2].copy(), a[2:].copy())
        state, cfg = self.measured_state, self.plant.config
        psi = np.asarray(state.marv.psi, float)
        b = cfg.params.geometry.poi_offset
        if self.action_mode == "tractor":
            u, w = chain.forward_transmission(float(a[0]), float(a[1]),
                                              chain.hitch_angles(psi).tolist(),
                                              cfg.params.geometry)
            v = chain.poi_velocity(u[-1], w[-1], float(psi[-1]), b)
        else:
            c, s = math.cos(psi[-1]), math.sin(psi[-1])
            v = (c * a[0] - s * a[1], s * a[0] + c * a[1])
        out = step(state, self._mem, cfg, poi_velocity=v)
        self._mem = out.memory
        if self.action_mode == "tractor":
            return Commands(a.copy(), out.commands.uav)
        return out.commands

    # -- pickling -------------------------------------------------------------
    def __getstate__(self) -> dict:
        """The episode without the renderer's GL context (``render`` opens a new one)."""
        state = dict(self.__dict__)
        state["_renderer"] = None
        return state

    # -- rendering ------------------------------------------------------------
    def render(self):
        """The current frame (uint8 RGB, H x W x 3) from the video renderer, or None."""
        if self.render_mode is None:
            return None
        if self.plant is None:
            raise RuntimeError("call reset() before render()")
        from .render import EnvRenderer
        if self._renderer is None:
            self._renderer = EnvRenderer(self.base_scenario, self.camera)
        return self._renderer.frame(self)

    def close(self):
        """Free the renderer's GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _check_render_mode(render_mode, allowed: tuple[str, ...]) -> None:
    """Refuse a render mode outside ``allowed`` (None is always allowed) in one line."""
    if render_mode is not None and render_mode not in allowed:
        window = " (no window is offered: frames come from the off-screen video renderer)" \
            if render_mode == "human" else ""
        raise ValueError(f"render_mode = {render_mode!r}: allowed None, "
                         f"{', '.join(repr(m) for m in allowed)}{window}")


def make_env(render_mode: str | None = None, **kwargs) -> gym.Env:
    """``gymnasium.make``'s entry point for ``MarvFormationEnv``.

    Gymnasium wraps a class whose ``metadata["render_modes"]`` lacks "human"
    in ``HumanRendering`` (which needs pygame and a display) and passes it
    "rgb_array"; this function has no metadata, so the mode reaches it
    unchanged and "human" is refused when the environment is made.
    "rgb_array_list" keeps Gymnasium's meaning: the frames of an episode,
    collected by ``RenderCollection``.

    Args:
        render_mode: None, "rgb_array" or "rgb_array_list".
        **kwargs: ``MarvFormationEnv``'s.

    Raises:
        ValueError: any other render mode, "human" included.
    """
    _check_render_mode(render_mode, (*RENDER_MODES, "rgb_array_list"))
    if render_mode == "rgb_array_list":
        return gym.wrappers.RenderCollection(MarvFormationEnv(render_mode="rgb_array", **kwargs))
    return MarvFormationEnv(render_mode=render_mode, **kwargs)


def _effort(command, ctrl_range: np.ndarray) -> float:
    """Sum of squared commands, each as a fraction of its range's half-width."""
    total = 0.0
    for c, lo, hi in zip(command, ctrl_range[0], ctrl_range[1], strict=True):
        total += (float(c) / (0.5 * (hi - lo))) ** 2
    return total
