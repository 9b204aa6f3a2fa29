"""Run safety: atomic outputs, no silent overwrite, Ctrl-C keeps the log."""

import dataclasses
import json
import os
import re
import signal
import subprocess
import sys

import matplotlib.image
import numpy as np
import pytest

from marv_mujoco import atomic, log, outputs, plots
from marv_mujoco import scenario as scn
from marv_mujoco.runner import simulate

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "marv_mujoco.cli", *args],
                          capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def short_run():
    """A 3 s kinematic run of the paper scenario (in memory)."""
    sc = scn.load("paper-circle")
    sc = dataclasses.replace(sc, run=dataclasses.replace(sc.run, backend="kinematic",
                                                         duration=3.0))
    return sc, simulate(sc)


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if ".tmp" in p.name)


class KilledMidWriteError(RuntimeError):
    pass


def crash_after_partial_bytes(real):
    """A writer that puts the first half of the real bytes on disk, then raises."""
    def writer(path, *args, **kwargs):
        real(path, *args, **kwargs)
        with open(path, "rb+") as f:
            f.truncate(os.path.getsize(path) // 2)
        raise KilledMidWriteError("killed mid-write")
    return writer


# --- atomic writes -------------------------------------------------------------------

def test_a_crash_mid_write_leaves_no_file_under_the_final_name(tmp_path):
    final = tmp_path / "trajectory.npz"
    with pytest.raises(KilledMidWriteError), atomic.atomic_path(final) as tmp:
        crash_after_partial_bytes(np.savez_compressed)(tmp, a=np.arange(1000))
    assert not final.exists()
    assert leftovers(tmp_path) == []


def test_a_crash_mid_write_keeps_the_previous_complete_file(tmp_path):
    final = tmp_path / "trajectory.npz"
    log.save_npz(final, {"t": np.arange(10.0)})
    before = final.read_bytes()
    with pytest.raises(KeyboardInterrupt), atomic.atomic_path(final) as tmp:
        with open(tmp, "wb") as f:
            f.write(before[:7])
        raise KeyboardInterrupt
    assert final.read_bytes() == before
    np.testing.assert_array_equal(np.load(final)["t"], np.arange(10.0))
    assert leftovers(tmp_path) == []


def test_atomic_files_get_the_umask_mode_not_mkstemps_0600(tmp_path):
    atomic.write_text(tmp_path / "a.txt", "x")
    mask = os.umask(0o022)
    os.umask(mask)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~mask


def test_write_run_crash_in_trajectory_keeps_old_run_and_no_summary(short_run, tmp_path,
                                                                    monkeypatch):
    sc, result = short_run
    outputs.write_run(result, sc, tmp_path, plots=False)
    old = np.load(tmp_path / "trajectory.npz")["t"]
    monkeypatch.setattr(log.np, "savez_compressed",
                        crash_after_partial_bytes(np.savez_compressed))
    with pytest.raises(KilledMidWriteError):
        outputs.write_run(result, sc, tmp_path, plots=False)
    # The earlier trajectory is intact; the earlier summary is gone, because it
    # would vouch for files this attempt was replacing.
    np.testing.assert_array_equal(np.load(tmp_path / "trajectory.npz")["t"], old)
    assert not (tmp_path / "summary.json").exists()
    assert leftovers(tmp_path) == []


@pytest.mark.slow
def test_interrupt_while_plotting_writes_an_interrupted_summary(short_run, tmp_path,
                                                               monkeypatch):
    sc, result = short_run
    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(plots, "_fig_gains", interrupted)
    summary = outputs.write_run(result, sc, tmp_path, plots=True)
    assert summary["status"] == "interrupted" and "figures" in summary["reason"]
    assert summary["figures"] == ["fig3a_xy.png", "fig3b_formation_errors.png"]
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["status"] == "interrupted"
    assert on_disk["figures"] == summary["figures"]
    assert sorted(p.name for p in tmp_path.glob("*.png")) == summary["figures"]
    for name in summary["figures"]:
        assert matplotlib.image.imread(tmp_path / name).shape[2] in (3, 4)
    assert len(np.load(tmp_path / "trajectory.npz")["t"]) == len(result.log.arrays()["t"])
    assert leftovers(tmp_path) == []


@pytest.mark.slow
def test_every_output_of_a_run_is_complete(short_run, tmp_path):
    sc, result = short_run
    outputs.write_run(result, sc, tmp_path, plots=True)
    with np.load(tmp_path / "trajectory.npz") as z:
        assert all(z[k].shape[:1] == (31,) for k in ("t", "poi", "gamma"))
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert len(summary["figures"]) == 4
    for name in summary["figures"]:
        assert (tmp_path / name).read_bytes()[:8] == PNG_SIGNATURE
        matplotlib.image.imread(tmp_path / name)
    assert scn.load(str(tmp_path / "scenario.toml")).controller == sc.controller
    assert leftovers(tmp_path) == []


def test_cli_interrupted_while_writing_the_trajectory_exits_130(tmp_path, monkeypatch, capsys):
    from marv_mujoco import cli

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(log.np, "savez_compressed", interrupted)
    rc = cli.main(["run", "--backend", "kinematic", "--duration", "1", "--no-plots", "--quiet",
                   "--out", str(tmp_path)])
    assert rc == 130 and "interrupted" in capsys.readouterr().err
    assert not (tmp_path / "summary.json").exists()
    assert not (tmp_path / "trajectory.npz").exists() and leftovers(tmp_path) == []


def test_log_arrays_drop_a_backend_row_logged_ahead_of_an_interrupt(short_run):
    sc, result = short_run
    lg = log.TrajectoryLog(5, sc.controller.geometry, sc.obstacles)
    lg.extra["contact"] = np.stack([np.zeros(2), np.ones(2), np.ones(2)])  # 2 rows written ...
    lg.n = 1                                          # ... but only 1 complete row
    assert lg.arrays()["contact"].shape == (1, 2)


# --- no silent overwrite -------------------------------------------------------------

@pytest.mark.slow
def test_run_refuses_a_non_empty_folder_without_force(tmp_path):
    out = tmp_path / "o"
    args = ("run", "--backend", "kinematic", "--duration", "1", "--no-plots", "--quiet",
            "--out", str(out))
    assert cli(*args).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    r = cli(*args)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [
        f"marv-sim: error: --out = {str(out)!r}: folder exists and is not empty; "
        "pass --force to overwrite it"]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    r = cli(*args, "--force")
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"


def test_run_accepts_an_existing_empty_folder(tmp_path):
    r = cli("run", "--backend", "kinematic", "--duration", "1", "--no-plots", "--quiet",
            "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "summary.json").is_file()


def test_force_replaces_a_mujoco_runs_model_with_a_kinematic_run(tmp_path):
    (tmp_path / "model.xml").write_text("<mujoco/>")
    r = cli("run", "--backend", "kinematic", "--duration", "1", "--no-plots", "--quiet",
            "--out", str(tmp_path), "--force")
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "model.xml").exists()  # not this run's


@pytest.mark.slow
def test_compare_refuses_a_non_empty_folder_without_force(tmp_path):
    (tmp_path / "comparison.json").write_text("{}")
    r = cli("compare", "--duration", "1", "--out", str(tmp_path))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert str(tmp_path) in r.stderr and "--force" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert (tmp_path / "comparison.json").read_text() == "{}"


def test_render_refuses_to_replace_a_video_without_force(short_run, tmp_path):
    sc, result = short_run
    outputs.write_run(result, sc, tmp_path, plots=False)
    (tmp_path / "video.mp4").write_bytes(b"earlier video")
    r = cli("render", str(tmp_path / "trajectory.npz"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [
        f"marv-sim: error: --video = {str(tmp_path / 'video.mp4')!r}: file exists; "
        "pass --force to overwrite it"]
    assert (tmp_path / "video.mp4").read_bytes() == b"earlier video"


def test_run_refuses_an_explicit_existing_video_without_force(tmp_path):
    video = tmp_path / "v.mp4"
    video.write_bytes(b"x")
    r = cli("run", "--duration", "1", "--video", str(video), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "--force" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_compare_interrupted_keeps_that_run_and_writes_no_comparison(tmp_path, monkeypatch,
                                                                   capsys):
    from marv_mujoco import cli, compare
    from marv_mujoco.status import RunStatus

    real = compare.simulate

    def interrupted_run(sc):
        return dataclasses.replace(real(sc), status=RunStatus.INTERRUPTED,
                                   reason="interrupted at t = 1.0 s")

    monkeypatch.setattr(compare, "simulate", interrupted_run)
    rc = cli.main(["compare", "--duration", "1", "--out", str(tmp_path)])
    assert rc == 130 and "interrupted" in capsys.readouterr().err
    summary = json.loads((tmp_path / "kinematic" / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert not (tmp_path / "mujoco").exists() and not (tmp_path / "comparison.json").exists()


# --- Ctrl-C --------------------------------------------------------------------------

@pytest.mark.slow
def test_sigint_keeps_the_log_and_exits_130(tmp_path):
    """A real Ctrl-C (SIGINT) in the middle of a MuJoCo run."""
    out = tmp_path / "run"
    # SIG_DFL in the child, so Python installs its KeyboardInterrupt handler even
    # where this test runs as a background job (which starts with SIGINT ignored).
    p = subprocess.Popen(
        [sys.executable, "-m", "marv_mujoco.cli", "run", "paper-circle", "--backend", "mujoco",
         "--out", str(out), "--no-plots"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen = b""
    try:
        # Wait until it is well into the simulation: progress past 3 %.
        while True:
            chunk = os.read(p.stderr.fileno(), 4096)
            assert chunk, f"exited before simulating: {seen.decode()}"
            seen += chunk
            pct = re.findall(rb"simulating:\s+(\d+)%", seen)
            if pct and float(pct[-1]) > 3.0:
                break
        p.send_signal(signal.SIGINT)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    stderr = (seen + stderr).decode()
    assert p.returncode == 130, stderr
    assert "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and "interrupted at t =" in summary["reason"]
    assert b"interrupted" in stdout
    full = round(scn.load("paper-circle").run.duration / 0.1) + 1
    with np.load(out / "trajectory.npz") as z:
        rows = len(z["t"])
        assert 1 < rows < full
        assert all(len(z[k]) == rows for k in z.files if k not in ("obstacles", "obstacles_believed"))
        assert np.all(np.isfinite(z["poi"]))
    assert (out / "model.xml").is_file() and leftovers(out) == []


@pytest.mark.parametrize("where", ["rename", "mid-write"])
def test_write_bytes_touches_the_final_name_only_when_the_file_is_whole(tmp_path, monkeypatch,
                                                                        where):
    final = tmp_path / "summary.json"
    final.write_bytes(b"old and complete")

    def disk_full(*_a, **_k):
        raise OSError(28, "No space left on device")

    if where == "rename":
        monkeypatch.setattr(atomic.os, "replace", disk_full)
    else:
        monkeypatch.setattr(atomic, "_fsync_file", disk_full)
    with pytest.raises(OSError, match="No space"):
        atomic.write_bytes(final, b"new")
    assert final.read_bytes() == b"old and complete"
    assert leftovers(tmp_path) == []


ONE_RUN_SWEEP = """
[sweep]
name = "one"
base = "paper-circle"
[set]
"run.backend" = "kinematic"
"run.duration" = 2.0
"""


def _fail_for(name, monkeypatch, where):
    """Make the atomic write of the file called `name` fail at `where`; others go through."""
    real_replace, real_fsync = atomic.os.replace, atomic._fsync_file

    def replace(src, dst, *a, **k):
        if os.path.basename(dst) == name:
            raise OSError(28, "No space left on device")
        return real_replace(src, dst, *a, **k)

    def fsync(path):
        # The temporary keeps the final stem: ".summary.XXXX.tmp.json".
        if os.path.basename(path).startswith(f".{os.path.splitext(name)[0]}."):
            raise OSError(5, "Input/output error")
        return real_fsync(path)

    monkeypatch.setattr(atomic.os, "replace", replace) if where == "rename" else \
        monkeypatch.setattr(atomic, "_fsync_file", fsync)


def _write_one(name, out, short_run):
    sc, result = short_run
    if name in ("summary.json", "scenario.toml"):
        outputs.write_run(result, sc, out, plots=False)
    elif name == "model.xml":
        from marv_mujoco.runner import make_backend

        mj = dataclasses.replace(sc, run=dataclasses.replace(sc.run, backend="mujoco"))
        make_backend(mj).save_model(out / name)
    else:
        from marv_mujoco.sweep import load, run_sweep

        spec_path = out.parent / "one.toml"
        spec_path.write_text(ONE_RUN_SWEEP)
        (out / "sweep.json").write_text('{"name": "one"}')  # resuming this sweep's folder
        run_sweep(load(spec_path), out, engine="local", workers=1, report=name == "report.md")


@pytest.mark.parametrize("where", ["rename", "mid-write"])
@pytest.mark.parametrize("name", ["summary.json", "scenario.toml", "model.xml", "results.csv",
                                  "report.md"])
def test_every_writer_keeps_the_old_file_when_its_write_fails(short_run, tmp_path, monkeypatch,
                                                              name, where):
    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_bytes(b"old and complete")
    _fail_for(name, monkeypatch, where)
    with pytest.raises(OSError, match="No space|Input/output"):
        _write_one(name, out, short_run)
    if name == "summary.json":
        # Removed first by design: an old summary must not vouch for a new trajectory.
        assert not (out / name).exists()
    else:
        assert (out / name).read_bytes() == b"old and complete"
    assert leftovers(out) == []
