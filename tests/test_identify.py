"""marv-sim identify: the MuJoCo models reproduce eq. (7) and Table 1."""

import dataclasses
import json
import subprocess
import sys

import pytest

from marv_mujoco.controllers.params import BebopModel, PioneerModel
from marv_mujoco.identify import IdentResult, identify_bebop, identify_pioneer, main_identify

from .conftest import slow_fixture


@pytest.fixture(scope="module", params=[0, 1], ids=lambda s: f"seed{s}")
@slow_fixture
def pioneer(request):
    return identify_pioneer(request.param)


@pytest.fixture(scope="module", params=[0, 1], ids=lambda s: f"seed{s}")
@slow_fixture
def bebop(request):
    return identify_bebop(request.param)


def test_result_is_a_frozen_record(pioneer, bebop):
    for r, n, paper in ((pioneer, 6, PioneerModel().theta), (bebop, 8, BebopModel().K)):
        assert isinstance(r, IdentResult)
        assert len(r.names) == len(r.identified) == len(r.relative_error) == n
        assert r.paper == paper
        for p, i, e in zip(r.paper, r.identified, r.relative_error, strict=True):
            assert e == pytest.approx((i - p) / p)
    assert pioneer.robot == "pioneer" and bebop.robot == "bebop"
    assert pioneer.names[0] == "theta1" and bebop.names[-1] == "K8"
    with pytest.raises(dataclasses.FrozenInstanceError):
        pioneer.robot = "x"


def test_pioneer_main_parameters_within_5_percent(pioneer):
    # The fit achieves +1.2, +1.0, -3.4 and -2.4 % (theta4 and theta6 low: a first-order
    # fit of a filter-plus-servo drive is biased); 5 % keeps a margin over both seeds.
    for i in (0, 1, 3, 5):  # theta1, theta2, theta4, theta6
        assert abs(pioneer.relative_error[i]) < 0.05, (pioneer.names[i], pioneer.identified[i])


def test_pioneer_cross_terms_are_the_models_own_none(pioneer):
    """The MuJoCo drive realises only eq. (6)'s linear part: its own theta3 and theta5 are 0.

    What the fit finds is the servo lag's residual, |theta3| < 1e-3 and |theta5| < 0.03:
    so at this excitation a cross term of the paper's size (0.004, -0.008) could not be
    told from zero, and the test does not pretend to identify it.
    """
    assert abs(pioneer.identified[2]) < 1e-3, pioneer.identified[2]
    assert abs(pioneer.identified[4]) < 0.03, pioneer.identified[4]


def test_bebop_within_1_percent(bebop):
    # The fit achieves 0.01-0.27 %.
    for name, e in zip(bebop.names, bebop.relative_error, strict=True):
        assert abs(e) < 0.01, (name, e)


def test_step_time_constants_match_identified_model(pioneer, bebop):
    assert set(pioneer.time_constants) == {"theta1/theta4", "theta2/theta6"}
    assert set(bebop.time_constants) == {"1/K2", "1/K4", "1/K6", "1/K8"}
    # Measured step rise times against the identified first-order models: within 3.6 %
    # (Pioneer) and 0.05 % (Bebop); bounds of 5 % and 0.5 %.
    for res, rel in ((pioneer, 0.05), (bebop, 0.005)):
        for name, (measured, model) in res.time_constants.items():
            assert measured > 0 and model > 0, name
            assert measured == pytest.approx(model, rel=rel), name


@pytest.mark.slow
def test_same_seed_same_result():
    assert identify_bebop(3) == identify_bebop(3)


@pytest.mark.slow
def test_main_identify_all_json(capsys):
    assert main_identify("all", as_json=True) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"pioneer", "bebop"}
    assert len(doc["pioneer"]["identified"]) == 6 and len(doc["bebop"]["identified"]) == 8
    assert set(doc["bebop"]["time_constants_s"]["1/K2"]) == {"measured", "model"}


def test_main_identify_table(capsys):
    assert main_identify("bebop") == 0
    out = capsys.readouterr().out
    assert "K1" in out and "K8" in out and "1/K8" in out and "theta" not in out


def test_main_identify_rejects_unknown_robot():
    with pytest.raises(ValueError, match="unknown robot"):
        main_identify("husky")


def run_identify(*args):
    return subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "identify", *args],
                          capture_output=True, text=True)


@pytest.mark.slow
def test_cli_json():
    r = run_identify("--robot", "pioneer", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert set(doc) == {"pioneer"}
    assert doc["pioneer"]["names"] == [f"theta{i}" for i in range(1, 7)]


def test_cli_unknown_robot_exits_2():
    r = run_identify("--robot", "foo")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "invalid choice" in r.stderr


def test_the_cli_offers_identifys_robots_and_loads_no_simulator_to_parse():
    """identify.ROBOTS is the one list: the CLI's --robot choices are it, and reading it
    (importing the CLI) does not import mujoco."""
    from marv_mujoco.cli import _build_parser
    from marv_mujoco.identify import ROBOTS
    for robot in ROBOTS:
        assert _build_parser().parse_args(["identify", "--robot", robot]).robot == robot
    action = next(a for a in _build_parser()._subparsers._group_actions[0].choices["identify"]
                  ._actions if "--robot" in a.option_strings)
    assert tuple(action.choices) == ROBOTS
    code = "import sys, marv_mujoco.cli; sys.exit('mujoco' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
