"""Render a logged run to an H.264 MP4, frame by frame, straight into ffmpeg.

Frames are rendered in this thread and encoded by ffmpeg (its own process,
the binary of the imageio-ffmpeg wheel), fed by a writer thread through a
few preallocated buffers (``encoder.py``), so the two overlap and memory
stays flat however long the video is. The video counts as written only when
ffmpeg exited 0 and the file decodes to every frame.
"""

from __future__ import annotations

import contextlib
import errno
import sys
import time
from pathlib import Path

import imageio_ffmpeg
from tqdm import tqdm

from marv_mujoco.atomic import atomic_path
from marv_mujoco.scenario import Scenario

from .encoder import Encoder, EncoderSettings, VideoWriteError
from .frames import frame_specs, iter_frames, open_renderer, scene_for
from .options import VideoOptions
from .poses import frame_times

__all__ = ["VideoWriteError", "frame_count", "iter_frames", "scene_for", "write_video"]


def frame_count(log: dict, opts: VideoOptions) -> int:
    """Frames of the video of a log."""
    return len(frame_times(float(log["t"][-1] - log["t"][0]), opts.fps, opts.speed))


def write_video(sc: Scenario, log: dict, path: Path, opts: VideoOptions, software: bool = True,
                progress: bool = True, settings: EncoderSettings | None = None,
                plans=()) -> dict:
    """Render and encode a logged run; the video exists only if it was written whole.

    It is encoded under a temporary name and takes its final name only when
    ffmpeg exited 0 and the file decodes to every frame sent: an interrupted or
    failed render leaves no file under the final name, and keeps an earlier one.

    Args:
        sc: its scenario.
        log: its trajectory arrays.
        path: output .mp4.
        opts: video options.
        software: whether the GL renderer is a software one (picks the look).
        progress: show a progress bar.
        settings: the encoder's (x264 preset and threads, queue depth; a depth
            of 0 writes each frame before rendering the next); None for the
            defaults.
        plans: a planned run's plans (``planned_run.PlanRecord``), in version
            order: each frame draws the one in force (``frames.frame_specs``).

    Returns:
        frames, seconds of wall time (set-up and the decode check included) and
        frames per second (rendered and encoded, from the first frame until
        ffmpeg has exited).

    Raises:
        VideoWriteError: the encoder failed or its file is incomplete.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = frame_count(log, opts)
    bar = tqdm(total=n, desc="rendering", unit="frame", disable=not progress, file=sys.stderr)
    t0 = time.perf_counter()
    count = 0
    r, layout = open_renderer(sc, opts, software, plans)
    with contextlib.ExitStack() as stack:
        stack.callback(bar.close)
        stack.callback(r.close)
        tmp = stack.enter_context(atomic_path(path))
        enc = Encoder(tmp, opts, settings or EncoderSettings())
        try:
            t_loop = time.perf_counter()
            for spec in frame_specs(sc, log, opts, layout, plans):
                buf = enc.buffer()
                r.render_into(buf, spec.qpos, spec.view, spec.overlay)
                enc.submit(buf)
                count += 1
                bar.update()
            enc.finish()
            loop = time.perf_counter() - t_loop
        finally:
            enc.kill()
        try:
            decoded = imageio_ffmpeg.count_frames_and_secs(str(tmp))[0]
        except (RuntimeError, OSError):  # ffmpeg could not read it at all
            decoded = 0
        if decoded != count:
            raise VideoWriteError(errno.EIO, f"the encoded file decodes to {decoded} of "
                                  f"{count} frames", str(path))
    wall = time.perf_counter() - t0
    return {"frames": count, "wall_s": wall, "fps": count / loop if loop > 0 else None}
