"""Sweep engines: identical results from serial, process-pool and Ray runs; resume; failed rows."""

import csv
import json
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from marv_mujoco.metrics import TIMING_KEYS
from marv_mujoco.sweep import load, run_sweep

from .conftest import slow_fixture


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))

TINY = """
[sweep]
name = "tiny"
base = "paper-circle"
seed = 11
samples = 2
[set]
"run.duration" = 12.0
[grid]
"run.backend" = ["kinematic", "mujoco"]
"control.path_speed" = [-0.15, -0.25]
[random]
"obstacles[0].x" = { uniform = [0.60, 0.75] }
"""


def start_and_stop(sweep, out, workers, after_rows, sig):
    """Start `marv-sim sweep` in a subprocess, send `sig` once `after_rows` runs are journalled."""
    # SIG_DFL in the child, so Python installs its KeyboardInterrupt handler even
    # where the tests run as a background job (which starts with SIGINT ignored).
    proc = subprocess.Popen([sys.executable, "-m", "marv_mujoco.cli", "sweep", str(sweep),
                             "--out", str(out), "--workers", str(workers), "--no-report"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    journal = out / "journal.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_file() and journal.read_text().count("\n") >= after_rows:
            break
        time.sleep(0.01)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    return proc.returncode, stderr


def csv_without_timing(path):
    rows = read_csv(path)
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]


@pytest.fixture(scope="module")
def tiny_spec(tmp_path_factory):
    p = tmp_path_factory.mktemp("sweep") / "tiny.toml"
    p.write_text(TINY)
    return load(p)


@pytest.fixture(scope="module")
@slow_fixture
def serial_csv(tiny_spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    res = run_sweep(tiny_spec, out, engine="local", workers=1, report=False)
    assert res.executed == 8 and res.skipped == 0 and not res.interrupted
    return csv_without_timing(out / "results.csv")


def test_tiny_sweep_rows_are_real_runs(serial_csv):
    assert len(serial_csv) == 8
    assert [r["index"] for r in serial_csv] == [str(i) for i in range(8)]
    assert {r["backend"] for r in serial_csv} == {"kinematic", "mujoco"}
    assert all(r["status"] == "completed" for r in serial_csv)
    # 12 s at |V_e| = 0.15 / 0.25 m/s from rest: the PoI moves along the path, never faster
    # than V_e asks and not much slower once the robots are up to speed (a physical check).
    for r in serial_csv:
        v = abs(float(r["control.path_speed"]))
        assert 0.7 * v * 12.0 < float(r["path_progress_m"]) < 1.02 * v * 12.0
    # MuJoCo rows carry the contact metrics, kinematic rows do not.
    for r in serial_csv:
        assert (r["collisions"] != "") == (r["backend"] == "mujoco")


def test_process_pool_gives_the_same_results_csv(tiny_spec, serial_csv, tmp_path):
    run_sweep(tiny_spec, tmp_path, engine="local", workers=2, report=False)
    assert csv_without_timing(tmp_path / "results.csv") == serial_csv


@pytest.mark.slow
def test_same_sweep_twice_gives_the_same_results_csv(tiny_spec, serial_csv, tmp_path):
    run_sweep(tiny_spec, tmp_path, engine="local", workers=1, report=False)
    assert csv_without_timing(tmp_path / "results.csv") == serial_csv


@pytest.mark.slow
def test_ray_engine_on_a_local_cluster_gives_the_same_results_csv(tiny_spec, serial_csv, tmp_path):
    pytest.importorskip("ray", reason="the [ray] extra is part of [test]")
    res = run_sweep(tiny_spec, tmp_path, engine="ray", workers=2, report=False)
    assert res.executed == 8
    assert csv_without_timing(tmp_path / "results.csv") == serial_csv


@pytest.mark.slow
def test_ray_engine_joins_an_existing_cluster(tiny_spec, serial_csv, tmp_path):
    pytest.importorskip("ray", reason="the [ray] extra is part of [test]")
    import socket
    from pathlib import Path

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ray_cli = str(Path(sys.executable).parent / "ray")
    # --block: the head lives as long as this process, and stopping it stops only this cluster
    # (`ray stop` would stop every Ray cluster on the machine).
    head = subprocess.Popen([ray_cli, "start", "--head", f"--port={port}", "--num-cpus=2",
                             "--include-dashboard=false", "--disable-usage-stats", "--block"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.2)
        res = run_sweep(tiny_spec, tmp_path, engine="ray", address=f"127.0.0.1:{port}",
                        report=False)
        # With a cluster running here, no address still means a local cluster of our own.
        own = run_sweep(tiny_spec, tmp_path / "own", engine="ray", workers=2, report=False)
    finally:
        head.terminate()
        head.wait(timeout=120)
    assert res.executed == 8 and own.executed == 8
    assert csv_without_timing(tmp_path / "results.csv") == serial_csv
    assert csv_without_timing(tmp_path / "own" / "results.csv") == serial_csv


@pytest.mark.slow
def test_killed_sweep_resumes_and_runs_only_the_missing_runs(tmp_path):
    sweep = tmp_path / "resume.toml"
    sweep.write_text(textwrap.dedent("""
        [sweep]
        base = "paper-circle"
        [set]
        "run.duration" = 25.0
        "run.backend" = "mujoco"
        [grid]
        "control.path_speed" = [-0.10, -0.12, -0.14, -0.16, -0.18, -0.20]
    """))
    out = tmp_path / "out"
    start_and_stop(sweep, out, 1, 2, signal.SIGKILL)
    journal = out / "journal.jsonl"
    finished = journal.read_text().count("\n")
    assert 2 <= finished < 6, "the sweep should have been killed midway"
    assert not (out / "results.csv").exists()  # killed before it could write anything else

    res = run_sweep(load(sweep), out, workers=1, report=False)
    assert res.skipped == finished
    assert res.executed == 6 - finished
    assert len(res.rows) == 6 and all(r["status"] == "completed" for r in res.rows)
    again = run_sweep(load(sweep), out, workers=1, report=False)
    assert again.executed == 0 and again.skipped == 6

    fresh = tmp_path / "fresh"
    run_sweep(load(sweep), fresh, workers=1, report=False)
    assert csv_without_timing(out / "results.csv") == csv_without_timing(fresh / "results.csv")


def test_raising_diverging_and_invalid_runs_are_failed_rows(tmp_path, monkeypatch):
    sweep = tmp_path / "bad.toml"
    sweep.write_text(textwrap.dedent("""
        [sweep]
        base = "paper-circle"
        [set]
        "run.duration" = 3.0
        "run.backend" = "kinematic"
        "run.divergence_path_error" = 0.2
        [grid]
        "initial.lateral_offset" = [0.0, 0.3]
        "control.path_speed" = [-0.15, -0.2]
        "obstacles[0].x" = [0.684, 2.0]
    """))
    from marv_mujoco import runner

    real = runner.simulate

    def flaky(sc, **kw):
        if sc.controller.path_speed == -0.2 and sc.initial.lateral_offset == 0.0:
            raise FloatingPointError("injected failure")
        return real(sc, **kw)

    monkeypatch.setattr(runner, "simulate", flaky)
    res = run_sweep(load(sweep), tmp_path / "out", workers=1)
    rows = {(r["initial.lateral_offset"], r["control.path_speed"], r["obstacles[0].x"]): r
            for r in res.rows}
    assert len(rows) == 8
    assert rows[(0.0, -0.15, 0.684)]["status"] == "completed"
    err = rows[(0.0, -0.2, 0.684)]
    assert err["status"] == "error" and "FloatingPointError: injected failure" in err["reason"]
    div = rows[(0.3, -0.15, 0.684)]
    assert div["status"] == "diverged" and "0.30 m from the path" in div["reason"]
    assert div["success"] is False
    csv_rows = read_csv(tmp_path / "out" / "results.csv")
    assert {r["status"] for r in csv_rows} == {"completed", "error", "diverged"}
    assert "injected failure" in (tmp_path / "out" / "report.md").read_text()


def test_invalid_combination_is_recorded_not_run(tmp_path):
    sweep = tmp_path / "inv.toml"
    sweep.write_text(textwrap.dedent("""
        [sweep]
        base = "paper-circle"
        [set]
        "run.duration" = 2.0
        "run.backend" = "kinematic"
        [grid]
        "obstacles[0].y" = [-1.8794, 0.5]
        "obstacles[0].x" = [2.0]
    """))
    res = run_sweep(load(sweep), tmp_path / "out", workers=1, report=False)
    st = [r["status"] for r in res.rows]
    assert st == ["completed", "invalid"]
    assert "overlaps the initial MARV pose" in res.rows[1]["reason"]


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.slow
def test_ctrl_c_keeps_finished_runs_and_exits_130(tmp_path, workers):
    sweep = tmp_path / "int.toml"
    sweep.write_text(textwrap.dedent("""
        [sweep]
        base = "paper-circle"
        [set]
        "run.duration" = 30.0
        "run.backend" = "mujoco"
        [grid]
        "control.path_speed" = [-0.10, -0.11, -0.12, -0.13, -0.14, -0.15, -0.16, -0.17, -0.18,
                                -0.19, -0.20, -0.21]
    """))
    out = tmp_path / "out"
    rc, stderr = start_and_stop(sweep, out, workers, 1, signal.SIGINT)
    journal = out / "journal.jsonl"
    assert rc == 130, stderr
    assert "Traceback" not in stderr and "rerun the same command" in stderr
    # Unique keys: a row handed over at the instant of Ctrl-C may be journalled twice.
    finished = len({json.loads(line)["key"] for line in journal.read_text().splitlines()})
    # A pool has its workers' runs and a few queued ones in flight; those finish, no more.
    assert 1 <= finished < 12
    rows = read_csv(out / "results.csv")  # written on the way out
    assert len(rows) == finished and all(r["status"] == "completed" for r in rows)
    res = run_sweep(load(sweep), out, workers=1, report=False)
    assert res.skipped == finished and res.executed == 12 - finished


@pytest.mark.slow
def test_keep_outputs_writes_each_run_and_matches_its_row(tmp_path):
    import json as _json

    import numpy as np

    sweep = tmp_path / "keep.toml"
    sweep.write_text(textwrap.dedent("""
        [sweep]
        base = "paper-circle"
        keep_outputs = true
        [set]
        "run.duration" = 4.0
        "run.backend" = "mujoco"
        [grid]
        "ground.friction" = [1.0, 0.4]
        "shape.rho" = [1.2, 1.8]
        "formation.K1f" = [[1.0, 1.0, 1.0, 2.0, 2.0, 2.0]]
    """))
    res = run_sweep(load(sweep), tmp_path / "out", workers=1, report=False)
    assert len(res.rows) == 4 and all(r["status"] == "completed" for r in res.rows)
    for r in res.rows:
        folder = tmp_path / "out" / "runs" / f"{r['index']:05d}-{r['key']}"
        summary = _json.loads((folder / "summary.json").read_text())
        assert summary["status"] == r["status"]
        with np.load(folder / "trajectory.npz") as z:
            # The row's metric, recomputed from the kept trajectory itself.
            rms = float(np.sqrt(np.mean(z["path_error"] ** 2)))
            assert r["path_error_rms_m"] == pytest.approx(rms, rel=1e-12)
            # The swept formation shape reached the run: rho settles near its reference.
            assert abs(z["q"][-1, 3] - r["shape.rho"]) < 0.05
        assert f"friction = {r['ground.friction']}" in (folder / "scenario.toml").read_text()
