"""TrajectoryLog.record writes a row per dtype at once; values of other types and shapes."""

import dataclasses

import numpy as np
import pytest

from marv_mujoco import controller_kinds, log, runner
from marv_mujoco import scenario as scn


@pytest.fixture(scope="module")
def recorded():
    """A short kinematic paper run's record() arguments, and a fresh log for them."""
    sc = scn.load("paper-circle")
    sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, backend="kinematic",
                                                         duration=0.5))
    calls = []
    orig = log.TrajectoryLog.record

    def spy(self, *args):
        calls.append(args)
        return orig(self, *args)

    log.TrajectoryLog.record = spy
    try:
        res = runner.simulate(sc)
    finally:
        log.TrajectoryLog.record = orig
    signals = controller_kinds.load(sc.controller_spec.kind).signals

    def fresh():
        return log.TrajectoryLog(len(calls), sc.controller.geometry, sc.obstacles,
                                 signals=signals)
    return calls, fresh, res.log.arrays()


def test_each_key_is_a_view_of_one_buffer_per_dtype(recorded):
    _, fresh, _ = recorded
    lg = fresh()
    bufs = [b for b, _ in lg._groups]
    assert len(bufs) == 2
    for name, a in lg.data.items():
        assert sum(np.shares_memory(a, b) for b in bufs) == 1, name


def test_values_as_lists_tuples_and_numpy_scalars_log_the_same_numbers(recorded):
    calls, fresh, want = recorded
    lg = fresh()
    for state, out, extra, loop in calls:
        out = dataclasses.replace(out, q=[np.float64(v) for v in out.q],
                                  q_desired=tuple(out.q_desired.tolist()),
                                  avoidance_weight=np.float64(out.avoidance_weight),
                                  avoidance_active=np.bool_(out.avoidance_active))
        lg.record(state, out, extra, loop)
    got = lg.arrays()
    assert got.keys() == want.keys()
    for k in want:
        assert got[k].dtype == want[k].dtype and np.array_equal(got[k], want[k], equal_nan=True)


def test_a_nested_value_of_the_right_shape_is_written_key_by_key(recorded):
    calls, fresh, want = recorded
    lg = fresh()
    state, out, extra, loop = calls[0]
    lg.record(state, dataclasses.replace(out, q=[out.q[:3].tolist(), out.q[3:].tolist()]),
              extra, loop)
    assert np.array_equal(lg.arrays()["q"][0], want["q"][0])


def test_a_value_of_the_wrong_size_names_its_key(recorded):
    calls, fresh, _ = recorded
    lg = fresh()
    state, out, extra, loop = calls[0]
    with pytest.raises(ValueError, match="log key q: a value of shape \\(5,\\)"):
        lg.record(state, dataclasses.replace(out, q=out.q[:5]), extra, loop)
    assert lg.n == 0
