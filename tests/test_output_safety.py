"""Nothing lost, nothing misreported: what the system refuses, and what a second writer finds."""

import contextlib
import errno
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from marv_mujoco import atomic
from marv_mujoco.cli import main

PY = sys.executable


def cli(*args, **kw):
    return subprocess.run([PY, "-m", "marv_mujoco.cli", *args], capture_output=True, text=True,
                          **kw)


def one_line_error(err: str) -> bool:
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("marv-sim: error:")]
    return len(lines) == 1 and "Traceback" not in err


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if ".tmp" in p.name)


@pytest.fixture(scope="module")
def short_run_dir(tmp_path_factory):
    """A 2 s kinematic run on disk, with a good 2-frame-per-second video."""
    out = tmp_path_factory.mktemp("run") / "r"
    r = cli("run", "--backend", "kinematic", "--duration", "2", "--no-plots", "--quiet",
            "--out", str(out), "--video", "--resolution", "64x48", "--fps", "5")
    assert r.returncode == 0, r.stderr
    return out


def copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


# --- a video that failed says so, and keeps the old one -----------------------------

def fake_ffmpeg(tmp_path: Path, code: int, junk: bool = True) -> str:
    """An 'encoder' that reads its input, writes 8 kB of junk where the video goes, exits `code`."""
    script = tmp_path / "fake-ffmpeg"
    script.write_text(f"#!{PY}\nimport sys\nsys.stdin.buffer.read()\n"
                      + ("open(sys.argv[-1], 'wb').write(b'x' * 8192)\n" if junk else "")
                      + ("sys.stderr.write('No space left on device\\n')\n" if code else "")
                      + f"sys.exit({code})\n")
    script.chmod(0o755)
    return str(script)


@pytest.mark.parametrize("code", [1, 0])
@pytest.mark.slow
def test_a_failed_encode_exits_74_and_keeps_the_earlier_video(short_run_dir, tmp_path,
                                                              monkeypatch, capsys, code):
    """Exit 1 from ffmpeg, or an exit 0 with a file that does not decode: not written."""
    run = copy_run(short_run_dir, tmp_path / "r")
    good = (run / "video.mp4").read_bytes()
    from marv_mujoco.video import writer  # the real ffmpeg still reads the file back
    monkeypatch.setattr(writer.imageio_ffmpeg, "get_ffmpeg_exe",
                        lambda: fake_ffmpeg(tmp_path, code))
    rc = main(["render", str(run / "trajectory.npz"), "--force", "--resolution", "64x48",
               "--fps", "5"])
    err = capsys.readouterr().err
    assert rc == 74 and one_line_error(err), err
    assert (run / "video.mp4").read_bytes() == good
    assert leftovers(run) == []


@pytest.fixture
def tiny_tmpfs(tmp_path):
    """A 1 MiB tmpfs where this machine lets us mount one (root on Linux), else skip."""
    mnt = tmp_path / "tmpfs"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)],
                       capture_output=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a tmpfs here; the injected-error tests cover this")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


@pytest.mark.slow
def test_render_onto_a_full_disk_keeps_the_good_video(short_run_dir, tiny_tmpfs):
    run = copy_run(short_run_dir, tiny_tmpfs / "r")
    good = (run / "video.mp4").read_bytes()
    with contextlib.suppress(OSError):  # fill what is left
        with open(tiny_tmpfs / "filler", "wb") as f:
            while True:
                f.write(b"\0" * 4096)
    r = cli("render", str(run / "trajectory.npz"), "--force", "--resolution", "320x240")
    assert r.returncode == 74 and one_line_error(r.stderr), r.stderr
    assert (run / "video.mp4").read_bytes() == good
    assert leftovers(run) == []


def test_a_run_onto_a_full_disk_is_refused_before_simulating(tiny_tmpfs):
    r = cli("run", "--backend", "kinematic", "--out", str(tiny_tmpfs / "o"), "--quiet")
    assert r.returncode == 74 and "no space left" in r.stderr and one_line_error(r.stderr)
    assert not (tiny_tmpfs / "o").exists()


# --- every writer is atomic under ENOSPC --------------------------------------------

def _enospc(*_a, **_k):
    raise OSError(errno.ENOSPC, "No space left on device")


def fail_replacing(monkeypatch, name: str) -> None:
    """The atomic rename onto `name` fails as on a full disk."""
    real_replace = os.replace

    def failing_replace(src, dst):
        if Path(dst).name == name:
            _enospc()
        real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", failing_replace)


@pytest.mark.parametrize("where", ["write", "replace"])
@pytest.mark.parametrize("name", ["summary.json", "scenario.toml", "trajectory.npz",
                                  "model.xml", "fig3a_xy.png"])
@pytest.mark.slow
def test_a_run_output_that_cannot_be_written_keeps_the_earlier_one(tmp_path, monkeypatch,
                                                                    capsys, name, where):
    out = tmp_path / "o"
    args = ["run", "--duration", "1", "--quiet", "--out", str(out)]
    assert main(args) == 0
    before = (out / name).read_bytes()
    real_fsync = atomic._fsync_file

    def failing_fsync(path):  # after the bytes are written, before the rename
        if Path(path).name.endswith(Path(name).suffix) and name.split(".")[0] in Path(path).name:
            _enospc()
        real_fsync(path)

    if where == "write":
        monkeypatch.setattr(atomic, "_fsync_file", failing_fsync)
    else:
        fail_replacing(monkeypatch, name)
    assert main([*args, "--force"]) == 74
    assert one_line_error(capsys.readouterr().err)
    if name == "summary.json":
        # The earlier summary was removed before the first new file was written: it
        # would vouch for files this attempt replaced. No summary: incomplete outputs.
        assert not (out / name).exists()
    else:
        assert (out / name).read_bytes() == before
        assert not (out / "summary.json").exists()
    assert leftovers(out) == []


@pytest.mark.parametrize("name", ["comparison.json", "comparison.md", "compare_xy.png"])
@pytest.mark.slow
def test_comparison_files_that_cannot_be_written_keep_the_earlier_ones(tmp_path, monkeypatch,
                                                                       capsys, name):
    out = tmp_path / "c"
    args = ["compare", "--duration", "1", "--out", str(out)]
    assert main(args) == 0
    before = (out / name).read_bytes()
    fail_replacing(monkeypatch, name)
    assert main([*args, "--force"]) == 74
    assert one_line_error(capsys.readouterr().err)
    assert (out / name).read_bytes() == before
    assert leftovers(out) == []


@pytest.mark.parametrize("name", ["results.csv", "report.md", "journal.jsonl"])
def test_sweep_records_that_cannot_be_written_keep_the_earlier_ones(tmp_path, monkeypatch,
                                                                    capsys, name):
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\nbase = "paper-circle"\n[set]\n"run.duration" = 1.0\n'
                     '"run.backend" = "kinematic"\n[grid]\n"shape.rho" = [1.4, 1.5]\n')
    out = tmp_path / "o"
    assert main(["sweep", str(sweep), "--workers", "1", "--out", str(out)]) == 0
    before = (out / name).read_bytes()
    (out / "journal.jsonl").write_bytes(b"")  # so that the runs are done again
    fail_replacing(monkeypatch, name)
    if name == "journal.jsonl":
        from marv_mujoco.sweep import results
        monkeypatch.setattr(results.Journal, "append", lambda self, row: _enospc())
        before = b""
    assert main(["sweep", str(sweep), "--workers", "1", "--out", str(out)]) == 74
    assert one_line_error(capsys.readouterr().err)
    assert (out / name).read_bytes() == before
    assert leftovers(out) == []


# --- outputs the system refuses: one line, exit 74, before simulating -----------------

@pytest.mark.parametrize("make", ["under_a_file", "dangling_link", "name_too_long"])
@pytest.mark.slow
def test_an_unwritable_out_is_one_line_and_exit_74(tmp_path, make):
    if make == "under_a_file":
        (tmp_path / "f").write_text("x")
        out = tmp_path / "f" / "o"
    elif make == "dangling_link":
        out = tmp_path / "link"
        out.symlink_to(tmp_path / "nowhere" / "x")
    else:
        out = tmp_path / ("n" * 300)
    r = cli("run", "--backend", "mujoco", "--out", str(out))
    assert r.returncode == 74 and one_line_error(r.stderr), r.stderr
    assert "simulating" not in r.stderr  # refused before the first step


def test_a_read_only_folder_is_one_line_and_exit_74(tmp_path, monkeypatch, capsys):
    def read_only(*_a, **_k):
        raise OSError(errno.EROFS, "Read-only file system", str(tmp_path / "o"))

    monkeypatch.setattr("marv_mujoco.outdir.os.open", read_only)
    assert main(["run", "--out", str(tmp_path / "o"), "--quiet"]) == 74
    err = capsys.readouterr().err
    assert one_line_error(err) and "Read-only file system" in err


@pytest.mark.parametrize("video", ["folder", "clip.txt"])
def test_a_video_onto_a_folder_or_another_format_is_refused(tmp_path, video):
    target = tmp_path / video
    if video == "folder":
        target.mkdir()
    r = cli("run", "--backend", "kinematic", "--duration", "1", "--out", str(tmp_path / "o"),
            "--video", str(target))
    assert r.returncode == 2 and one_line_error(r.stderr), r.stderr
    assert not (tmp_path / "o").exists()


# --- export-model: no overwrite without --force, regular files only --------------------

@pytest.mark.slow
def test_export_model_refuses_an_existing_file_without_force(tmp_path):
    target = tmp_path / "scene.xml"
    target.write_text("mine")
    r = cli("export-model", "-o", str(target))
    assert r.returncode == 2 and "--force" in r.stderr and target.read_text() == "mine"
    r = cli("export-model", "-o", str(target), "--force")
    assert r.returncode == 0 and "<mujoco" in target.read_text()


@pytest.mark.parametrize("target", ["/dev/full", "/dev/null", "folder"])
@pytest.mark.slow
def test_export_model_never_writes_onto_a_non_regular_file(tmp_path, target):
    path = tmp_path if target == "folder" else Path(target)
    if not path.exists():
        pytest.skip(f"{target} is not on this machine")
    mode = path.stat().st_mode
    r = cli("export-model", "-o", str(path), "--force")
    assert r.returncode == 2 and "regular files" in r.stderr and one_line_error(r.stderr)
    assert stat.S_IFMT(path.stat().st_mode) == stat.S_IFMT(mode)


# --- one writer per folder ----------------------------------------------------------------

@pytest.mark.slow
def test_a_second_run_into_a_busy_folder_exits_2_at_once(tmp_path):
    out = tmp_path / "o"
    first = subprocess.Popen([PY, "-m", "marv_mujoco.cli", "run", "--backend", "mujoco",
                              "--no-plots", "--quiet", "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        while not (out / ".marv-sim.lock").exists():
            assert time.time() < deadline and first.poll() is None
            time.sleep(0.05)
        t0 = time.perf_counter()
        second = cli("run", "--backend", "kinematic", "--no-plots", "--quiet", "--force",
                     "--out", str(out))
        assert second.returncode == 2 and "another marv-sim" in second.stderr
        assert one_line_error(second.stderr) and time.perf_counter() - t0 < 15
        assert first.wait(timeout=120) == 0, first.stderr.read()
    finally:
        if first.poll() is None:
            first.kill()
    s = json.loads((out / "summary.json").read_text())
    with np.load(out / "trajectory.npz") as z:
        assert s["backend"] == "mujoco" and "qpos" in z.files  # one run's files, not a mix
    assert not (out / ".marv-sim.lock").exists()


# --- sweeps: another sweep's folder -----------------------------------------------------

def _sweep(tmp_path, name, rho):
    p = tmp_path / f"{name}.toml"
    p.write_text(f'[sweep]\nname = "{name}"\nbase = "paper-circle"\n[set]\n'
                 '"run.duration" = 1.0\n"run.backend" = "kinematic"\n'
                 f'[grid]\n"shape.rho" = {rho}\n')
    return p


def test_a_sweep_refuses_another_sweeps_folder_and_force_replaces_it(tmp_path, capsys):
    out = tmp_path / "o"
    a = _sweep(tmp_path, "first", [1.4, 1.5])
    assert main(["sweep", str(a), "--workers", "1", "--out", str(out)]) == 0
    (out / "rates_stale_key.png").write_bytes(b"old figure")
    b = _sweep(tmp_path, "second", [1.6])
    assert main(["sweep", str(b), "--workers", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds sweep 'first'" in err and (out / "rates_stale_key.png").exists()
    assert main(["sweep", str(b), "--workers", "1", "--out", str(out), "--force"]) == 0
    assert not (out / "rates_stale_key.png").exists()
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 2 and ",1.6," in rows[1]  # the second sweep's one run only
    # Rerunning a sweep into its own folder resumes it.
    assert main(["sweep", str(b), "--workers", "1", "--out", str(out)]) == 0
    assert "1 already done" in capsys.readouterr().out


# --- SIGTERM is Ctrl-C ----------------------------------------------------------------

def _wait_for_progress(proc, percent: int, timeout=120.0) -> bytes:
    import re
    seen = b""
    deadline = time.time() + timeout
    while not any(int(p) > percent for p in re.findall(rb"simulating:\s+(\d+)%", seen)):
        assert time.time() < deadline, seen.decode(errors="replace")
        chunk = os.read(proc.stderr.fileno(), 4096)
        assert chunk, f"exited early: {seen.decode(errors='replace')}"
        seen += chunk
    return seen


@pytest.mark.slow
def test_sigterm_keeps_the_log_and_exits_143(tmp_path):
    out = tmp_path / "o"
    p = subprocess.Popen([PY, "-m", "marv_mujoco.cli", "run", "--backend", "mujoco",
                          "--no-plots", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        _wait_for_progress(p, 10)
        p.send_signal(signal.SIGTERM)
        _out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 143 and b"Traceback" not in err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and "SIGTERM" in s["reason"]
    with np.load(out / "trajectory.npz") as z:
        assert 10 < len(z["t"]) < 1101


def _children_of(pid: int) -> list[int]:
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            with contextlib.suppress(OSError, IndexError):
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
                if int(fields[1]) == pid:
                    kids.append(int(d.name))
    return kids


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the workers")
@pytest.mark.slow
def test_sigterm_stops_a_pool_sweep_and_its_workers(tmp_path):
    sweep = _sweep(tmp_path, "term", [1.3, 1.4, 1.5, 1.6, 1.7, 1.8])
    sweep.write_text(sweep.read_text().replace('"run.duration" = 1.0', '"run.duration" = 60.0'))
    p = subprocess.Popen([PY, "-m", "marv_mujoco.cli", "sweep", str(sweep), "--workers", "2",
                          "--out", str(tmp_path / "o"), "--no-report"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 60
        while len(_children_of(p.pid)) < 2:
            assert time.time() < deadline and p.poll() is None
            time.sleep(0.05)
        workers = _children_of(p.pid)
        p.send_signal(signal.SIGTERM)
        p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 143
    time.sleep(0.5)
    alive = [w for w in workers if Path(f"/proc/{w}").exists()
             and "Z" not in (Path(f"/proc/{w}") / "stat").read_text().rsplit(")", 1)[1][:3]]
    assert alive == [], "workers outlived their parent"
    # What finished is kept; a rerun resumes.
    r = cli("sweep", str(sweep), "--workers", "2", "--out", str(tmp_path / "o"), "--no-report")
    assert r.returncode == 0 and "already done" in r.stdout


def test_a_sweep_folder_without_its_name_file_resumes_when_it_holds_this_sweep_file(tmp_path,
                                                                                     capsys):
    out = tmp_path / "o"
    a = _sweep(tmp_path, "first", [1.4, 1.5])
    assert main(["sweep", str(a), "--workers", "1", "--out", str(out)]) == 0
    (out / "sweep.json").unlink()  # as a folder written before sweep.json existed
    assert main(["sweep", str(a), "--workers", "1", "--out", str(out)]) == 0
    assert "2 already done" in capsys.readouterr().out
    (out / "sweep.json").unlink()
    b = _sweep(tmp_path, "second", [1.6])
    assert main(["sweep", str(b), "--workers", "1", "--out", str(out)]) == 2
