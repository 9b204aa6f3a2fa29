"""The trajectory schema is one table: allocation, records and docs all come from it."""

from pathlib import Path

import numpy as np

from marv_mujoco import log
from marv_mujoco.controllers import interface

ROOT = Path(__file__).resolve().parents[1]
def test_the_schema_table_is_in_the_docs():
    assert "<!-- generated: trajectory-schema -->" in (ROOT / "docs" / "outputs.md").read_text()


def test_every_key_of_every_run_has_a_source_and_the_others_none():
    names = [k.name for k in log.SCHEMA]
    assert len(names) == len(set(names))
    for k in log.SCHEMA:
        assert (k.value is not None) == (k.source in (log.EVERY_RUN, log.CONTROLLER,
                                                      log.CHAIN_TASK, log.PERCEPTION)), k.name
        assert k.dtype in ("float", "bool") and k.meaning
        # A controller's keys read one signal the interface knows; the others read none.
        assert (k.signal is not None) == (k.source == log.CONTROLLER
                                          or k.name == "chain_avoidance_weight"), k.name
        assert k.signal is None or k.signal in interface.SIGNALS


def _check_against_schema(arrays, sc, sources):
    n, m = sc.controller.geometry.n_trailers, len(sc.obstacles)
    want = {k.name for k in log.SCHEMA if k.source in sources}
    assert set(arrays) == want
    rows = len(arrays["t"])
    for name, a in arrays.items():
        key = log.BY_NAME[name]
        shape = log.row_shape(key, n, m, nq=a.shape[-1] if name == "qpos" else None)
        assert a.shape == (shape if key.source == log.STATIC else (rows, *shape)), name
        assert a.dtype == (bool if key.dtype == "bool" else np.float64), name
        if key.dtype == "float" and key.source != log.STATIC:
            assert np.all(np.isfinite(a)), f"{name} left unfilled"


def test_a_kinematic_run_writes_exactly_the_common_keys(paper_run):
    sc, result = paper_run
    _check_against_schema(result.log.arrays(), sc, {log.EVERY_RUN, log.CONTROLLER, log.STATIC})


def test_a_mujoco_run_writes_the_common_and_the_mujoco_keys(paper_run_mujoco):
    sc, result = paper_run_mujoco
    _check_against_schema(result.log.arrays(), sc, {log.EVERY_RUN, log.CONTROLLER, log.STATIC,
                                                    log.MUJOCO})


def test_a_run_with_the_chain_task_also_writes_its_keys():
    from marv_mujoco import scenario as scn
    from marv_mujoco.runner import simulate
    sc = scn.with_settings(scn.load("inside-corner"),
                           {"run.backend": "kinematic", "run.duration": 20.0}, "test")
    arrays = simulate(sc).log.arrays()
    _check_against_schema(arrays, sc, {log.EVERY_RUN, log.CONTROLLER, log.STATIC,
                                                     log.CHAIN_TASK})
    w = arrays["chain_avoidance_weight"]
    assert w.min() == 0.0 and w.max() == 1.0  # the pillar engages the task fully
