"""The LQ baseline: steady turns, linearisation, Riccati solution, closed-loop stability, runs."""

import math
from pathlib import Path

import numpy as np
import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.controllers import chain, lq
from marv_mujoco.controllers.params import AvoidanceDesign, LqDesign, MarvGeometry
from marv_mujoco.runner import simulate

GEOM = MarvGeometry()
STUDIES = Path(__file__).resolve().parents[1] / "marv_mujoco" / "studies"
KMAX = chain.curvature_for_gamma_limit(AvoidanceDesign().steady_gamma_limit, GEOM)


@pytest.fixture(scope="module")
def sched():
    return lq.schedule(GEOM, LqDesign(), KMAX)


@pytest.mark.parametrize("kappa", [-0.8, -0.3, 0.0, 0.25, 0.5, 0.8])
def test_equilibrium_is_the_steady_turn_of_the_formula(kappa):
    x_eq, c_eq = lq.equilibrium(kappa, GEOM)
    assert lq.rates(x_eq, c_eq, kappa, GEOM) == pytest.approx(np.zeros(4), abs=1e-12)
    if kappa:
        # The PoI on curvature kappa: the last axle on sqrt(R^2 - b^2).
        r_last = math.sqrt(1 / kappa**2 - GEOM.poi_offset**2)
        want = chain.steady_state_gammas(1.0 / r_last, GEOM)
        assert np.abs(x_eq[2:]) == pytest.approx(want, abs=1e-9)
        assert np.sign(x_eq[2:]).tolist() == [np.sign(kappa)] * 2


@pytest.mark.parametrize("kappa", [-0.6, 0.0, 0.5])
def test_linearisation_matches_a_step_of_the_nonlinear_rates(kappa):
    x_eq, c_eq = lq.equilibrium(kappa, GEOM)
    A, B = lq.linearise(kappa, x_eq, c_eq, GEOM)
    scale = abs(lq.path_speed_per_unit(x_eq, c_eq, kappa, GEOM))
    rng = np.random.default_rng(3)
    dx, dc = 1e-4 * rng.normal(size=4), 1e-4
    nonlinear = lq.rates(x_eq + dx, c_eq + dc, kappa, GEOM) / scale
    assert A @ dx + B[:, 0] * dc == pytest.approx(nonlinear, abs=1e-7)


def test_riccati_solution_is_symmetric_positive_definite_and_solves_the_equation(sched):
    d = LqDesign()
    Q = np.diag([d.q_lateral, d.q_heading, d.q_gamma, d.q_gamma])
    R = np.array([[d.r_curvature]])
    for A, B in zip(sched.A, sched.B, strict=True):
        P = lq.care(A, B, Q, R)
        residual = A.T @ P + P @ A - P @ B @ np.linalg.inv(R) @ B.T @ P + Q
        assert np.abs(residual).max() < 1e-9 * max(1.0, np.abs(P).max())
        assert np.allclose(P, P.T) and np.linalg.eigvalsh(P).min() > 0


def test_closed_loop_is_stable_and_open_loop_is_not_over_the_schedule(sched):
    assert len(sched.kappa) == 21 and sched.kappa[10] == pytest.approx(0.0, abs=1e-15)
    for A, B, K in zip(sched.A, sched.B, sched.K, strict=True):
        closed = np.linalg.eigvals(A - B @ K[None, :]).real
        assert closed.max() < -0.5  # per metre of path
        assert np.linalg.eigvals(A).real.max() > 0.0  # reversing alone is unstable


def test_a_non_stabilisable_pair_is_refused():
    A = np.array([[1.0, 0.0], [0.0, 2.0]])
    B = np.array([[1.0], [0.0]])  # the second mode, unstable, is not reached
    with pytest.raises(ValueError, match="imaginary axis|stabilis"):
        lq.care(A, B, np.eye(2), np.eye(1))


def circle(backend, **init):
    sc = scn.load(str(STUDIES / "bases" / "open-circle.toml"))
    settings = {"run.backend": backend, "controller.kind": "lq",
                **{f"initial.{k}": v for k, v in init.items()}}
    return scn.with_settings(sc, settings, "test")


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_lq_on_the_2_m_circle(backend):
    res = simulate(circle(backend, lateral_offset=0.2))
    assert res.status.value == "completed", res.reason
    a = res.log.arrays()
    assert ("qpos" in a) == (backend == "mujoco")  # the backend asked for
    late = a["t"] >= 60.0
    assert a["path_error"][late].max() < 0.01
    r_last = math.sqrt(4.0 - GEOM.poi_offset**2)
    want = np.degrees(chain.steady_state_gammas(1.0 / r_last, GEOM))
    steady = np.degrees(np.abs(a["gamma"][late]).mean(axis=0))
    assert steady == pytest.approx(want, abs=0.5)


@pytest.mark.parametrize("count", [3, 7])
def test_the_schedule_has_exactly_the_curvatures_asked_for(count):
    # The recorded lq.curvatures is the number of gains the controller uses.
    s = lq.schedule(GEOM, LqDesign(curvatures=count), KMAX)
    assert len(s.kappa) == count and abs(s.kappa[count // 2]) < 1e-12  # the line


@pytest.mark.parametrize("count", [4, 2, 1, 0, -3, 1003, 999_999])
def test_curvatures_the_schedule_would_change_or_that_cost_minutes_are_refused(count):
    # Even counts were silently rounded up (4 ran 5); huge ones spent minutes in setup.
    msg = rf"lq.curvatures = {count}: must be an odd integer in 3\.\.1001$"
    with pytest.raises(ValueError, match=msg):
        lq.schedule(GEOM, LqDesign(curvatures=count), KMAX)
    with pytest.raises(scn.ScenarioError, match=msg):
        scn.with_settings(scn.load("paper-circle"), {"lq.curvatures": count}, "test")
    assert scn.with_settings(scn.load("paper-circle"), {"lq.curvatures": 1001},
                             "test").controller.lq.curvatures == 1001
