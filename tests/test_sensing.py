"""The sensing layer: noise statistics, delay, drops, command drops, obstacle error."""

import math

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.controllers.avoidance import potential
from marv_mujoco.controllers.state import MarvState, SystemState, UavState
from marv_mujoco.runner import simulate
from marv_mujoco.sensing import PRESETS, SensingSpec, Sensor
from marv_mujoco.status import RunStatus

from .conftest import paper_doc

N_SAMPLES = 4000


def _state(t: float = 0.0, x0: float = 1.0) -> SystemState:
    marv = MarvState(x0, -2.0, np.array([0.3, 0.2, 0.1]), 0.15, 0.05,
                     np.array([0.05, 0.04, 0.03]))
    uav = UavState(np.array([0.5, 0.6, 1.3]), np.array([0.1, -0.1, 0.0]), 0.7, 0.02)
    return SystemState(t, marv, uav)


def _doc(**tables) -> dict:
    return paper_doc({"backend": tables.pop("backend", "kinematic")}, **tables)


def _run(**tables):
    sc = scn.parse(_doc(**tables))
    res = simulate(sc)
    return sc, res, res.log.arrays()


def _flat(s: SystemState) -> dict[str, np.ndarray]:
    m, u = s.marv, s.uav
    return {"position": np.array([m.x0, m.y0, *u.pos]), "heading": np.array([*m.psi, u.yaw]),
            "velocity": np.array([m.u0, *u.vel]), "rate": np.array([*m.psi_rate, u.yaw_rate])}


def test_noise_mean_and_std_match_the_configuration():
    spec = SensingSpec(position_std=0.002, position_bias=0.001, heading_std=0.01,
                       heading_bias=-0.02, velocity_std=0.005, velocity_bias=0.003,
                       rate_std=0.03, rate_bias=0.004)
    sensor, truth = Sensor(spec, seed=7), _state()
    errs = {k: [] for k in _flat(truth)}
    for _ in range(N_SAMPLES):
        meas, fresh = sensor.measure(truth)
        assert fresh
        for k, v in _flat(meas).items():
            errs[k].append(v - _flat(truth)[k])
    for kind, e in errs.items():
        e = np.array(e)
        std, bias = getattr(spec, f"{kind}_std"), getattr(spec, f"{kind}_bias")
        # Mean within 4 standard errors; sample std within 4 of its standard errors
        # (1 / sqrt(2 n) relative), channel by channel.
        assert np.all(np.abs(e.mean(0) - bias) < 4 * std / math.sqrt(N_SAMPLES)), kind
        assert np.all(np.abs(e.std(0) / std - 1) < 4 / math.sqrt(2 * N_SAMPLES)), kind
    # w_0 is the tractor's heading rate, one sensor: it carries psi_rate[0]'s noise.
    assert meas.marv.w0 == meas.marv.psi_rate[0]


def test_channels_are_independent():
    sensor, truth = Sensor(SensingSpec(position_std=0.01), seed=3), _state()
    e = np.array([_flat(sensor.measure(truth)[0])["position"] - _flat(truth)["position"]
                  for _ in range(N_SAMPLES)])
    c = np.corrcoef(e[:, 0], e[:, 1])[0, 1]
    assert abs(c) < 4 / math.sqrt(N_SAMPLES)


@pytest.mark.parametrize("k", [0, 1, 3])
def test_delay_shifts_the_signal_by_exactly_k_samples(k):
    sensor = Sensor(SensingSpec(delay_steps=k), seed=0)
    seen = [sensor.measure(_state(0.1 * j, x0=float(j)))[0].marv.x0 for j in range(20)]
    assert seen == [float(max(j - k, 0)) for j in range(20)]


def test_dropped_measurement_holds_the_last_one():
    rate = 0.3
    sensor = Sensor(SensingSpec(drop_rate=rate), seed=11)
    out = [sensor.measure(_state(x0=float(j))) for j in range(N_SAMPLES)]
    x = np.array([s.marv.x0 for s, _ in out])
    fresh = np.array([f for _, f in out])
    assert fresh[0]  # nothing to hold at the first instant
    assert np.array_equal(x[fresh], np.nonzero(fresh)[0].astype(float))
    held = np.nonzero(~fresh)[0]
    assert np.array_equal(x[held], x[held - 1])
    sd = math.sqrt(rate * (1 - rate) / N_SAMPLES)
    assert abs((~fresh).mean() - rate) < 4 * sd


def test_switching_one_fault_leaves_the_others_draws_alone():
    truth = _state()
    noise_only = Sensor(SensingSpec(position_std=0.01), seed=5)
    with_drop = Sensor(SensingSpec(position_std=0.01, drop_rate=0.4), seed=5)
    a = [noise_only.measure(truth)[0].marv.x0 for _ in range(500)]
    b = [with_drop.measure(truth) for _ in range(500)]
    for j, (s, fresh) in enumerate(b):
        if fresh:
            assert s.marv.x0 == a[j]


def test_presets_fill_levels_and_explicit_keys_win():
    sc = scn.parse(_doc(sensing={"preset": "optitrack", "heading_std_deg": 0.5}))
    assert sc.sensing.position_std == PRESETS["optitrack"]["position_std"] == 0.0005
    assert sc.sensing.heading_std == pytest.approx(math.radians(0.5))
    assert scn.parse(_doc(sensing={"preset": "odometry"})).sensing.position_bias == 0.02
    assert not scn.parse(_doc()).sensing.active  # off by default


@pytest.mark.parametrize("table, key, msg", [
    ({"preset": "gps"}, "sensing.preset", "allowed: none, optitrack, odometry"),
    ({"drop_rate": 1.0}, "sensing.drop_rate", "must be < 1"),
    ({"command_drop_rate": -0.1}, "sensing.command_drop_rate", "must be >= 0"),
    ({"delay_steps": 1.5}, "sensing.delay_steps", "expected an integer"),
    ({"delay_steps": -1}, "sensing.delay_steps", "must be >= 0"),
    ({"position_std": -1e-3}, "sensing.position_std", "must be >= 0"),
    ({"obstacle_offsets": [[0.1, 0.0]]}, "sensing.obstacle_offsets", "one [dx, dy] per obstacle"),
    ({"noise": 1.0}, "sensing.noise", "unknown key"),
])
def test_bad_sensing_keys_name_key_value_and_what_is_allowed(table, key, msg):
    with pytest.raises(scn.ScenarioError) as e:
        scn.parse(_doc(sensing=table))
    assert key in str(e.value) and msg in str(e.value)


def test_command_drop_keeps_the_last_command():
    rate = 0.3
    _sc, res, log = _run(sensing={"command_drop_rate": rate})
    assert res.status is RunStatus.COMPLETED
    for robot in ("tractor", "uav"):
        got, applied = log[f"{robot}_delivered"], log[f"{robot}_applied"]
        cmd = log[f"{robot}_command"]
        assert np.array_equal(applied[got], cmd[got])
        lost = np.nonzero(~got)[0]
        lost = lost[lost > 0]
        assert np.array_equal(applied[lost], applied[lost - 1])
        assert abs((~got).mean() - rate) < 4 * math.sqrt(rate * (1 - rate) / len(got))
    # Two links, two streams: the robots lose different periods.
    assert not np.array_equal(log["tractor_delivered"], log["uav_delivered"])


def test_obstacle_error_moves_the_controllers_obstacle_not_the_true_one():
    offsets = [[0.25, -0.1], [0.0, 0.3]]
    sc, _res, log = _run(sensing={"obstacle_offsets": offsets})
    true = np.array([[o.x, o.y, o.radius] for o in sc.obstacles])
    assert np.array_equal(log["obstacles"], true)
    assert np.allclose(log["obstacles_believed"][:, :2], true[:, :2] + offsets)
    # The controller's potential is the believed obstacle's.
    p = sc.controller.potential
    believed = [scn.Obstacle(x, y, r) for x, y, r in log["obstacles_believed"]]
    for j, (ob_b, ob_t) in enumerate(zip(believed, sc.obstacles, strict=True)):
        u_b = np.array([potential(x, y, ob_b, p) for x, y in log["poi"][:, :2]])
        u_t = np.array([potential(x, y, ob_t, p) for x, y in log["poi"][:, :2]])
        assert np.allclose(log["U"][:, j], u_b, rtol=1e-12, atol=0)
        assert abs(u_t.max() / u_b.max() - 1) > 0.2


def test_obstacle_error_places_the_true_obstacle_in_mujoco():
    from marv_mujoco.composer import compose
    sc = scn.parse(_doc(backend="mujoco", sensing={"obstacle_position_std": 0.2}))
    root, names = compose(sc)
    for o, g in zip(sc.obstacles, names.obstacle_geoms, strict=True):
        assert np.allclose(root.find("body", g).pos[:2], [o.x, o.y])


def test_each_channel_is_truth_plus_bias_plus_std_times_its_own_draw():
    """The documented noise model, sample for sample, against the named stream."""
    from marv_mujoco import streams

    spec = SensingSpec(position_std=0.01, position_bias=0.02, heading_std=0.03,
                       heading_bias=0.04, velocity_std=0.05, velocity_bias=0.06,
                       rate_std=0.07, rate_bias=0.08)
    seed, truth = 17, _state(t=2.5)
    got, fresh = Sensor(spec, seed).measure(truth)
    assert fresh and got.t == 2.5
    z = streams.stream(seed, streams.MEASUREMENT_NOISE).standard_normal(2 + 3 + 1 + 3 + 3 + 1
                                                                       + 3 + 1)
    m, u = truth.marv, truth.uav
    np.testing.assert_array_equal([got.marv.x0, got.marv.y0],
                                  [m.x0 + 0.02 + 0.01 * z[0], m.y0 + 0.02 + 0.01 * z[1]])
    np.testing.assert_array_equal(got.marv.psi, m.psi + 0.04 + 0.03 * z[2:5])
    assert got.marv.u0 == m.u0 + 0.06 + 0.05 * z[5]
    np.testing.assert_array_equal(got.marv.psi_rate, m.psi_rate + 0.08 + 0.07 * z[6:9])
    assert got.marv.w0 == got.marv.psi_rate[0]
    np.testing.assert_array_equal(got.uav.pos, u.pos + 0.02 + 0.01 * z[9:12])
    assert got.uav.yaw == u.yaw + 0.04 + 0.03 * z[12]
    np.testing.assert_array_equal(got.uav.vel, u.vel + 0.06 + 0.05 * z[13:16])
    assert got.uav.yaw_rate == u.yaw_rate + 0.08 + 0.07 * z[16]


def test_losses_follow_the_drop_stream_and_a_clean_sensor_passes_the_truth():
    from marv_mujoco import streams

    truth = _state()
    assert Sensor(SensingSpec(), 3).measure(truth) == (truth, True)
    rate, seed = 0.3, 5
    sensor = Sensor(SensingSpec(drop_rate=rate), seed)
    draws = streams.stream(seed, streams.MEASUREMENT_DROP).random(200)
    fresh = [sensor.measure(_state(t=0.1 * k, x0=float(k)))[1] for k in range(200)]
    # The first sample is always received (nothing to hold yet).
    assert fresh == [True] + [bool(d >= rate) for d in draws[1:]]


def test_believed_obstacles_add_the_offsets_and_the_seeded_error():
    from marv_mujoco import streams
    from marv_mujoco.controllers.params import Obstacle
    from marv_mujoco.sensing import believed_obstacles

    true = (Obstacle(1.0, 2.0, 0.1), Obstacle(-1.0, 0.5, 0.2))
    spec = SensingSpec(obstacle_offsets=((0.1, -0.2), (0.0, 0.3)), obstacle_position_std=0.5)
    got = believed_obstacles(spec, true, seed=9)
    z = streams.stream(9, streams.OBSTACLE_ERROR).standard_normal((2, 2))
    np.testing.assert_allclose([(o.x, o.y) for o in got],
                               np.array([(1.1, 1.8), (-1.0, 0.8)]) + 0.5 * z, rtol=0, atol=1e-15)
    assert [o.radius for o in got] == [0.1, 0.2]
    assert believed_obstacles(SensingSpec(obstacle_offsets=((0.1, -0.2), (0.0, 0.3))),
                              true, 9)[1].y == pytest.approx(0.8, abs=1e-15)
