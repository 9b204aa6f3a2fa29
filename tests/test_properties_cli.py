"""Properties of the CLI's overrides and of render's log validator (hypothesis, derandomized).

- A value set from the command line is accepted exactly when the same value
  written in the scenario file is, with the same resolved scenario: a flag can
  never set what the file could not.
- Any change to a sound log that breaks its schema is named by the validator,
  and ``log.load`` raises nothing but ``LogError`` on any file.
"""

import copy
import math
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from marv_mujoco import cli, log
from marv_mujoco import scenario as scn
from marv_mujoco.runner import simulate

PROPERTY = settings(max_examples=150, derandomize=True, database=None,
                    deadline=timedelta(seconds=5),
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
BASE = scn.load("paper-circle")

durations = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-10 ** 12, 10 ** 12).map(float),
    st.sampled_from([0.1, 1.0, 1.05, 110.0, 1e-9, 1e6, 1e7, 0.30000000000000004]),
    st.integers(1, 2000).map(lambda k: k * 0.1))


def _through_the_file(settings_: dict):
    doc = copy.deepcopy(BASE.raw)
    for key, value in settings_.items():
        scn.set_key(doc, key, value)
    return scn.parse(doc, "file")


def _outcome(fn):
    try:
        return fn(), None
    except scn.ScenarioError as exc:
        return None, str(exc)


@PROPERTY
@given(durations, st.sampled_from([None, "kinematic", "mujoco"]),
       st.booleans(), st.booleans())
@example(float("inf"), None, False, False)
@example(1e300, None, False, False)
@example(1e-9, "kinematic", False, False)
@example(1e6, "mujoco", True, True)
@pytest.mark.slow
def test_a_cli_override_is_accepted_exactly_when_the_file_would_be(duration, backend,
                                                                   no_avoidance, no_gain):
    argv = ["run", f"--duration={duration!r}"]
    if backend:
        argv += ["--backend", backend]
    if no_avoidance:
        argv.append("--no-avoidance")
    if no_gain:
        argv.append("--no-gain-adjustment")
    args = cli._build_parser().parse_args(argv)
    via_cli, cli_error = _outcome(lambda: cli._scenario(args))
    settings_ = {"run.duration": duration}
    if backend:
        settings_["run.backend"] = backend
    if no_avoidance:
        settings_["ablation.avoidance"] = False
    if no_gain:
        settings_["ablation.gain_adjustment"] = False
    via_file, file_error = _outcome(lambda: _through_the_file(settings_))
    assert (via_cli is None) == (via_file is None), (cli_error, file_error)
    if via_cli is not None:
        assert via_cli.run == via_file.run and via_cli.controller == via_file.controller
        assert via_cli.run.duration == duration
    else:
        assert "--duration" in cli_error or "--backend" in cli_error, cli_error
        assert len(cli_error.splitlines()) == 1 and len(cli_error) < 600


@pytest.fixture(scope="module")
def sound_log():
    sc = scn.with_settings(BASE, {"run.backend": "kinematic", "run.duration": 2.0}, "test")
    return sc, simulate(sc).log.arrays()


def test_the_sound_log_has_no_problems(sound_log):
    sc, arrays = sound_log
    assert log.validate(arrays, 2, len(sc.obstacles)) == []


KEYS = sorted(k.name for k in log.SCHEMA if k.source in (log.EVERY_RUN, log.STATIC))
MUTATIONS = ("drop", "add_row", "drop_row", "widen", "to_int", "to_str", "reverse_t",
             "nan_t", "repeat_t", "rename", "empty", "scalar")


@st.composite
def mutated(draw, arrays):
    a = {k: v.copy() for k, v in arrays.items()}
    kind = draw(st.sampled_from(MUTATIONS))
    key = draw(st.sampled_from(KEYS))
    static = log.BY_NAME[key].source == log.STATIC
    if kind == "drop":
        a.pop(key)
    elif kind == "add_row" and not static:
        a[key] = np.concatenate([a[key], a[key][-1:]])
    elif kind == "drop_row" and not static:
        a[key] = a[key][:-1]
    elif kind == "widen":
        a[key] = np.concatenate([a[key], a[key]], axis=-1) if a[key].ndim > 1 \
            else a[key][:, None].repeat(2, 1)
    elif kind == "to_int":
        a[key] = a[key].astype(np.int64)
    elif kind == "to_str":
        a[key] = a[key].astype(str)
    elif kind == "reverse_t":
        a["t"] = a["t"][::-1].copy()
    elif kind == "nan_t":
        a["t"][draw(st.integers(0, len(a["t"]) - 1))] = math.nan
    elif kind == "repeat_t":
        i = draw(st.integers(1, len(a["t"]) - 1))
        a["t"][i] = a["t"][i - 1]
    elif kind == "rename":
        a[key + "_x"] = a.pop(key)
    elif kind == "empty":
        a = {k: (v if log.BY_NAME[k].source == log.STATIC else v[:0]) for k, v in a.items()}
    elif kind == "scalar":
        a[key] = np.asarray(1.0)
    else:  # add/drop a row of a static key changes nothing: make it a real change
        a.pop(key)
    return a


@PROPERTY
@given(st.data())
def test_every_break_of_the_schema_is_named(sound_log, data):
    sc, arrays = sound_log
    bad = data.draw(mutated(arrays))
    assert log.validate(bad, 2, len(sc.obstacles)) != []


@PROPERTY
@given(st.data())
def test_load_raises_only_log_errors_on_any_file(sound_log, tmp_path_factory, data):
    sc, arrays = sound_log
    path = tmp_path_factory.mktemp("npz") / "trajectory.npz"
    bad = data.draw(mutated(arrays))
    np.savez(path, **bad)
    raw = path.read_bytes()
    cut = data.draw(st.integers(0, len(raw)))
    if data.draw(st.booleans()):
        path.write_bytes(raw[:cut])  # and truncated, too
    with pytest.raises(log.LogError):
        log.load(path, sc)
