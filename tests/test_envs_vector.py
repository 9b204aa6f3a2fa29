"""The batched kinematic vector environment equals B single environments."""

import math

import numpy as np
import pytest

from marv_mujoco.backends import KinematicBackend
from marv_mujoco.backends.kinematic_batch import BatchKinematics
from marv_mujoco.controllers import chain
from marv_mujoco.controllers.params import BebopModel, MarvGeometry, PioneerModel
from marv_mujoco.controllers.state import Commands
from marv_mujoco.envs import MarvFormationEnv, Randomisation
from marv_mujoco.envs.vector import MarvFormationVectorEnv
from marv_mujoco.scenario import load, with_settings

RANDOM = Randomisation(obstacle_shift=0.3, lateral_offset=(-0.1, 0.1), heading_offset=(-0.2, 0.2))


def test_batch_kinematics_equals_the_single_backend():
    geom = MarvGeometry()
    batch = BatchKinematics(geom, PioneerModel(), BebopModel())
    rng = np.random.default_rng(0)
    singles = [KinematicBackend(geom, PioneerModel(), BebopModel(), rng.normal(size=3),
                                0.3 * rng.normal(size=2), rng.normal(size=3), rng.normal())
               for _ in range(16)]
    X = np.array([b.x for b in singles])
    for _ in range(100):
        C = rng.uniform(-0.3, 0.3, (16, 6))
        X, ok = batch.advance(X, C, 0.1)
        for b, c in zip(singles, C, strict=True):
            b.advance(Commands(c[:2], c[2:]), 0.1)
    assert ok.all()
    np.testing.assert_allclose(X, [b.x for b in singles], rtol=0, atol=1e-12)  # measured: equal
    np.testing.assert_allclose(batch.rates(X), [b.observe().marv.psi_rate for b in singles],
                               rtol=0, atol=1e-12)
    poi = np.column_stack(batch.poi(X))
    np.testing.assert_allclose(poi, [chain.poi_of(b.x[0], b.x[1], np.array(b.x[2:5]), geom)
                                     for b in singles], rtol=0, atol=1e-12)
    X[3, 5] = np.inf  # a row that blows up keeps its state and is flagged
    Y, ok = batch.advance(X, np.zeros((16, 6)), 0.1)
    assert not ok[3] and ok[np.arange(16) != 3].all()
    np.testing.assert_array_equal(Y[3], X[3])


def test_batch_contacts_use_chains_rectangle_distance_to_the_bit():
    """On a grid of obstacle centres round one pose, the batch's contacts switch at
    exactly chain's footprint distance: no contact at radius d, contact one ulp above."""
    from marv_mujoco.backends.kinematic import Bodies
    from marv_mujoco.models import robots
    geom = MarvGeometry()
    batch = BatchKinematics(geom, PioneerModel(), BebopModel())
    bodies = Bodies((), robots.chain_hull(geom.n_trailers), (-0.15, 0.2, 0.17), 0.05)
    k = batch.layout.uav
    x = np.zeros(batch.layout.size)
    x[batch.layout.psi] = (0.3, 0.7, -0.2)
    x[k:k + 4] = (-0.6, 0.4, 1.0, 0.9)
    gx, gy = np.meshgrid(np.linspace(-2.5, 1.0, 36), np.linspace(-1.5, 1.5, 31))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    X = np.repeat(x[None], len(pts), axis=0)
    axles, psi = batch.axles(X[:1])[0], x[batch.layout.psi]
    d_marv = np.array([bodies.hull_arrays.distances(axles, psi, p).min() for p in pts])
    d_uav = np.array([chain.footprint_distances([x[k:k + 2]], [x[k + 3]],
                                                [bodies.uav_footprint], p)[0] for p in pts])
    assert (d_marv == 0).any() and (d_uav == 0).any() and (d_marv > 0).any()

    def contacts(r):
        obs = np.column_stack([pts, r, np.full(len(pts), 100.0)])[:, None, :]
        return batch.contacts(X, bodies, obs)

    assert not contacts(d_marv)[0].any() and contacts(np.nextafter(d_marv, np.inf))[0].all()
    assert not contacts(d_uav)[1].any() and contacts(np.nextafter(d_uav, np.inf))[1].all()


def _single_rows(sc, rnd, seed, actions):
    """Row i's episode in a single environment, autoreset on the next step like the batch."""
    env = MarvFormationEnv(sc, backend="kinematic", randomisation=rnd)
    env.reset(seed=seed)
    keys = ("obs", "rew", "term", "trunc", "status", "t", "path_s", "path_error")
    out = {k: [] for k in keys}
    auto = False
    for a in actions:
        if auto:
            obs, info = env.reset()
            r, te, tr, info["status"] = 0.0, False, False, ""
        else:
            obs, r, te, tr, info = env.step(a)
        for k, v in zip(keys, (obs, r, te, tr, info["status"], info["t"], info["path_s"],
                               info["path_error"]), strict=True):
            out[k].append(v)
        auto = te or tr
    return out


REVERSE = (-0.2, 0, 0, 0, 0, 0)
DESCEND = (0, 0, 0, 0, -1.0, 0)
SLOW = (-0.04, 0, 0, 0, 0, 0)
GOAL_PATH = {"path.kind": "polyline", "path.waypoints": [[0.0, 0.0], [3.0, 0.0]],
             "initial.path_s": 1.0, "run.duration": 8.0, "run.stop_on": (),
             "obstacles[0].x": 0.5, "obstacles[0].y": 1.3, "obstacles[1].x": 2.5,
             "obstacles[1].y": 2.0}
# name -> (scenario settings, randomised, scripted rows' actions, statuses that must occur).
VARIANTS = {
    "paper-circle": ({}, True, {}, {"jackknife"}),
    # Failures that do not end the run, and truncations.
    "no-stop": ({"run.duration": 8.0, "run.stop_on": (), "obstacles[0].x": 2.0,
                 "obstacles[0].y": -0.6}, False,
                {0: REVERSE, 1: 0.0, 2: DESCEND}, {"collision", "completed"}),
    # A stall after a collision that did not stop the run.
    "stall": ({"run.duration": 8.0, "run.stop_on": ("stalled",), "run.stall_time": 2.0,
               "obstacles[0].x": 2.0, "obstacles[0].y": -0.6}, False,
              {0: REVERSE, 1: 0.0}, {"stalled"}),
    # The end of an open path, reached after a collision.
    "open-path": ({"path.kind": "polyline", "path.waypoints": [[0.0, 0.0], [3.0, 0.0]],
                   "initial.path_s": 1.0, "run.duration": 8.0, "run.stop_on": (),
                   "obstacles[0].x": 0.5, "obstacles[0].y": 0.3, "obstacles[1].x": 2.5,
                   "obstacles[1].y": 2.0}, False, {0: REVERSE, 1: 0.0}, {"collision"}),
    # A goal at the open path's end: reached by row 0; row 1 is too slow to get there.
    "goal": ({**GOAL_PATH, "run.goal": [0.0, 0.0]}, False, {0: REVERSE, 1: SLOW},
             {"completed", "missed_goal"}),
    # Driving forward: the run judges the tractor's axle, not the PoI.
    "forward": ({"control.path_speed": 0.15, "run.duration": 8.0}, False,
                {0: (0.15, 0, 0, 0, 0, 0), 1: (0.1, 0.05, 0, 0, 0, 0)}, set()),
    # The same end with the goal's heading turned round: row 0 misses it there.
    "goal-heading": ({**GOAL_PATH, "run.goal": [0.0, 0.0], "run.goal_heading": math.pi}, False,
                     {0: REVERSE}, {"missed_goal"}),
}


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.slow
def test_every_row_equals_a_single_env_with_its_seed_across_autoresets(variant):
    settings, randomised, scripted, must = VARIANTS[variant]
    sc = with_settings(load("paper-circle"), settings, "test") if settings else load("paper-circle")
    rnd = RANDOM if randomised else Randomisation()
    B, T = 5, 300
    rng = np.random.default_rng(0)
    venv = MarvFormationVectorEnv(B, sc, randomisation=rnd)
    lo, hi = venv.single_action_space.low, venv.single_action_space.high
    actions = rng.uniform(lo, hi, (T, B, 6)) * np.array([0.5, 0.3, 0.2, 0.2, 0.2, 0.2])
    actions[:, :, 0] = -np.abs(actions[:, :, 0])  # reversing: episodes end in jackknifes
    for row, a in scripted.items():
        actions[:, row] = a
    if variant == "stall":
        actions[30:, 0] = 0.0  # into the obstacle, then still
    keys = ("obs", "rew", "term", "trunc", "status", "t", "path_s", "path_error")
    obs, info = venv.reset(seed=10)
    got = {k: [] for k in keys}
    for a in actions:
        obs, r, te, tr, info = venv.step(a)
        for k, v in zip(keys, (obs, r, te, tr, info["status"], info["t"], info["path_s"],
                               info["path_error"]), strict=True):
            got[k].append(v)
    got = {k: np.array(v) for k, v in got.items()}
    ends = set()
    for i in range(B):
        want = _single_rows(sc, rnd, 10 + i, actions[:, i])
        for k in ("obs", "rew", "t", "path_s", "path_error"):
            np.testing.assert_allclose(got[k][:, i], want[k], rtol=0, atol=1e-12, err_msg=k)
        for k in ("term", "trunc", "status"):
            assert list(got[k][:, i]) == want[k], k
        ends |= {s for s in want["status"] if s}
    assert got["term"].sum() + got["trunc"].sum() >= 5
    assert must <= ends, ends
    if variant == "no-stop":  # the descending UAV touched obstacle 0 too
        assert np.any(got["rew"][:, 2] <= -venv.template.reward_weights.collision)


def test_the_batch_refuses_what_it_cannot_simulate_and_bad_actions():
    with pytest.raises(ValueError, match="num_envs = 0"):
        MarvFormationVectorEnv(0)
    with pytest.raises(ValueError, match="num_envs = True"):
        MarvFormationVectorEnv(True)
    with pytest.raises(ValueError, match="ideal sensing"):
        MarvFormationVectorEnv(2, randomisation=Randomisation(position_std=(0.0, 0.01)))
    noisy = with_settings(load("paper-circle"), {"sensing.position_std": 0.01}, "test")
    with pytest.raises(ValueError, match="ideal sensing"):
        MarvFormationVectorEnv(2, noisy)
    misplaced = with_settings(load("paper-circle"), {"sensing.obstacle_position_std": 0.05},
                              "test")
    with pytest.raises(ValueError, match="obstacle errors"):
        MarvFormationVectorEnv(2, misplaced)
    venv = MarvFormationVectorEnv(3)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((3, 6)))
    venv.reset(seed=0)
    a = np.zeros((3, 6))
    a[2, 1] = 1e3
    with pytest.raises(ValueError, match=r"action\[2\]\[1\] = 1000 is outside"):
        venv.step(a)
    a[2, 1] = np.nan
    with pytest.raises(ValueError, match="environment 2.*not finite"):
        venv.step(a)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 6)))


def test_make_vec_gives_the_batch_and_the_library_vectorisers():
    import gymnasium as gym

    import marv_mujoco.envs as envs
    batch = gym.make_vec(envs.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(batch.unwrapped, MarvFormationVectorEnv) and batch.num_envs == 3
    sync = gym.make_vec(envs.ENV_ID, num_envs=3, vectorization_mode="sync", backend="kinematic")
    a = np.tile([-0.1, 0.05, 0, 0, 0, 0], (3, 1))
    ob, _ = batch.reset(seed=4)
    os_, _ = sync.reset(seed=4)
    for _ in range(20):
        ob, rb, *_ = batch.step(a)
        os_, rs, *_ = sync.step(a)
    np.testing.assert_allclose(ob, os_, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rb, rs, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="batched environment is the kinematic backend"):
        gym.make_vec(envs.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                     backend="mujoco")


def test_reset_mask_resets_only_the_rows_asked_for():
    venv = MarvFormationVectorEnv(3)
    venv.reset(seed=0)
    a = np.tile([-0.1, 0.02, 0, 0, 0, 0], (3, 1))
    for _ in range(10):
        obs, *_ = venv.step(a)
    fresh, _ = MarvFormationVectorEnv(3).reset(seed=0)
    again, info = venv.reset(seed=[None, 5, None],
                             options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(again[[0, 2]], obs[[0, 2]])
    single, _ = MarvFormationEnv(backend="kinematic").reset(seed=5)
    np.testing.assert_allclose(again[1], single, rtol=0, atol=1e-12)
    assert info["t"].tolist() == [venv.t[0], 0.0, venv.t[2]] and venv.t[0] > 0
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.zeros(3, bool)})


def test_make_vec_refuses_too_many_rows_before_allocating():
    import gymnasium as gym

    import marv_mujoco.envs as envs
    with pytest.raises(ValueError, match=r"num_envs = 10000000: must be an integer in "
                                         r"\[1, 100000\]"):
        gym.make_vec(envs.ENV_ID, num_envs=10**7)
    assert MarvFormationVectorEnv(np.int64(2)).num_envs == 2


def test_the_batchs_memory_does_not_grow_with_the_episodes_length():
    import tracemalloc
    long = with_settings(load("paper-circle"), {"run.duration": 20000.0}, "test")  # 2e5 steps
    tracemalloc.start()
    try:
        venv = MarvFormationVectorEnv(20_000, long)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert venv.n_steps == 200_000
    assert peak < 200e6  # a per-step record would take 32 GB


def test_the_batch_judge_diverges_a_non_finite_command_as_the_judge_does():
    from marv_mujoco.controllers.state import Commands as Cmd
    from marv_mujoco.envs.batch_judge import DIVERGED, BatchJudge
    env = MarvFormationEnv("paper-circle", backend="kinematic")
    env.reset(seed=0)
    st, p = env.true_state, env.plant
    s, e = p.truth(st)
    poi = chain.poi_of(st.marv.x0, st.marv.y0, np.asarray(st.marv.psi, float),
                       p.config.params.geometry)
    bad = np.array([0.0, np.nan, 0.0, 0.0, 0.0, 0.0])
    single = p.judge.check(st, s, e, Cmd(bad[:2], bad[2:]), ())
    batch = BatchJudge(env.scenario, p.n_steps, 2)
    batch.reset_rows(np.arange(2), np.full(2, env.scenario.initial.path_s))
    code, status = batch.check(np.arange(2), np.tile(st.marv.psi, (2, 1)), np.tile(poi, (2, 1)),
                               np.full(2, s), np.full(2, e), np.stack([bad, np.zeros(6)]),
                               np.zeros(2, bool))
    assert single.status.value == "diverged" and "non-finite command" in single.reason
    assert code.tolist() == [DIVERGED, -1] and status.tolist() == [DIVERGED, -1]


def test_the_batch_refuses_a_terrain_and_the_single_env_drives_on_it(monkeypatch):
    import dataclasses

    from marv_mujoco.envs import formation_env
    from marv_mujoco.terrain import TerrainSpec

    # The scenario's document does not carry [terrain] yet: keep it across with_run.
    real = formation_env.with_run
    monkeypatch.setattr(formation_env, "with_run", lambda sc, origin, **kw: dataclasses.replace(
        real(sc, origin, **kw), terrain=sc.terrain))
    sloped = dataclasses.replace(load("paper-circle"),
                                 terrain=TerrainSpec(slope=math.radians(5.0), size=(12.0, 12.0),
                                                     center=(2.0, 0.0)))
    with pytest.raises(ValueError, match=r"flat floor only: drop the scenario's \[terrain\]"):
        MarvFormationVectorEnv(2, sloped)
    env = MarvFormationEnv(sloped, backend="kinematic")
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, env.action_space.dtype))
    assert env.plant.backend.surface is not None      # the single env drives on the terrain
