"""The Gymnasium and PettingZoo environments: the libraries' own checks, the run's physics."""

import dataclasses
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import parallel_api_test

import marv_mujoco.envs as envs
from marv_mujoco.controllers import ControllerMemory, chain, step
from marv_mujoco.envs import MarvFormationEnv, PaperPolicy, Randomisation, RewardWeights
from marv_mujoco.envs.parallel import MarvUavParallelEnv
from marv_mujoco.scenario import ScenarioError, load, with_settings

BACKENDS = ("kinematic", "mujoco")
STATE_KEYS = ("tractor_pose", "trailer_poses", "uav_pos", "uav_yaw", "tractor_velocity")


def _states_as_log(states, geometry):
    """The logged columns of a list of true SystemStates."""
    out = {k: [] for k in STATE_KEYS}
    for s in states:
        m = s.marv
        psi = np.asarray(m.psi, float)
        axles = chain.axle_positions(m.x0, m.y0, psi, geometry)
        out["tractor_pose"].append([m.x0, m.y0, psi[0]])
        out["trailer_poses"].append(np.column_stack([axles[1:], psi[1:]]))
        out["uav_pos"].append(s.uav.pos)
        out["uav_yaw"].append(s.uav.yaw)
        out["tractor_velocity"].append([m.u0, m.w0])
    return {k: np.asarray(v, float) for k, v in out.items()}


def _episode(env, policy, seed=0):
    obs, _ = env.reset(seed=seed)
    states, rewards, infos = [env.unwrapped.true_state], [], []
    while True:
        obs, r, term, trunc, info = env.step(policy(obs))
        states.append(env.unwrapped.true_state)
        rewards.append(r)
        infos.append(info)
        if term or trunc:
            return states, rewards, infos, term, trunc


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("mode", envs.ACTION_MODES)
@pytest.mark.slow
def test_gymnasium_env_checker_passes(backend, mode):
    with warnings.catch_warnings():
        # Its advice on unbounded observations and unnormalised actions is not a failure.
        warnings.simplefilter("ignore")
        check_env(MarvFormationEnv("paper-circle", backend=backend, action_mode=mode),
                  skip_render_check=True)


@pytest.mark.parametrize("backend", BACKENDS)
def test_pettingzoo_parallel_api_test_passes(backend):
    parallel_api_test(MarvUavParallelEnv(backend=backend), num_cycles=100)


def test_registered_id_makes_the_env():
    env = gym.make(envs.ENV_ID, backend="kinematic", action_mode="tractor")
    assert isinstance(env.unwrapped, MarvFormationEnv)
    assert env.action_space.shape == (2,)


@pytest.mark.parametrize("mode", ["human", "ansi"])
def test_make_refuses_a_render_mode_it_cannot_give(mode):
    # Gymnasium would wrap "human" in HumanRendering, and reset would then need pygame.
    with pytest.raises(ValueError, match=f"render_mode = '{mode}': allowed None, 'rgb_array', "
                                         "'rgb_array_list'"):
        gym.make(envs.ENV_ID, backend="kinematic", render_mode=mode)
    env = gym.make(envs.ENV_ID, backend="kinematic", render_mode="rgb_array_list")
    assert isinstance(env.unwrapped, MarvFormationEnv)
    assert env.unwrapped.render_mode == "rgb_array" and env.render_mode == "rgb_array_list"


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
def test_paper_policy_reproduces_the_run_bit_for_bit(backend, paper_run, paper_run_mujoco):
    sc, result = paper_run if backend == "kinematic" else paper_run_mujoco
    log = result.log.arrays()
    env = MarvFormationEnv("paper-circle", backend=backend)
    states, _, infos, term, trunc = _episode(env, PaperPolicy(env), seed=sc.run.seed)
    got = _states_as_log(states, sc.controller.geometry)
    assert len(states) == len(log["t"])
    for k in STATE_KEYS:
        np.testing.assert_array_equal(got[k], log[k], err_msg=k)
    assert (term, trunc) == (False, True)
    assert infos[-1]["status"] == result.status.value


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
def test_poi_mode_given_the_papers_velocity_reproduces_the_run(backend, paper_run,
                                                               paper_run_mujoco):
    """The PoI mode is the paper's stack below the avoided PoI velocity (eqs. 17-34)."""
    sc, result = paper_run if backend == "kinematic" else paper_run_mujoco
    env = MarvFormationEnv("paper-circle", backend=backend, action_mode="poi")
    mem = ControllerMemory(path_s=sc.initial.path_s)

    def paper_poi_velocity(_obs):
        nonlocal mem
        out = step(env.measured_state, mem, env.plant.config)
        mem = out.memory
        psi = env.measured_state.marv.psi[-1]
        c, s = math.cos(psi), math.sin(psi)
        v = out.poi_velocity_ref
        return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])  # trailer frame

    states, *_ = _episode(env, paper_poi_velocity, seed=sc.run.seed)
    got = _states_as_log(states, sc.controller.geometry)
    log = result.log.arrays()
    for k in STATE_KEYS:  # only the frame rotation's rounding separates them
        np.testing.assert_allclose(got[k], log[k], rtol=0, atol=1e-9, err_msg=k)


@pytest.mark.slow
def test_tractor_mode_executes_the_action_and_the_uav_keeps_the_formation(paper_run):
    sc, result = paper_run
    env = MarvFormationEnv("paper-circle", backend="kinematic", action_mode="tractor")
    mem = ControllerMemory(path_s=sc.initial.path_s)

    def paper_tractor(_obs):
        nonlocal mem
        out = step(env.measured_state, mem, env.plant.config)
        mem = out.memory
        return out.commands.tractor

    env.reset(seed=sc.run.seed)
    states, formation_error = [env.true_state], []
    for _ in range(env.plant.n_steps):
        env.step(paper_tractor(None))
        states.append(env.true_state)
        formation_error.append(env.outcome.uav_formation_error)
    got = _states_as_log(states, sc.controller.geometry)
    log = result.log.arrays()
    # The MARV gets the paper's commands: its trajectory is the run's.
    for k in ("tractor_pose", "trailer_poses", "tractor_velocity"):
        np.testing.assert_array_equal(got[k], log[k], err_msg=k)
    # The UAV, fed forward with the PoI velocity of that tractor command, holds
    # its formation point within 1.1 cm once settled (measured 1.01 cm; the
    # paper's own law, fed forward with the avoided PoI velocity, 4.5 cm).
    assert max(formation_error[200:]) < 0.011


def test_observation_layout_at_the_start_is_analytic():
    env = MarvFormationEnv("paper-circle", backend="kinematic")
    obs, _ = env.reset(seed=0)
    sl = env.obs_spec.slices
    assert obs.shape == (env.obs_spec.size,) == env.observation_space.shape
    assert sum(f.size for f in env.obs_spec.fields) == env.obs_spec.size
    # The PoI starts on the circle, the trailer along the reversed tangent, the UAV at its point.
    assert abs(obs[sl["path_lateral_error"]][0]) < 1e-9
    np.testing.assert_allclose(obs[sl["heading_error"]], [1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(obs[sl["uav_position_error"]], 0.0, atol=1e-9)
    # Path points ahead, mapped back to the world, lie on the 2 m circle, in order.
    s = env.true_state.marv
    psi = np.asarray(s.psi)
    px, py = chain.poi_of(s.x0, s.y0, psi, env.scenario.controller.geometry)
    h = psi[-1] + math.pi  # reversing: the travel frame faces backwards
    pts = obs[sl["path_ahead"]].reshape(-1, 2)
    world = np.column_stack([px + math.cos(h) * pts[:, 0] - math.sin(h) * pts[:, 1],
                             py + math.sin(h) * pts[:, 0] + math.cos(h) * pts[:, 1]])
    path = env.scenario.path
    np.testing.assert_allclose(np.hypot(*(world - path.center).T), path.radius, atol=1e-6)
    chords = np.hypot(*world.T - np.array([px, py])[:, None])
    for d, c in zip(env.obs_spec.lookahead, chords, strict=True):
        assert c == pytest.approx(2 * path.radius * math.sin(d / (2 * path.radius)), abs=1e-6)
    # Obstacles: nearest first, with their radii and the presence flag.
    ob = obs[sl["obstacles"]].reshape(-1, 4)
    assert np.all(ob[:, 3] == 1.0) and np.all(ob[:, 2] == 0.15)
    gaps = np.hypot(ob[:, 0], ob[:, 1]) - ob[:, 2]
    assert np.all(np.diff(gaps) >= 0)
    true_gaps = sorted(math.hypot(o.x - px, o.y - py) - o.radius for o in env.scenario.obstacles)
    np.testing.assert_allclose(gaps, true_gaps[:len(gaps)], atol=1e-12)


@pytest.mark.slow
def test_progress_term_is_one_per_step_at_the_path_speed():
    """Without obstacles the PoI settles to |V_e| along the path: one per step."""
    sc = dataclasses.replace(load("paper-circle"), obstacles=())
    env = MarvFormationEnv(sc, backend="kinematic")
    states, rewards, infos, *_ = _episode(env, PaperPolicy(env))
    late = [i["reward_terms"]["progress"] for i in infos[-500:]]
    assert np.mean(late) == pytest.approx(1.0, abs=5e-3)  # measured 0.9977
    # Progress is arc length of the PoI's angle about the circle's centre, clockwise
    # for V_e < 0, per |V_e| T_s.
    geom, path = sc.controller.geometry, sc.path
    poi = np.array([chain.poi_of(s.marv.x0, s.marv.y0, np.asarray(s.marv.psi), geom)
                    for s in states]) - path.center
    theta = np.unwrap(np.arctan2(poi[:, 1], poi[:, 0]))
    travelled = -path.radius * np.diff(theta) / env.step_length
    got = [i["reward_terms"]["progress"] for i in infos]
    np.testing.assert_allclose(got, travelled, rtol=0, atol=1e-9)
    for r, i in zip(rewards, infos, strict=True):
        assert r == pytest.approx(sum(i["reward_terms"].values()), abs=1e-12)


def test_jackknife_ends_the_episode_with_its_penalty():
    env = MarvFormationEnv("paper-circle", backend="kinematic", action_mode="tractor")
    env.reset(seed=0)
    for _ in range(2000):  # reversing while turning folds the chain
        obs, r, term, trunc, info = env.step(np.array([-0.3, 0.4]))
        if term or trunc:
            break
    assert term and info["status"] == "jackknife", info["reason"]
    assert info["reward_terms"]["jackknife"] == -env.reward_weights.jackknife
    gamma = obs[env.obs_spec.slices["gamma"]]
    assert np.max(np.abs(gamma)) > env.scenario.run.jackknife_limit
    with pytest.raises(RuntimeError, match="episode has ended.*jackknife"):
        env.step(np.zeros(2))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.slow
def test_same_seed_and_actions_give_the_same_episode(backend):
    rnd = Randomisation(obstacle_shift=0.2, lateral_offset=(-0.1, 0.1),
                        heading_offset=(-0.1, 0.1), position_std=(0.0, 0.005),
                        command_drop_rate=(0.0, 0.1))
    runs = []
    for _ in range(2):
        env = MarvFormationEnv("paper-circle", backend=backend, randomisation=rnd)
        env.action_space.seed(7)
        obs, info = env.reset(seed=3)
        rec = [obs, info]
        for _ in range(30):
            rec.extend(env.step(env.action_space.sample() * 0.2))
        runs.append(rec)
    for a, b in zip(*runs, strict=True):
        assert gym.utils.env_checker.data_equivalence(a, b), (a, b)
    env = MarvFormationEnv("paper-circle", backend=backend, randomisation=rnd)
    d3, d4 = env.reset(seed=3)[1]["drawn"], env.reset(seed=4)[1]["drawn"]
    assert not gym.utils.env_checker.data_equivalence(d3, d4)


def test_reset_draws_within_the_ranges():
    rnd = Randomisation(obstacle_shift=0.2, lateral_offset=(-0.1, 0.05), heading_offset=(0.0, 0.1))
    env = MarvFormationEnv("paper-circle", backend="kinematic", randomisation=rnd)
    base = env.base_scenario.obstacles
    sl = env.obs_spec.slices
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        sc = env.scenario
        assert sc.run.seed == seed
        assert -0.1 <= sc.initial.lateral_offset <= 0.05
        assert 0.0 <= sc.initial.heading_offset <= 0.1
        for o, o0 in zip(sc.obstacles, base, strict=True):
            assert math.hypot(o.x - o0.x, o.y - o0.y) <= 0.2
        # The drawn start, seen in the observation: the offset is to the left of
        # increasing s, so to the right of the reversing travel direction.
        assert obs[sl["path_lateral_error"]][0] == pytest.approx(-sc.initial.lateral_offset,
                                                                 abs=1e-9)
        h = sc.initial.heading_offset
        np.testing.assert_allclose(obs[sl["heading_error"]], [math.cos(h), math.sin(h)],
                                   atol=1e-9)


def test_bad_input_is_refused_with_a_clear_error():
    with pytest.raises(ValueError, match="action_mode = 'steer'.*full, tractor, poi"):
        MarvFormationEnv(action_mode="steer")
    with pytest.raises(ScenarioError, match="no-such-scenario"):
        MarvFormationEnv("no-such-scenario")
    with pytest.raises(ValueError, match="backend = 'bullet'"):
        MarvFormationEnv(backend="bullet")
    with pytest.raises(ValueError, match="render_mode = 'human'.*rgb_array"):
        MarvFormationEnv(render_mode="human")
    with pytest.raises(ValueError, match="randomisation lateral_offset = \\(0.1, -0.1\\)"):
        Randomisation(lateral_offset=(0.1, -0.1))
    with pytest.raises(ScenarioError, match="command_drop_rate"):
        MarvFormationEnv(randomisation=Randomisation(command_drop_rate=(0.0, 1.5)))
    with pytest.raises(ScenarioError, match="wind"):
        MarvFormationEnv(backend="kinematic", randomisation=Randomisation(wind_speed=(0.0, 2.0)))
    in_memory = dataclasses.replace(load("paper-circle"), raw={})
    with pytest.raises(ScenarioError, match="randomisation needs a scenario loaded"):
        MarvFormationEnv(in_memory, randomisation=Randomisation(obstacle_shift=0.1))
    env = MarvFormationEnv(backend="kinematic")
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(6))
    env.reset(seed=0)
    hi = env.action_space.high
    with pytest.raises(ValueError, match=r"action\[1\] = .* is outside"):
        env.step(np.array([0.0, hi[1] + 1e-9, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.array([np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    env.step(np.zeros(6))  # a refused action changed nothing
    assert env.elapsed_steps == 1


def test_a_nan_state_ends_the_episode_as_diverged():
    env = MarvFormationEnv(backend="kinematic")
    env.reset(seed=0)
    env.plant.backend.x[0] = float("nan")  # the plant blows up
    obs, r, term, trunc, info = env.step(np.zeros(6))
    assert term and not trunc and info["status"] == "diverged"
    assert np.all(np.isfinite(obs))
    with pytest.raises(RuntimeError, match="diverged"):
        env.step(np.zeros(6))


def test_a_non_finite_measurement_ends_the_episode_as_diverged():
    env = MarvFormationEnv(backend="kinematic")
    env.reset(seed=0)
    measure = env.plant.sensor.measure

    def broken(state):
        m, fresh = measure(state)
        marv = dataclasses.replace(m.marv, u0=float("inf"))
        return dataclasses.replace(m, marv=marv), fresh

    env.plant.sensor.measure = broken
    obs, r, term, trunc, info = env.step(np.zeros(6))
    assert term and info["status"] == "diverged" and "non-finite observation" in info["reason"]


def test_two_agent_rewards_split_the_terms():
    pz = MarvUavParallelEnv(backend="kinematic")
    obs, _ = pz.reset(seed=0)
    assert obs["marv"].shape == pz.observation_space("marv").shape
    acts = {"marv": np.array([-0.1, 0.0]), "uav": np.array([0.0, 0.0, 0.0, 0.0])}
    obs, rew, term, trunc, info = pz.step(acts)
    assert set(info["marv"]["reward_terms"]) == {"progress", "path_error", "hitch_margin",
                                                 "effort", "jackknife", "collision", "stall"}
    assert set(info["uav"]["reward_terms"]) == {"formation", "effort", "collision"}
    assert info["uav"]["reward_terms"]["effort"] == 0.0  # the UAV asked for nothing
    o = pz.env.outcome
    assert info["uav"]["reward_terms"]["formation"] == pytest.approx(
        -min((o.uav_formation_error / 0.1) ** 2, 4.0))
    assert rew["marv"] == pytest.approx(sum(info["marv"]["reward_terms"].values()))
    with pytest.raises(ValueError, match="no action for agent.*uav"):
        pz.step({"marv": acts["marv"]})


@pytest.mark.parametrize("actions, message", [
    ({"marv": [-0.1, 0.0, 0.0, 0.0], "uav": [0.0, 0.0]}, r"marv's action of shape \(4,\): its "
     r"space takes \(2,\)"),
    ({"marv": [-0.1, 0.0], "uav": [0.0] * 4, "ghost": [0.0]}, "unknown agent.*'ghost'"),
    ({"marv": [[-0.1], [0.0]], "uav": [0.0] * 4}, r"marv's action of shape \(2, 1\)"),
    ({"marv": [-0.1, 0.0], "uav": [0.0, 0.0, np.inf, 0.0]}, "uav's action .* not finite"),
    ({"marv": [-0.1, 0.0], "uav": [0.0, 0.0, 1e3, 0.0]}, r"uav's action\[2\] = 1000 is "
     "outside"),
    ({"marv": [-0.1, "x"], "uav": [0.0] * 4}, "marv's action .* not numeric"),
    ([[-0.1, 0.0], [0.0] * 4], "a dict agent -> action"),
])
def test_two_agent_env_checks_each_agents_action_against_its_space(actions, message):
    pz = MarvUavParallelEnv(backend="kinematic")
    pz.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        pz.step(actions)
    assert pz.env.elapsed_steps == 0  # a refused action changed nothing
    pz.step({"marv": [-0.1, 0.0], "uav": [0.0] * 4})
    assert pz.env.elapsed_steps == 1


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.slow
def test_render_gives_the_videos_frames_deterministically(backend):
    frames = []
    for _ in range(2):
        env = MarvFormationEnv(backend=backend, render_mode="rgb_array")
        obs, _ = env.reset(seed=0)
        pol = PaperPolicy(env)
        for _ in range(20):
            obs, *_ = env.step(pol(obs))
        frames.append(env.render())
        env.close()
    a, b = frames
    assert a.shape == (480, 640, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b)
    assert a.std() > 10  # a scene, not a blank buffer
    assert MarvFormationEnv(backend=backend).render() is None


def test_single_agent_terms_are_the_documented_ones_and_sum_to_the_reward():
    from marv_mujoco.envs.reward import FORMATION_SCALE, TERMS
    env = MarvFormationEnv(backend="kinematic")
    env.reset(seed=0)
    a = np.array([-0.1, 0.05, 0.2, -0.1, 0.3, 0.1])
    for _ in range(15):
        obs, r, _, _, info = env.step(a)
    terms = info["reward_terms"]
    assert list(terms) == list(TERMS)
    d = np.linalg.norm(obs[env.obs_spec.slices["uav_position_error"]])
    assert d > 0.01  # the UAV left its formation point
    assert terms["formation"] == pytest.approx(-min((d / FORMATION_SCALE) ** 2, 4.0), rel=1e-12)
    lo, hi = env.action_space.low, env.action_space.high
    assert terms["effort"] == pytest.approx(-0.01 * np.sum((a / (0.5 * (hi - lo))) ** 2))
    assert r == pytest.approx(sum(terms.values()), abs=1e-12)


@pytest.mark.slow
def test_a_refused_draw_is_drawn_again_and_an_impossible_one_named(monkeypatch):
    from marv_mujoco.scenario import with_settings
    # Obstacle 0 beside the start and moved anywhere within 0.6 m: some draws put
    # it on the MARV, and those are drawn again.
    sc = with_settings(load("paper-circle"), {"obstacles[0].x": 2.4, "obstacles[0].y": 0.3},
                       "test")
    rnd = Randomisation(obstacle_shift=0.6)
    env = MarvFormationEnv(sc, backend="kinematic", randomisation=rnd)
    refused = 0
    rng = np.random.default_rng(0)
    for _ in range(200):
        d = rnd.draw(rng, sc)
        try:
            with_settings(sc, d, "test")
        except ScenarioError:
            refused += 1
    assert refused > 10  # the draws do hit the start
    for seed in range(30):
        env.reset(seed=seed)  # yet every reset starts
    monkeypatch.setattr(Randomisation, "draw",
                        lambda self, rng, sc: {"sensing.command_drop_rate": 2.0})
    with pytest.raises(ScenarioError, match="100 draws.*refused.*command_drop_rate"):
        env.reset(seed=0)


@pytest.mark.slow
def test_async_vector_env_of_mujoco_envs_equals_single_envs():
    """The MuJoCo backend vectorises through Gymnasium's AsyncVectorEnv, worker processes."""
    venv = gym.make_vec(envs.ENV_ID, num_envs=2, vectorization_mode="async", backend="mujoco")
    try:
        a = np.array([[-0.1, 0.05, 0, 0, 0.1, 0], [-0.05, -0.05, 0.1, 0, 0, 0]])
        obs, _ = venv.reset(seed=3)
        for _ in range(10):
            obs, rew, *_ = venv.step(a)
    finally:
        venv.close()
    for i in range(2):
        env = MarvFormationEnv(backend="mujoco")
        env.reset(seed=3 + i)
        for _ in range(10):
            o, r, *_ = env.step(a[i])
        np.testing.assert_array_equal(obs[i], o)
        assert rew[i] == r


def test_error_terms_stop_growing_at_their_cap():
    env = MarvFormationEnv(backend="kinematic")
    env.reset(seed=0)
    for _ in range(40):  # the UAV flies off sideways
        obs, _, _, _, info = env.step(np.array([-0.1, 0.0, 0.0, 1.0, 0.0, 0.0]))
    d = np.linalg.norm(obs[env.obs_spec.slices["uav_position_error"]])
    assert d > 0.3
    assert info["reward_terms"]["formation"] == -4.0 * env.reward_weights.formation


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.slow
def test_a_pickled_env_continues_bit_for_bit(backend, tmp_path):
    import pickle
    env = MarvFormationEnv("paper-circle", backend=backend)
    policy = PaperPolicy(env)
    obs, _ = env.reset(seed=3)
    for _ in range(3):
        obs, *_ = env.step(policy(obs))
    copy, copy_policy = pickle.loads(pickle.dumps((env, policy)))  # mid-episode
    o1 = o2 = obs
    for _ in range(10):
        o1, r1, t1, u1, i1 = env.step(policy(o1))
        o2, r2, t2, u2, i2 = copy.step(copy_policy(o2))
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1, u1, i1["reward_terms"], i1["t"]) == (r2, t2, u2, i2["reward_terms"], i2["t"])
    if backend == "mujoco":  # the MJCF tree, dropped from the pickle, is composed again
        env.plant.backend.save_model(tmp_path / "a.xml")
        copy.plant.backend.save_model(tmp_path / "b.xml")
        assert (tmp_path / "a.xml").read_text() == (tmp_path / "b.xml").read_text()


def test_every_env_class_and_pettingzoos_factories_are_exported():
    from pettingzoo.test import api_test
    assert {"MarvFormationEnv", "MarvFormationVectorEnv", "MarvUavParallelEnv", "parallel_env",
            "env"} <= set(envs.__all__)
    assert isinstance(envs.parallel_env(backend="kinematic"), envs.MarvUavParallelEnv)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its advice on agents' names and unbounded spaces
        api_test(envs.env(backend="kinematic"), num_cycles=20)


def test_render_fps_is_the_scenarios_control_rate():
    sc = load("paper-circle")
    fast = with_settings(sc, {"control.sample_time": 0.05}, "test")
    for scenario, fps in ((sc, 1.0 / sc.controller.sample_time), (fast, 20.0)):
        assert MarvFormationEnv(scenario, backend="kinematic").metadata["render_fps"] == fps
        assert envs.parallel_env(scenario=scenario, backend="kinematic").metadata[
            "render_fps"] == fps
        assert gym.make(envs.ENV_ID, scenario=scenario,
                        backend="kinematic").metadata["render_fps"] == fps


def _worst_going_on(limit, bounds):
    """A step at every bounded term's worst that ends nothing: far off, at the hitch limit."""
    from marv_mujoco.envs.reward import StepOutcome
    return StepOutcome(progress=0.0, path_error=1e9, max_gamma=limit,
                       tractor_effort=bounds.tractor_effort, uav_effort=bounds.uav_effort,
                       status=None, marv_contact=False, uav_contact=False,
                       uav_formation_error=1e9)


@given(weights=st.lists(st.floats(0.0, 1e3), min_size=7, max_size=7),
       stall=st.floats(1.0, 10.0), window=st.integers(1, 500), steps_left=st.integers(0, 10**5),
       fraction=st.floats(0.0, 0.99), stall_time=st.floats(0.1, 100.0),
       out=st.tuples(st.floats(0.0, 1e3), st.floats(0.0, 1.0), st.floats(0.0, 1.0),
                     st.floats(0.0, 1.0), st.floats(0.0, 1e3)))
@settings(max_examples=300, deadline=None)
def test_stopping_never_returns_more_than_going_on(weights, stall, window, steps_left, fraction,
                                                  stall_time, out):
    """A property over the reward's terms and their bounds, for any weights (stall >= 1).

    Stopped: over its stall window a chain earns at most the window's progress
    (the other terms are <= 0), then the stall term. Going on instead, without
    stalling, jackknifing or colliding, it makes progress >= 0 and each step
    costs at most the bounded terms' worst. The stall must cost more than the
    difference, over the window and every step left.
    """
    from marv_mujoco.envs.reward import (
        StallBounds,
        StepOutcome,
        max_effort,
        reward_terms,
        step_cost_bound,
    )
    from marv_mujoco.models import robots
    w = RewardWeights(*weights, stall=stall)
    limit, ts, length = 1.2, 0.1, 0.015
    b = StallBounds(window, fraction * stall_time / ts, max_effort(robots.pioneer().ctrl_range),
                    max_effort(robots.bebop().ctrl_range))
    # Stopped, at its best: the whole window's progress in one otherwise perfect step, then
    # the stall (a stopped chain's other steps earn <= 0).
    stopped = StepOutcome(progress=b.progress * length, path_error=0.0, max_gamma=0.0,
                          tractor_effort=0.0, uav_effort=0.0, status=None, marv_contact=False,
                          uav_contact=False, uav_formation_error=0.0, stalled=True,
                          steps_left=steps_left)
    best_stopped = sum(reward_terms(stopped, w, length, limit, b).values())
    worst_step = sum(reward_terms(_worst_going_on(limit, b), w, length, limit, b).values())
    assert worst_step == pytest.approx(-step_cost_bound(w, b, True), rel=1e-12)
    # <= at the window's supremum: a window that stalls makes strictly less progress.
    going_on = (window + steps_left) * worst_step
    assert best_stopped <= going_on + 1e-12 * max(1.0, abs(going_on))
    # The bound is the terms' own: any step within the ranges that ends nothing costs less.
    e, g, te, ue, d = out
    step = StepOutcome(progress=0.0, path_error=e, max_gamma=g * limit,
                       tractor_effort=te * b.tractor_effort, uav_effort=ue * b.uav_effort,
                       status=None, marv_contact=False, uav_contact=False, uav_formation_error=d)
    assert sum(reward_terms(step, w, length, limit, b).values()) >= worst_step


@pytest.mark.parametrize("stop_on", [("collision", "stalled"), ()])
def test_a_stall_pays_its_penalty_and_stopping_returns_less_than_driving(stop_on):
    from marv_mujoco.envs.reward import stall_cost
    sc = with_settings(load("paper-circle"), {"run.stall_time": 2.0, "run.duration": 6.0,
                                              "run.stop_on": stop_on}, "test")
    env = MarvFormationEnv(sc, backend="kinematic")
    stopped, stalls = _episode(env, lambda obs: np.zeros(6)), []
    for k, info in enumerate(stopped[2], start=1):
        if info["reward_terms"]["stall"]:
            stalls.append((k, info["reward_terms"]["stall"]))
    window = env.plant.judge.window
    assert [k for k, _ in stalls] == [window]  # once, when the window has elapsed
    want = stall_cost(env.reward_weights, env._stall_bounds, env.plant.n_steps - window, True)
    assert stalls[0][1] == pytest.approx(-want, rel=1e-12) and want > 0
    assert stopped[3] == bool(stop_on) and stopped[2][-1]["status"] == "stalled"
    driven = _episode(env, PaperPolicy(env))
    assert sum(stopped[1]) < sum(driven[1])
    pz = MarvUavParallelEnv(scenario=sc, backend="kinematic")
    pz.reset(seed=0)
    for _ in range(window):
        _, rew, *_, infos = pz.step({"marv": np.zeros(2), "uav": np.zeros(4)})
    assert infos["marv"]["reward_terms"]["stall"] == pytest.approx(
        -stall_cost(pz.marv_reward, pz.env._stall_bounds, pz.env.plant.n_steps - window, False))
    assert "stall" not in infos["uav"]["reward_terms"]
