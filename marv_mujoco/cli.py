"""marv-sim: the command line.

A thin layer: flags become calls, and the exit status comes from one table
(``marv_mujoco.status.ExitCode``). Flags with a malformed value are refused by
argparse itself (exit 2); values that change the scenario go through the
scenario's own validation, so a flag can never set what the file could not.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import signal
import sys
import warnings
from pathlib import Path

import numpy as np

from marv_mujoco import outdir
from marv_mujoco import scenario as scn
from marv_mujoco.backends import BACKENDS
from marv_mujoco.identify import ROBOTS
from marv_mujoco.log import LogError
from marv_mujoco.perception import PerceptionSetupError
from marv_mujoco.status import ExitCode, RunStatus, Terminated, exit_code, tally
from marv_mujoco.sweep.engines import ENGINES
from marv_mujoco.video.gl import RenderSetupError
from marv_mujoco.video.options import CAMERAS, MAX_FRAMES, QUALITIES, VideoOptions


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(ExitCode.BAD_INPUT, f"marv-sim: error: {message}\n")


# --- flag types: a bad value is argparse's error, with the flag's name -----------------

def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WIDTHxHEIGHT, e.g. 1280x720") \
            from None
    if not (16 <= w <= 7680 and 16 <= h <= 4320 and w % 2 == 0 and h % 2 == 0):
        raise argparse.ArgumentTypeError(f"{text!r}: width and height must be even, "
                                         "16..7680 x 16..4320")
    return w, h


def _bounded(kind, lo, hi, what: str):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}") from None
        if not lo <= v <= hi:  # also refuses nan
            raise argparse.ArgumentTypeError(f"{text!r}: must be {what}")
        return v
    parse.__name__ = what  # argparse names the type in its messages
    return parse


_RATE = _bounded(float, 1e-3, 1e4, "a number in 0.001..10000")
MAX_WORKERS = 4 * (os.cpu_count() or 1)  # processes per core: more only thrash
_WORKERS = _bounded(int, 1, MAX_WORKERS, f"an integer in 1..{MAX_WORKERS} (4 per core)")
_COUNT = _bounded(int, 1, 10 ** 9, "an integer >= 1")
_SEED = _bounded(int, 0, 2 ** 63 - 1, "an integer in 0..2**63-1")


def _video_args(p) -> None:
    p.add_argument("--resolution", type=_resolution, default=(1280, 720),
                   help="WIDTHxHEIGHT, px (even)")
    p.add_argument("--fps", type=_RATE, default=30.0, help="video frame rate")
    p.add_argument("--speed", type=_RATE, default=1.0, help="playback speed-up over real time")
    p.add_argument("--camera", choices=CAMERAS, default="chase")
    p.add_argument("--quality", choices=QUALITIES, default=None,
                   help="default: fast on a software renderer, high on a GPU")


def _video_options(args) -> VideoOptions:
    w, h = args.resolution
    return VideoOptions(w, h, args.fps, args.speed, args.camera, args.quality)


def _force_arg(p) -> None:
    p.add_argument("--force", action="store_true",
                   help="overwrite an existing output folder or video file")


def _controller_arg(p) -> None:
    p.add_argument("--controller", default=None, metavar="KIND",
                   help='override controller.kind: "paper", "lq" or package.module:Class '
                        "(docs/control-interface.md)")


def _studies() -> list[str]:
    from importlib import resources

    folder = resources.files("marv_mujoco") / "studies"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="marv-sim", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    scenario_help = f"built-in name ({', '.join(scn.BUILTIN)}) or TOML path"

    r = sub.add_parser("run", help="simulate a scenario and write its outputs")
    r.add_argument("scenario", nargs="?", default="paper-circle", help=scenario_help)
    r.add_argument("--backend", choices=BACKENDS, default=None,
                   help="simulation backend (default: the scenario's)")
    r.add_argument("--out", type=Path, default=None, help="output folder (default runs/NAME)")
    r.add_argument("--duration", type=float, default=None, help="override run.duration, s")
    r.add_argument("--no-gain-adjustment", action="store_true", help="ablate eqs. (31)-(33)")
    r.add_argument("--no-avoidance", action="store_true", help="ablate eqs. (20)-(25)")
    r.add_argument("--elements", choices=scn.key_choices("avoidance", "elements"), default=None,
                   help="which points avoid the obstacles: the PoI (the paper's law) or "
                        "every element's hull too (default: the scenario's)")
    r.add_argument("--obstacles", choices=scn.key_choices("perception", "obstacles"),
                   default=None,
                   help="what the controller avoids: the scenario's obstacles, or only those "
                        "the UAV's camera has confirmed (turns [perception] on)")
    _controller_arg(r)
    r.add_argument("--no-dynamic-compensation", action="store_true",
                   help="ablate eqs. (26)-(30) and (34)")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    r.add_argument("--quiet", action="store_true", help="print only the final line")
    r.add_argument("--video", nargs="?", const="", default=None, metavar="PATH",
                   help="also render an MP4 (default OUT/video.mp4)")
    _force_arg(r)
    _video_args(r)

    v = sub.add_parser("render", help="re-render a saved run's video from its log")
    v.add_argument("trajectory", type=Path, help="DIR/trajectory.npz of a run")
    v.add_argument("--video", default=None, metavar="PATH", help="default DIR/video.mp4")
    _force_arg(v)
    _video_args(v)

    e = sub.add_parser("export-model", help="write the scenario's composed MJCF scene")
    e.add_argument("scenario", nargs="?", default="paper-circle", help=scenario_help)
    e.add_argument("-o", "--output", type=Path, default=Path("scene.xml"))
    _force_arg(e)

    i = sub.add_parser("identify", help="identify the MuJoCo models' eq. (6)/(8) parameters")
    i.add_argument("--robot", choices=ROBOTS, default="all")
    i.add_argument("--json", action="store_true", help="machine-readable output")
    i.add_argument("--seed", type=_SEED, default=0, help="seed of the excitation signals")

    c = sub.add_parser("compare", help="run both backends on one scenario and compare them")
    c.add_argument("scenario", nargs="?", default="paper-circle", help=scenario_help)
    c.add_argument("--out", type=Path, default=None,
                   help="output folder (default runs/compare-NAME)")
    c.add_argument("--duration", type=float, default=None, help="override run.duration, s")
    _controller_arg(c)
    _force_arg(c)

    for name, help_ in (("sweep", "run a sweep file (grid, random samples, repetitions)"),
                        ("study", "run a built-in study: " + ", ".join(_studies()))):
        w = sub.add_parser(name, help=help_)
        if name == "sweep":
            w.add_argument("sweep_file", type=Path, help="SWEEP.toml")
        else:
            w.add_argument("study", choices=_studies())
            w.add_argument("--samples", type=_COUNT, default=None,
                           help="override the study's number of random samples")
        w.add_argument("--engine", choices=ENGINES, default="local")
        w.add_argument("--address", default=None, help="Ray cluster to join (--engine ray)")
        w.add_argument("--workers", type=_WORKERS, default=None,
                       help="parallel runs (default: all cores)")
        w.add_argument("--out", type=Path, default=None,
                       help="output folder (default runs/sweeps/NAME); rerun to resume")
        w.add_argument("--no-report", action="store_true", help="skip report.md and figures")
        w.add_argument("--keep-outputs", action="store_true",
                       help="also write each run's folder under OUT/runs/ (trajectory, summary)")
        w.add_argument("--force", action="store_true",
                       help="replace the outputs of another sweep in OUT")
    return p


# --- shared steps of the commands --------------------------------------------------------

def _scenario(args) -> scn.Scenario:
    """The scenario with the flags that change it, validated as the file is."""
    sc = scn.load(args.scenario)
    settings, flags = {}, []
    if getattr(args, "backend", None):
        settings["run.backend"] = args.backend
        flags.append("--backend")
    if args.duration is not None:
        settings["run.duration"] = args.duration
        flags.append("--duration")
    if getattr(args, "controller", None) is not None:  # '' is refused, not ignored
        settings["controller.kind"] = args.controller
        flags.append("--controller")
    if getattr(args, "elements", None):
        settings["avoidance.elements"] = args.elements
        flags.append("--elements")
    if getattr(args, "obstacles", None):
        settings["perception.obstacles"] = args.obstacles
        if args.obstacles == "perceived":
            settings["perception.enabled"] = True
        flags.append("--obstacles")
    for key in ("gain_adjustment", "avoidance", "dynamic_compensation"):
        if getattr(args, f"no_{key}", False):
            settings[f"ablation.{key}"] = False
            flags.append(f"--no-{key.replace('_', '-')}")
    return scn.with_settings(sc, settings, " ".join(flags)) if settings else sc


def _out(args, default: Path) -> Path:
    return args.out if args.out is not None else default


def _video_path(args, default: Path) -> Path:
    return outdir.check_file(Path(args.video) if args.video else default, args.force, "--video",
                             suffix=".mp4")


def _check_frames(log_span: float, opts: VideoOptions) -> None:
    from marv_mujoco.video.poses import frame_times

    n = len(frame_times(log_span, opts.fps, opts.speed)) if log_span * opts.fps / opts.speed \
        < 10 * MAX_FRAMES else math.inf
    if n > MAX_FRAMES:
        raise scn.ScenarioError(f"--fps = {opts.fps:g}, --speed = {opts.speed:g}: {log_span:g} s "
                                f"of log would make {log_span * opts.fps / opts.speed:.3g} "
                                f"frames; at most {MAX_FRAMES:,}")


def _render(sc, log: dict, video: Path, opts: VideoOptions, gl_backend, quiet: bool,
            plans=()) -> None:
    from marv_mujoco.metrics import as_run
    from marv_mujoco.video.writer import write_video

    if not len(log["t"]):  # e.g. a controller that failed at its first step: nothing to draw
        print(f"video: none written to {video}: the run logged no instant", file=sys.stderr)
        return
    info = write_video(as_run(sc, plans), log, video, opts, gl_backend.software,
                       progress=not quiet, plans=plans)
    print(f"video: {video} ({info['frames']} frames, {info['fps']:.1f} fps rendered, "
          f"{gl_backend.name}: {gl_backend.renderer})")


def _select_gl():
    from marv_mujoco.video import gl

    return gl.select_backend()


# --- the commands --------------------------------------------------------------------------

def _cmd_run(args) -> int:
    from tqdm import tqdm

    from marv_mujoco import log as trajectory_log
    from marv_mujoco.metrics import HEADLINE_KEYS, overflow_warning
    from marv_mujoco.models import robots
    from marv_mujoco.outputs import write_run
    from marv_mujoco.runner import simulate

    sc = _scenario(args)
    opts = _video_options(args)
    with outdir.claim_folder(_out(args, Path("runs") / sc.run.name), args.force) as out:
        video = gl_backend = None
        if args.video is not None:
            video = _video_path(args, out / "video.mp4")
            _check_frames(sc.run.duration, opts)
        n = sc.controller.geometry.n_trailers
        nq = robots.scene_qpos_size(n) if sc.run.backend == "mujoco" else None
        rows = round(sc.run.duration / sc.controller.sample_time) + 1
        outdir.check_space(out, rows * trajectory_log.row_bytes(
            n, len(sc.obstacles), nq, trajectory_log.widths(sc.perception)))
        if video is not None or sc.perception.enabled:
            gl_backend = _select_gl()  # before anything imports mujoco
        with tqdm(total=sc.run.duration, desc="simulating", unit="s", disable=args.quiet,
                  file=sys.stderr, bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s "
                  "[{elapsed}<{remaining}]") as bar:
            def progress(fraction: float) -> None:
                bar.update(fraction * sc.run.duration - bar.n)

            result = simulate(sc, progress=progress)
        summary = write_run(result, sc, out, plots=not args.no_plots)
        if not args.quiet:
            print(json.dumps({k: summary[k] for k in HEADLINE_KEYS}, indent=1))
        if video is not None:
            _render(sc, result.log.arrays(), video, opts, gl_backend, args.quiet, result.plans)
    status, reason = summary["status"], summary["reason"]
    # A failure's reason already opens with its status ("tipped: trailer 2 rolled ...").
    line = reason if reason.startswith(f"{status}: ") else f"{status}: {reason}"
    print(f"{line}; outputs in {out}")
    warning = overflow_warning(summary)
    if warning:  # a full map is not a failure of the run, but it is never silent
        print(f"marv-sim: {warning}", file=sys.stderr)
    return exit_code(RunStatus(summary["status"]))


def _cmd_export(args) -> int:
    from marv_mujoco.backends.mujoco_backend import MujocoBackend

    sc = scn.load(args.scenario)
    path = outdir.check_file(Path(args.output), args.force, "--output")
    backend = MujocoBackend(sc, *scn.initial_conditions(sc))
    backend.save_model(path)
    print(f"wrote {path} ({sc.run.name}, {sc.controller.geometry.n_trailers} trailers; "
          f"keyframe 'initial' is the scenario's start)")
    return ExitCode.OK


def _saved_plans(folder: Path, sc) -> tuple:
    """A saved planned run's plans (its plans.npz); () for another run, or with a warning."""
    from marv_mujoco.plan_file import PLANS_FILE, load_plans

    if not sc.path.planned:
        return ()
    if not (folder / PLANS_FILE).is_file():
        print(f"marv-sim: {folder / PLANS_FILE} not found (a run saved before plans were "
              "written): the video draws the planned path's stand-in line", file=sys.stderr)
        return ()
    return load_plans(folder / PLANS_FILE)


def _cmd_render(args) -> int:
    from marv_mujoco import log as trajectory_log

    traj = Path(args.trajectory)
    if not traj.exists():
        raise scn.ScenarioError(f"{traj}: no such trajectory file")
    scen = traj.parent / "scenario.toml"
    if not scen.is_file():
        raise scn.ScenarioError(f"{scen}: not found; render needs the run's resolved scenario "
                                "beside its trajectory")
    sc = scn.load(str(scen))
    log = trajectory_log.load(traj, sc)
    opts = _video_options(args)
    _check_frames(float(log["t"][-1] - log["t"][0]), opts)
    video = _video_path(args, traj.parent / "video.mp4")
    _render(sc, log, video, opts, _select_gl(), quiet=False, plans=_saved_plans(traj.parent, sc))
    return ExitCode.OK


def _cmd_identify(args) -> int:
    from marv_mujoco.identify import main_identify

    return main_identify(args.robot, as_json=args.json, seed=args.seed)


def _cmd_compare(args) -> int:
    from marv_mujoco.compare import run_compare

    sc = _scenario(args)
    if sc.perception.enabled:
        _select_gl()  # before anything imports mujoco: the runs' camera needs it
    with outdir.claim_folder(_out(args, Path("runs") / f"compare-{sc.run.name}"),
                             args.force) as out:
        return run_compare(sc, out)


def _cmd_sweep(args) -> int:
    from importlib import resources

    from tqdm import tqdm

    from marv_mujoco import sweep

    if args.command == "study":
        path = Path(str(resources.files("marv_mujoco") / "studies" / f"{args.study}.toml"))
    else:
        path = args.sweep_file
    spec = sweep.load(path)
    if args.command == "study" and args.samples is not None:
        spec = sweep.with_samples(spec, args.samples)
    if args.keep_outputs:
        spec = dataclasses.replace(spec, keep_outputs=True)
    keys = [k for k, _ in (*spec.fixed, *spec.grid, *spec.random)]
    if "perception" in spec.base_doc or any(k.startswith("perception.") for k in keys):
        _select_gl()  # the workers inherit it: their cameras need off-screen GL
    workers = args.workers if args.workers is not None else os.cpu_count() or 1
    out = args.out if args.out is not None else Path("runs") / "sweeps" / spec.name
    with tqdm(desc="runs", unit="run", file=sys.stderr) as bar:
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        res = sweep.run_sweep(spec, out, engine=args.engine, workers=workers,
                              address=args.address, report=not args.no_report,
                              progress=progress, force=args.force)
    print(f"{spec.name}: {len(res.rows)} runs recorded ({res.executed} run now, {res.skipped} "
          f"already done), {tally(RunStatus(r['status']) for r in res.rows)}; "
          f"{res.wall_time:.1f} s; results in {out}")
    if res.interrupted:
        print("marv-sim: interrupted; rerun the same command to finish the sweep",
              file=sys.stderr)
        return ExitCode.INTERRUPTED
    return ExitCode.OK


_COMMANDS = {"run": _cmd_run, "export-model": _cmd_export, "identify": _cmd_identify,
             "compare": _cmd_compare, "render": _cmd_render, "sweep": _cmd_sweep,
             "study": _cmd_sweep}


def _os_error(exc: OSError) -> str:
    """An OSError as one line: the file, and what the system said."""
    what = exc.strerror or str(exc)
    name = exc.filename if exc.filename is not None else ""
    return f"{name}: {what}" if name else what


def main(argv: list[str] | None = None) -> int:
    """Entry point of the marv-sim console script.

    SIGTERM is handled like Ctrl-C: a run stops where it is, keeps and writes
    what it computed, and the exit status is 143 (130 for Ctrl-C).

    Args:
        argv: arguments without the program name (default sys.argv[1:]).

    Returns:
        Exit status (``status.ExitCode``).
    """
    try:
        args = _build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, or a malformed flag (argparse has said why)
        return exc.code if isinstance(exc.code, int) else ExitCode.BAD_INPUT
    received: list[int] = []

    def terminate(signum, _frame):
        received.append(signum)
        raise Terminated

    try:
        previous = signal.signal(signal.SIGTERM, terminate)
    except ValueError:  # not the main thread: leave SIGTERM as it is
        previous = None
    try:
        # Non-finite numbers are the runs' to report (status diverged, null in JSON with
        # a note), not numpy's warnings on stderr.
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            code = _COMMANDS[args.command](args)
    except (scn.ScenarioError, RenderSetupError, PerceptionSetupError, LogError) as exc:
        print(f"marv-sim: error: {exc}", file=sys.stderr)
        code = ExitCode.BAD_INPUT
    except OSError as exc:
        print(f"marv-sim: error: {_os_error(exc)}", file=sys.stderr)
        code = ExitCode.OS_ERROR
    except KeyboardInterrupt:
        print("marv-sim: terminated" if received else "marv-sim: interrupted", file=sys.stderr)
        code = ExitCode.INTERRUPTED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return ExitCode.TERMINATED if received and code == ExitCode.INTERRUPTED else code


if __name__ == "__main__":
    sys.exit(main())
