"""``MarvFormationVectorEnv``: B kinematic-backend episodes stepped at once in numpy.

Each row is a ``MarvFormationEnv`` in ``"full"`` mode on the kinematic
backend, with the same seed and the same actions giving the same
observations, rewards and ends: the chain's kinematics and the identified
dynamics (``backends.kinematic_batch``), the path search, the observation,
the checks and the reward repeat the single environment's arithmetic on
arrays. Resets, which draw each row's scenario, run row by row.

The batch simulates ideal sensing and command links: a scenario or a
randomisation with sensing faults, command drops or actuator limits is
refused (step ``MarvFormationEnv`` under ``gymnasium.vector.SyncVectorEnv``
for those). Autoreset follows Gymnasium's default, the next step: the step
after a row's episode ends resets it and ignores its action.
"""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector.utils import batch_space

from marv_mujoco.backends.kinematic_batch import BatchKinematics
from marv_mujoco.controllers import ControllerConfig
from marv_mujoco.controllers.chain import hitch_angles_batch
from marv_mujoco.models import robots
from marv_mujoco.runner import make_backend
from marv_mujoco.scenario import Scenario
from marv_mujoco.status import RunStatus

from . import batch_judge as bj
from .formation_env import MarvFormationEnv
from .observation import BatchState, ObservationSpec, observe_batch
from .randomise import Randomisation, draw_scenario
from .reward import (
    ERROR_CAP,
    FORMATION_SCALE,
    PATH_ERROR_SCALE,
    TERMS,
    RewardWeights,
    stall_bounds,
    stall_cost,
)

# Rows of one batch: as a sweep's runs (sweep.spec.MAX_JOBS), refused beyond this before
# anything is allocated (each row holds its state, observation, stall record and a generator).
MAX_NUM_ENVS = 100_000
_STATUS = np.array(["", *(c.value for c in bj.CODES)], dtype=object)  # by code + 1


class MarvFormationVectorEnv(gym.vector.VectorEnv):
    """B rows of ``MarvFormationEnv(backend="kinematic", action_mode="full")``.

    Args:
        num_envs: B.
        scenario: a built-in name, a TOML path or a ``Scenario``.
        randomisation: what each row's reset draws (no sensing or link faults).
        reward: the reward's weights.
        observation: the observation's lookahead and obstacle count.
        backend: "kinematic" only (accepted for ``gymnasium.make_vec``).
        action_mode: "full" only.
        render_mode: None only.

    Raises:
        ValueError: num_envs outside [1, MAX_NUM_ENVS], or a scenario or randomisation the batch
            cannot simulate (sensing faults, command drops, actuator limits, a terrain).
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, scenario: str | os.PathLike | Scenario = "paper-circle",
                 randomisation: Randomisation | None = None, reward: RewardWeights | None = None,
                 observation: ObservationSpec | None = None, backend: str = "kinematic",
                 action_mode: str = "full", render_mode: str | None = None):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or \
                not 1 <= num_envs <= MAX_NUM_ENVS:
            raise ValueError(f"num_envs = {num_envs!r}: must be an integer in "
                             f"[1, {MAX_NUM_ENVS}]")
        num_envs = int(num_envs)
        if (backend, action_mode, render_mode) != ("kinematic", "full", None):
            raise ValueError(f"backend = {backend!r}, action_mode = {action_mode!r}, render_mode = "
                             f"{render_mode!r}: the batched environment is the kinematic backend "
                             "in 'full' mode without rendering; use "
                             "gymnasium.make_vec(..., vectorization_mode='sync' or 'async') "
                             "for the others")
        # One row's environment, never stepped: its scenario, spaces, layout and weights.
        self.template = MarvFormationEnv(scenario, backend="kinematic", action_mode="full",
                                       randomisation=randomisation, reward=reward,
                                       observation=observation)
        sc = self.template.base_scenario
        rnd = self.template.randomisation
        se = sc.sensing
        if se.active or se.command_drop_rate > 0 or se.obstacle_offsets or \
                se.obstacle_position_std > 0 or sc.limits.enabled or \
                rnd.position_std != (0.0, 0.0) or rnd.command_drop_rate != (0.0, 0.0):
            raise ValueError("the batched environment simulates ideal sensing and command links: "
                             "drop [sensing] faults (obstacle errors included), command "
                             "drops, [limits] and their "
                             "randomisation, or vectorise MarvFormationEnv with "
                             "gymnasium.vector.SyncVectorEnv")
        if not sc.terrain.flat:
            raise ValueError("the batched environment simulates the flat floor only: drop the "
                             "scenario's [terrain] table, or vectorise MarvFormationEnv (which "
                             "drives the kinematic backend on the terrain) with "
                             "gymnasium.vector.SyncVectorEnv")
        self.num_envs = B = num_envs
        self.render_mode = None
        self.single_observation_space = self.template.observation_space
        self.single_action_space = self.template.action_space
        self.observation_space = batch_space(self.single_observation_space, B)
        self.action_space = batch_space(self.single_action_space, B)
        c = sc.controller
        self.kin = BatchKinematics(c.geometry, c.pioneer, c.bebop, sc.run.dt)
        # The path and gains; each row's obstacles are its own (``self.obstacles``).
        self.config = ControllerConfig(c, sc.path_geometry, (),
                                       robots.chain_hull(c.geometry.n_trailers))
        self.sample_time = c.sample_time
        self.n_steps = int(round(sc.run.duration / c.sample_time))
        self.judge = bj.BatchJudge(sc, self.n_steps, B)
        self._stall_bounds = stall_bounds(sc, self.judge.window, self.template._tractor_range,
                                          self.template._uav_range)
        self._low, self._high = self.single_action_space.low, self.single_action_space.high
        self._tractor_half = 0.5 * (self._high[:2] - self._low[:2])
        self._uav_half = 0.5 * (self._high[2:] - self._low[2:])
        self._rngs: list[np.random.Generator | None] = [None] * B
        M = len(sc.obstacles)
        self.X = np.zeros((B, self.kin.layout.size))
        self.t = np.zeros(B)
        self.obstacles = np.zeros((B, M, 4))
        self.hint = np.zeros(B)
        self.truth_hint = np.zeros(B)
        self.elapsed = np.zeros(B, int)
        self.obs = np.zeros((B, self.template.obs_spec.size))
        self._autoreset = np.zeros(B, bool)
        self._path_s = np.zeros(B)
        self._path_error = np.zeros(B)
        self._bodies = None
        self._started = False

    # -- resets ---------------------------------------------------------------
    def _reset_row(self, i: int, seed: int | None) -> None:
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        rng = self._rngs[i]
        run_seed = int(seed) if seed is not None else int(rng.integers(2**31))
        base = self.template.base_scenario
        sc, _ = draw_scenario(self.template.randomisation, rng, base, run_seed)
        be = make_backend(sc)
        self._bodies = be.bodies
        self.X[i] = be.x
        self.t[i] = 0.0
        # reshape: a scenario without obstacles gives (0, 4), not the list's (0,)
        self.obstacles[i] = np.array([(o.x, o.y, o.radius, o.height) for o in sc.obstacles],
                                     float).reshape(-1, 4)
        self.hint[i] = self.truth_hint[i] = sc.initial.path_s
        self.elapsed[i] = 0
        self.judge.reset_rows(np.array([i]), np.array([sc.initial.path_s]))

    def _state(self, X: np.ndarray) -> tuple[BatchState, np.ndarray]:
        k = self.kin.layout.uav
        axles = self.kin.axles(X)
        px, py = self.kin.poi(X, axles)
        st = BatchState(X[:, 0], X[:, 1], X[:, self.kin.layout.psi], X[:, k - 2], X[:, k - 1],
                        self.kin.rates(X), np.stack([px, py], axis=1), X[:, k:k + 3],
                        X[:, k + 4:k + 7], X[:, k + 3])
        return st, axles

    def _observe_and_judge(self, rows: np.ndarray, sel, commands: np.ndarray):
        """Observe rows (``sel`` indexes them: rows or a slice of all) and make their check.

        ``commands`` (R, 6) are what the rows asked for (zeros at a reset, as the
        single environment's first check).

        Returns:
            (states, observations, path_s, path_error, MARV contact, UAV contact,
            verdict code, status code) of the rows.
        """
        X = self.X[sel]
        st, axles = self._state(X)
        obs, s = observe_batch(st, self.config, self.obstacles[sel, :, :3],
                               self.template.obs_spec, self.hint[sel])
        self.obs[sel], self.hint[sel] = obs, s
        path_s, err = self._truth(sel, st)
        marv, uav = self.kin.contacts(X, self._bodies, self.obstacles[sel], axles)
        code, final = self.judge.check(rows, st.psi, st.poi, path_s, err, commands, marv | uav,
                                       st.uav_pos[:, 2],
                                       tractor=np.stack([st.x0, st.y0], axis=1))
        return st, obs, path_s, err, marv, uav, code, final

    def _begin(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Observe and judge freshly reset rows (``MarvFormationEnv.reset``'s first check)."""
        _, _, path_s, err, _, _, code, _ = self._observe_and_judge(rows, rows,
                                                                   np.zeros((len(rows), 6)))
        if np.any(code != bj.NONE):
            i = int(rows[np.argmax(code != bj.NONE)])
            what = bj.CODES[int(code[code != bj.NONE][0])].value
            raise RuntimeError(f"environment {i} starts failed ({what}): narrow the "
                               "randomisation")
        return path_s, err

    def _truth(self, rows, st: BatchState) -> tuple[np.ndarray, np.ndarray]:
        """The true reference element's arc length and path error (``runner._Truth``).

        The element is the PoI reversing and the tractor's axle midpoint driving
        forward (``maneuver.reference_point``; one path, so V_e's sign decides).
        """
        if self.template.base_scenario.controller.path_speed > 0:
            x, y = st.x0, st.y0
        else:
            x, y = st.poi[:, 0], st.poi[:, 1]
        cp = self.config.path.closest_batch(x, y, self.truth_hint[rows])
        self.truth_hint[rows] = cp.s
        return cp.s, np.hypot(cp.x - x, cp.y - y)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        """Reset every row, or those of ``options["reset_mask"]`` (as ``SyncVectorEnv``).

        Args:
            seed: s gives row i the seed s + i; a list gives each row its own;
                None continues each row's generator.
            options: ``{"reset_mask": (B,) bool}`` resets only the rows set
                (the others keep their episodes).

        Returns:
            ((B, D) observations, infos with per-row arrays ``t``, ``path_s``,
            ``path_error``).
        """
        B = self.num_envs
        seeds = [None] * B if seed is None else [seed + i for i in range(B)] \
            if isinstance(seed, int) else list(seed)
        if len(seeds) != B:
            raise ValueError(f"{len(seeds)} seeds for {B} environments")
        mask = np.ones(B, bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (B,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a ({B},) bool array with a "
                                 f"True, got {options['reset_mask']!r}")
            if not self._started and not mask.all():
                raise ValueError("the first reset must reset every environment")
        rows = np.nonzero(mask)[0]
        for i in rows:
            self._reset_row(int(i), seeds[i])
        self._path_s[rows], self._path_error[rows] = self._begin(rows)
        self._autoreset[rows] = False
        self._started = True
        return self.obs.copy(), {"t": self.t.copy(), "path_s": self._path_s.copy(),
                                 "path_error": self._path_error.copy()}

    # -- steps ----------------------------------------------------------------
    def _check_actions(self, actions) -> np.ndarray:
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"actions are not numeric: {exc}") from None
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions of shape {a.shape}: expected {self.action_space.shape}")
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"action of environment {i}, {a[i].tolist()}, is not finite")
        out = (a < self._low) | (a > self._high)
        if out.any():
            i, j = np.argwhere(out)[0]
            raise ValueError(f"action[{i}][{j}] = {a[i, j]:g} is outside [{self._low[j]:g}, "
                             f"{self._high[j]:g}]")
        return a

    def step(self, actions):
        """One control period of every row (rows that ended last step are reset instead).

        Returns:
            (observations (B, D), rewards (B,), terminations (B,), truncations (B,),
            infos): infos holds per-row arrays ``status`` ("" while a row goes on),
            ``t``, ``path_s``, ``path_error`` and ``reward_terms`` (name -> (B,)).

        Raises:
            ValueError: an action of the wrong shape, non-finite or outside the space.
            RuntimeError: reset() was not called.
        """
        if not self._started:
            raise RuntimeError("call reset() first")
        a = self._check_actions(actions)
        B = self.num_envs
        reset = np.nonzero(self._autoreset)[0]
        for i in reset:
            self._reset_row(int(i), None)
        C = np.clip(a, self._low, self._high)  # the links' ctrlrange, as in the single env
        X, ok = self.kin.advance(self.X, C, self.sample_time)
        live = ~self._autoreset & ok
        diverged = ~self._autoreset & ~ok
        self.X[live] = X[live]
        self.t[live] += self.sample_time
        self.elapsed[live] += 1
        rewards = np.zeros(B)
        term = diverged.copy()
        trunc = np.zeros(B, bool)
        status = np.full(B, "", dtype=object)
        status[diverged] = RunStatus.DIVERGED.value
        self.obs[diverged] = np.nan_to_num(self.obs[diverged])
        terms = {n: np.zeros(B) for n in TERMS}
        path_s, err = np.zeros(B), np.zeros(B)
        if len(reset):
            path_s[reset], err[reset] = self._begin(reset)
        rows = np.nonzero(live)[0]
        if len(rows):
            path_s[rows], err[rows] = self._live_step(rows, C, rewards, term, trunc, status, terms)
        self._autoreset = term | trunc
        keep = ~diverged
        self._path_s[keep], self._path_error[keep] = path_s[keep], err[keep]
        infos = {"status": status, "t": self.t.copy(), "path_s": path_s, "path_error": err,
                 "reward_terms": terms}
        return self.obs.copy(), rewards, term, trunc, infos

    def _live_step(self, rows, C, rewards, term, trunc, status, terms):
        # All rows live is the common case: views instead of fancy-indexed copies.
        sel = slice(None) if len(rows) == self.num_envs else rows
        before = self.judge.last_progress(rows)
        first_before = self.judge.first[rows]
        st, obs, path_s, err, marv, uav, code, final = self._observe_and_judge(rows, sel, C[sel])
        progress = self.judge.last_progress(rows) - before
        w = self.template.reward_weights
        sc = self.template.base_scenario
        gamma = np.abs(hitch_angles_batch(st.psi)).max(axis=1)
        c = C[sel]
        e = obs[:, self.template.obs_spec.slices["uav_position_error"]]
        d = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1] + e[:, 2] * e[:, 2])
        effort = np.sum((c[:, :2] / self._tractor_half) ** 2, axis=1) + \
            np.sum((c[:, 2:] / self._uav_half) ** 2, axis=1)
        t = {"progress": w.progress * progress / self.template.step_length,
             "path_error": -w.path_error * np.minimum((err / PATH_ERROR_SCALE) ** 2, ERROR_CAP),
             "hitch_margin": -w.hitch_margin * (gamma / sc.run.jackknife_limit) ** 2,
             "effort": -w.effort * effort,
             "jackknife": np.where(code == bj.JACKKNIFE, -w.jackknife, 0.0),
             "collision": np.where(marv | uav, -w.collision, 0.0),
             "formation": -w.formation * np.minimum((d / FORMATION_SCALE) ** 2, ERROR_CAP)}
        # A stall that ends the row, or the first failure of a row that goes on.
        stalled = (code == bj.STALLED) | ((first_before == bj.NONE) &
                                          (self.judge.first[rows] == bj.STALLED))
        t["stall"] = np.where(stalled, -w.stall * stall_cost(
            w, self._stall_bounds, self.n_steps - self.elapsed[sel], True), 0.0)
        total = np.zeros(len(rows))
        for name, v in t.items():
            terms[name][sel] = v
            total = total + v
        rewards[sel] = total
        ended = code != bj.NONE
        term[sel] = ended
        tr = ~ended & (self.elapsed[sel] >= self.n_steps)
        trunc[sel] = tr
        fin = np.where(ended, final, np.where(tr, self.judge.final(rows), bj.NONE))
        status[sel] = _STATUS[fin + 1]
        return path_s, err
