"""The kinematic backend's RK4 kernel against the textbook RK4 of eqs. (5), (6) and (8)."""

import math
import random

import numpy as np
import pytest

from marv_mujoco.backends import KinematicBackend
from marv_mujoco.controllers import chain
from marv_mujoco.controllers.params import BebopModel, MarvGeometry, PioneerModel
from marv_mujoco.controllers.state import Commands

GEOMS = [MarvGeometry(), MarvGeometry((0.3,), (0.5,)),
         MarvGeometry((0.3, 0.2, 0.25), (0.4, 0.5, 0.45))]


def _textbook_deriv(x, cmd, geom, th, ku, kv):
    """The flat state's rate, written out as the module docstring states it."""
    n = geom.n_trailers
    t1, t2, t3, t4, t5, t6 = th
    u0, w0 = x[n + 3], x[n + 4]
    gamma = [x[2 + i] - x[3 + i] for i in range(n)]
    d = [u0 * math.cos(x[2]), u0 * math.sin(x[2])]
    d += chain.forward_transmission(u0, w0, gamma, geom)[1]
    d.append((t3 * w0 * w0 - t4 * u0 + cmd[0]) / t1)
    d.append((-t5 * u0 * w0 - t6 * w0 + cmd[1]) / t2)
    k = n + 5
    yaw, (vx, vy, vz, vr) = x[k + 3], x[k + 4:k + 8]
    c, s = math.cos(yaw), math.sin(yaw)
    bx, by = ku[0] * cmd[2], ku[1] * cmd[3]
    d += [vx, vy, vz, vr, c * bx - s * by - kv[0] * vx, s * bx + c * by - kv[1] * vy,
          ku[2] * cmd[4] - kv[2] * vz, ku[3] * cmd[5] - kv[3] * vr]
    return d


def _textbook_rk4(x, cmd, duration, dt, geom, th, ku, kv):
    steps = max(1, round(duration / dt))
    h = duration / steps
    for _ in range(steps):
        k1 = _textbook_deriv(x, cmd, geom, th, ku, kv)
        k2 = _textbook_deriv([a + 0.5 * h * b for a, b in zip(x, k1, strict=True)], cmd, geom, th, ku, kv)
        k3 = _textbook_deriv([a + 0.5 * h * b for a, b in zip(x, k2, strict=True)], cmd, geom, th, ku, kv)
        k4 = _textbook_deriv([a + h * b for a, b in zip(x, k3, strict=True)], cmd, geom, th, ku, kv)
        x = [a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
             for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]
    return x


@pytest.mark.parametrize("geom", GEOMS, ids=lambda g: f"N={g.n_trailers}")
def test_the_rk4_kernel_is_the_textbook_rk4_bit_for_bit(geom):
    pio, beb = PioneerModel(), BebopModel()
    n = geom.n_trailers
    be = KinematicBackend(geom, pio, beb, (0.3, -0.2, 0.3), [0.2, -0.1, 0.3][:n],
                          (0.1, 0.2, 1.0), 0.2, dt=0.01)
    x = list(be.x)
    rng = random.Random(7)
    for _ in range(60):
        cmd = [rng.uniform(-0.3, 0.3), rng.uniform(-0.6, 0.6),
               *(rng.uniform(-1.0, 1.0) for _ in range(4))]
        duration = rng.choice([0.1, 0.05, 0.013, 0.2])
        be.advance(Commands(np.array(cmd[:2]), np.array(cmd[2:])), duration)
        x = _textbook_rk4(x, cmd, duration, 0.01, geom, pio.theta, beb.Ku, beb.Kv)
        assert be.x == x  # exact: the same operations in the same order
    rates = chain.forward_transmission(x[n + 3], x[n + 4],
                                       [x[2 + i] - x[3 + i] for i in range(n)], geom)[1]
    assert be.observe().marv.psi_rate.tolist() == rates


def test_heading_rates_are_forward_transmissions_w_exactly():
    geom = GEOMS[2]
    links = tuple(zip(geom.hitch_offsets, geom.trailer_lengths, strict=True))
    psi = [0.4, 0.1, -0.3, 0.2]
    gamma = [a - b for a, b in zip(psi[:-1], psi[1:], strict=True)]
    assert chain.heading_rates(0.2, -0.3, psi, links) == \
        chain.forward_transmission(0.2, -0.3, gamma, geom)[1]


def test_an_overflowing_state_raises_and_keeps_the_last_good_one():
    from marv_mujoco.backends import BackendDivergedError
    be = KinematicBackend(MarvGeometry(), PioneerModel(), BebopModel(), (0, 0, 0), (0, 0),
                          (0, 0, 1), 0.0)
    before = list(be.x)
    with pytest.raises(BackendDivergedError):
        be.advance(Commands(np.array([1e300, 1e300]), np.zeros(4)), 0.1)
    assert be.x == before and be.t == 0.0


def test_the_contacts_are_every_hull_rectangle_reaching_an_obstacle():
    """The per-element reach filter drops no contact: against every rectangle's distance."""
    from marv_mujoco.backends.base import Contact
    from marv_mujoco.backends.kinematic import Bodies
    from marv_mujoco.controllers.params import Obstacle
    from marv_mujoco.models import robots
    geom = MarvGeometry()
    rng = random.Random(11)
    found = 0
    for _ in range(300):
        pose = (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-3.0, 3.0))
        gamma = (rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2))
        obstacles = tuple(Obstacle(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0),
                                   rng.uniform(0.05, 0.4)) for _ in range(3))
        bodies = Bodies(obstacles, robots.chain_hull(2))
        be = KinematicBackend(geom, PioneerModel(), BebopModel(), pose, gamma, (0, 0, 5.0),
                              0.0, bodies=bodies)
        psi = be.x[2:5]
        axles = chain.axle_positions(be.x[0], be.x[1], psi, geom)
        names = ["tractor", "trailer 1", "trailer 2"]
        want = []
        for j, o in enumerate(obstacles):
            d = bodies.hull_arrays.distances(axles, psi, (o.x, o.y))
            want += [Contact(j, names[e]) for e in sorted(set(
                bodies.hull_arrays.element[d < o.radius].tolist()))]
        assert be.obstacle_contacts() == tuple(want)
        found += len(want)
    assert found > 50  # the draw does reach into the obstacles


def _judged(gamma, tractor=(0.1, 0.0), uav=(0.0, 0.0, 0.0, 0.0)):
    from marv_mujoco import scenario as scn
    from marv_mujoco.judge import Judge
    sc = scn.with_settings(scn.load("paper-circle"), {"run.backend": "kinematic"}, "the test")
    c = sc.controller
    state = KinematicBackend(c.geometry, c.pioneer, c.bebop, (0, 0, 0), gamma, (0, 0, 1),
                             0.0).observe()
    return Judge(sc, 10).check(state, sc.initial.path_s, 0.0,
                               Commands(np.array(tractor), np.array(uav)), ())


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("where", ["tractor", "uav"])
def test_a_non_finite_command_diverges_the_run(bad, where):
    cmd = {"tractor": [0.1, 0.0], "uav": [0.0, 0.0, 0.0, 0.0]}
    cmd[where][-1] = bad
    v = _judged((0.1, -0.1), **cmd)
    assert v is not None and v.stops and v.status.value == "diverged"
    assert "non-finite command" in v.reason
    assert _judged((0.1, -0.1)) is None


def test_the_jackknife_verdict_names_the_worst_hitch():
    v = _judged((0.3, -1.8))  # |gamma_2| = 103 deg > 95 deg
    assert v.status.value == "jackknife" and "|gamma_2| = 103.1 deg" in v.reason, v.reason
    v = _judged((-1.75, 0.2))
    assert "|gamma_1| = 100.3 deg" in v.reason, v.reason
