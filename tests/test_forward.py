"""Forward driving: the look-ahead point's kinematics, the hitch dynamics' stability, closed loops."""

import math

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import chain, forward
from marv_mujoco.controllers.params import MarvGeometry
from marv_mujoco.runner import simulate

GEOM = MarvGeometry()


def tractor_radius_to_gammas(radius: float, geom=GEOM) -> np.ndarray:
    """The steady-turn formula (chain.steady_state_gammas) for a tractor axle on `radius`."""
    r = radius
    for lp, li in zip(geom.hitch_offsets, geom.trailer_lengths, strict=True):
        r = math.sqrt(r * r + lp * lp - li * li)
    return chain.steady_state_gammas(1.0 / r, geom)


@pytest.mark.parametrize("psi0", np.linspace(-3.0, 3.0, 7))
@pytest.mark.parametrize("d", [0.05, 0.15, 0.4])
def test_point_map_inverse_inverts_the_look_ahead_kinematics(psi0, d):
    rng = np.random.default_rng(int(100 * psi0 + 10 * d) % 2**32)
    u, w = rng.normal(size=2)
    h = 1e-6

    def point(x, y, psi):
        return np.array([x + d * math.cos(psi), y + d * math.sin(psi)])

    # P_dot by central differences of the unicycle moving for +-h.
    def moved(t):
        return point(u * math.cos(psi0) * t, u * math.sin(psi0) * t, psi0 + w * t)
    p_dot = (moved(h) - moved(-h)) / (2 * h)
    assert forward.point_map_inverse(psi0, d) @ p_dot == pytest.approx([u, w], abs=1e-6)


@pytest.mark.parametrize("radius", [math.inf, 4.0, 2.0, 1.0])
def test_steady_turn_gammas_are_an_equilibrium_of_the_hitch_dynamics(radius):
    gam = np.zeros(2) if math.isinf(radius) else tractor_radius_to_gammas(radius)
    w = 0.0 if math.isinf(radius) else 0.15 / radius
    assert forward.hitch_rates(0.15, w, gam, GEOM) == pytest.approx([0.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("speed", [0.15, 0.3])
@pytest.mark.parametrize("radius", [math.inf, 2.0, 1.0])
def test_linearised_hitch_dynamics_are_stable_forward_and_unstable_reversing(speed, radius):
    gam = np.zeros(2) if math.isinf(radius) else tractor_radius_to_gammas(radius)
    w = 0.0 if math.isinf(radius) else speed / radius
    fwd = np.linalg.eigvals(forward.hitch_jacobian(speed, w, gam, GEOM)).real
    rev = np.linalg.eigvals(forward.hitch_jacobian(-speed, -w, gam, GEOM)).real
    assert fwd.max() < -0.25 * speed / 0.15
    assert rev.min() > 0.25 * speed / 0.15
    if math.isinf(radius):  # the analytic straight-chain pole, -u / L_i
        assert sorted(fwd) == pytest.approx([-speed / 0.455] * 2, rel=1e-6)


def forward_scenario(kind, speed, backend):
    doc = {"run": {"backend": backend, "duration": 120.0, "name": "fwd"},
           "control": {"path_speed": speed},
           "path": {"kind": kind, "radius": 2.0} if kind == "circle" else {"kind": "line"},
           "initial": {"lateral_offset": 0.2}}
    return scn.parse(doc, "test")


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
@pytest.mark.parametrize("speed", [0.15, 0.3])
@pytest.mark.parametrize("kind", ["line", "circle"])
def test_forward_tracking(kind, speed, backend):
    sc = forward_scenario(kind, speed, backend)
    res = simulate(sc)
    assert res.status.value == "completed", res.reason  # no jackknife in 120 s
    a = res.log.arrays()
    assert a["path_error"][0] == pytest.approx(0.2, abs=1e-9)  # the axle starts 0.2 m off
    late = a["t"] >= 30.0
    assert a["path_error"][late].max() < 0.01
    want = np.zeros(2) if kind == "line" else tractor_radius_to_gammas(2.0)
    steady = np.degrees(a["gamma"][a["t"] >= 100.0].mean(axis=0))
    assert steady == pytest.approx(np.degrees(want), abs=0.5)
    # The UAV's formation point is the leading element: the tractor's axle.
    assert a["q"][-1, :2] == pytest.approx(a["tractor_pose"][-1, :2], abs=1e-12)
    # The trailers follow without folding.
    assert np.degrees(np.abs(a["gamma"])).max() < 35.0


def test_forward_starts_with_the_axle_on_the_path():
    sc = scn.parse({"run": {"backend": "kinematic", "name": "f"}, "control": {"path_speed": 0.2},
                    "path": {"kind": "circle", "radius": 2.0}, "initial": {"path_s": 1.0}},
                   "test")
    tractor, gamma, _uav, yaw = scn.initial_conditions(sc)
    assert math.hypot(*tractor[:2]) == pytest.approx(2.0, abs=1e-12)
    assert tractor[2] == pytest.approx(0.5 + math.pi / 2, abs=1e-12) and yaw == tractor[2]
    assert np.all(gamma == 0.0)
