"""Video speed and memory on this machine, each configuration in its own process.

Usage: python scripts/bench_video.py [--seconds S] [--full]

Reports, measured in this run, at 1280x720 and 30 fps on the paper scene:
- the bare single-view ``mujoco.Renderer`` at the chase camera's pose;
- the frame generator alone (main view, UAV inset, overlays, read back; no
  encoding), and render + encode (``write_video``), for each split of the
  cores between llvmpipe (LP_NUM_THREADS) and x264 (preset, threads), and
  the serial writer (no writer thread) for comparison; then the split it
  picks: the fastest render + encode;
- the peak memory of a render for two clip lengths (it must not grow);
- with --full, the wall time of ``marv-sim run paper-circle --video``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import dataclasses, json, resource, sys, time
from marv_mujoco.video import gl
b = gl.select_backend()
import mujoco, numpy as np
from marv_mujoco import scenario as scn
from marv_mujoco.runner import simulate
from marv_mujoco.video.encoder import EncoderSettings
from marv_mujoco.video.frames import frame_specs, open_renderer
from marv_mujoco.video.options import VideoOptions
from marv_mujoco.video.writer import write_video
mode, seconds, out = sys.argv[1], float(sys.argv[2]), sys.argv[3]
sc = scn.with_run(scn.load("paper-circle"), "bench_video", backend="kinematic", duration=seconds)
log = simulate(sc).log.arrays()
opts = VideoOptions()
info = {}
if mode == "generate":
    r, layout = open_renderer(sc, opts, b.software)
    model = r.model
    buf = np.empty((opts.height, opts.width, 3), np.uint8)
    specs = list(frame_specs(sc, log, opts, layout))
    t0 = time.perf_counter()
    for s in specs:
        r.render_into(buf, s.qpos, s.view, s.overlay)
    info = {"frames": len(specs), "fps": len(specs) / (time.perf_counter() - t0)}
    # The bare renderer at the first chase pose, one view, nothing else.
    bare = mujoco.Renderer(model, opts.height, opts.width)
    d = mujoco.MjData(model)
    d.qpos[:] = specs[0].qpos
    mujoco.mj_forward(model, d)
    cam = mujoco.MjvCamera()
    v = specs[0].view
    cam.lookat[:] = v.lookat
    cam.distance, cam.azimuth, cam.elevation = v.distance, v.azimuth, v.elevation
    for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
        bare.scene.flags[flag] = not b.software
    t0 = time.perf_counter()
    for _ in range(120):
        bare.update_scene(d, cam)
        bare.render()
    info["bare_fps"] = 120 / (time.perf_counter() - t0)
else:
    preset, threads, depth = mode.split(",")
    st = EncoderSettings(preset=preset, threads=int(threads), queue=int(depth))
    info = write_video(sc, log, out, opts, b.software, progress=False, settings=st)
info["gl"] = b.renderer
info["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(info))
"""

# (LP_NUM_THREADS, x264 preset, x264 threads, queue depth); "" is Mesa's default.
SPLITS = (
    ("1", "veryfast", 1, 3), ("1", "veryfast", 2, 3), ("1", "superfast", 1, 3),
    ("1", "faster", 1, 3), ("2", "veryfast", 1, 3), ("", "veryfast", 1, 3),
)


def child(mode: str, seconds: float, lp: str) -> dict:
    env = dict(os.environ)
    env.pop("LP_NUM_THREADS", None)
    if lp:
        env["LP_NUM_THREADS"] = lp
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([sys.executable, "-c", CHILD, mode, str(seconds), f"{tmp}/v.mp4"],
                             capture_output=True, text=True, check=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0, help="clip length per measurement")
    ap.add_argument("--full", action="store_true", help="also time the full paper video")
    args = ap.parse_args()
    s = args.seconds
    gen = {lp: child("generate", s, lp) for lp in ("1", "2")}
    print(f"GL: {gen['1']['gl']}; {os.cpu_count()} cores; 1280x720, 30 fps, {gen['1']['frames']} "
          "frames per measurement")
    for lp, g in gen.items():
        print(f"LP_NUM_THREADS={lp}: bare mujoco.Renderer (one view) {g['bare_fps']:.1f} fps; "
              f"frame generator alone (views, inset, overlays) {g['fps']:.1f} fps")
    rows = []
    for lp, preset, threads, depth in SPLITS:
        r = child(f"{preset},{threads},{depth}", s, lp)
        ref = gen[lp or "2"]["fps"]  # Mesa's default is one thread per core
        rows.append((r["fps"], lp or "default", preset, threads, r["fps"] / ref))
        print(f"  LP_NUM_THREADS={lp or 'default'}, x264 {preset} threads={threads}, writer "
              f"thread: render + encode {r['fps']:.1f} fps = {100 * r['fps'] / ref:.0f} % "
              "of the generator alone")
    serial = child("veryfast,1,0", s, "1")
    print(f"  LP_NUM_THREADS=1, x264 veryfast threads=1, serial writer: {serial['fps']:.1f} fps "
          f"= {100 * serial['fps'] / gen['1']['fps']:.0f} % of the generator alone")
    best = max(rows)
    print(f"chosen: LP_NUM_THREADS={best[1]}, x264 {best[2]} threads={best[3]}: {best[0]:.1f} fps, "
          f"{100 * best[4]:.0f} % of the generator alone")
    short, long = child("veryfast,1,3", s / 2, "1"), child("veryfast,1,3", 2 * s, "1")
    print(f"peak memory: {short['peak_rss_mb']:.0f} MB for {short['frames']} frames, "
          f"{long['peak_rss_mb']:.0f} MB for {long['frames']} frames")
    if args.full:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "marv_mujoco.cli", "run", "paper-circle",
                            "--video", "--quiet", "--out", tmp], check=True,
                           env=dict(os.environ))
            print(f"marv-sim run paper-circle --video (110 s, 3301 frames, simulation "
                  f"included): {time.perf_counter() - t0:.1f} s wall")


if __name__ == "__main__":
    main()
