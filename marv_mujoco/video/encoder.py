"""ffmpeg encoding raw RGB frames into H.264, fed by a writer thread.

The renderer reads each frame back into one of a few preallocated buffers
and hands it over; a writer thread pushes it down ffmpeg's pipe (the write
releases the GIL) and returns the buffer. Rendering and encoding therefore
run at the same time, on two cores, with memory bounded by the buffers.
The frames are read back bottom row first, as OpenGL gives them, and ffmpeg
flips them, so no frame is copied on this side.
"""

from __future__ import annotations

import contextlib
import errno
import queue
import subprocess
import tempfile
import threading
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from .options import VideoOptions


@dataclass(frozen=True)
class EncoderSettings:
    """x264's side of the split (chosen by scripts/bench_video.py on 2 cores).

    Attributes:
        preset: x264 preset.
        threads: x264 threads.
        crf: constant rate factor (quality).
        queue: frames in flight between renderer and encoder (0: no thread,
            each frame is written before the next one renders).
    """

    preset: str = "veryfast"
    threads: int = 1
    crf: int = 20
    queue: int = 3


class VideoWriteError(OSError):
    """The encoder failed, or its file does not decode to every frame sent."""


class Encoder:
    """One ffmpeg process and its writer thread.

    Use ``buffer()`` to get a frame buffer, fill it bottom row first, and
    ``submit()`` it; ``finish()`` waits for ffmpeg and raises if it failed;
    ``kill()`` always cleans up (it never blocks on a dead encoder).

    Args:
        path: output file.
        opts: resolution and frame rate.
        settings: x264 settings and queue depth.
    """

    def __init__(self, path: Path, opts: VideoOptions, settings: EncoderSettings):
        self.path = path
        self._err = tempfile.TemporaryFile()
        cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-f", "rawvideo", "-vcodec", "rawvideo",
               "-s", f"{opts.width}x{opts.height}", "-pix_fmt", "rgb24",
               "-r", str(Fraction(opts.fps).limit_denominator()), "-i", "-", "-an",
               "-vf", "vflip", "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-v", "error",
               "-preset", settings.preset, "-crf", str(settings.crf),
               "-threads", str(settings.threads), "-movflags", "+faststart", str(path)]
        self._p = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                   stderr=self._err)
        shape = (opts.height, opts.width, 3)
        self._threaded = settings.queue > 0
        self._free: queue.Queue = queue.Queue()
        for _ in range(settings.queue + 2 if self._threaded else 1):
            self._free.put(np.empty(shape, np.uint8))
        self._full: queue.Queue = queue.Queue()
        self._failure: OSError | None = None
        self._thread = None
        if self._threaded:
            self._thread = threading.Thread(target=self._drain, name="ffmpeg-writer", daemon=True)
            self._thread.start()

    def _write(self, buf: np.ndarray) -> None:
        if self._failure is None:
            try:
                self._p.stdin.write(memoryview(buf).cast("B"))
            except OSError as e:  # BrokenPipeError included: ffmpeg stopped
                self._failure = e

    def _drain(self) -> None:
        # Never stops taking buffers before the sentinel, so the renderer never
        # waits on a dead encoder: after a failure the frames are dropped.
        while (buf := self._full.get()) is not None:
            self._write(buf)
            self._free.put(buf)

    def buffer(self) -> np.ndarray:
        """A free (height, width, 3) uint8 buffer for the next frame."""
        return self._free.get()

    def submit(self, buf: np.ndarray) -> None:
        """Queue a filled buffer (bottom row first).

        Raises:
            VideoWriteError: ffmpeg stopped reading frames (with ffmpeg's reason).
        """
        if self._threaded:
            self._full.put(buf)
        else:
            self._write(buf)
            self._free.put(buf)
        if self._failure is not None:
            self.finish()  # raises: a failed write is a failed encoder

    def _stop_thread(self, timeout: float | None = None) -> None:
        if self._thread is not None and self._thread.is_alive():
            self._full.put(None)
            self._thread.join(timeout)

    def _message(self) -> str:
        self._err.seek(0)
        lines = self._err.read().decode(errors="replace").strip().splitlines()
        return lines[-1] if lines else f"exit status {self._p.returncode}"

    def finish(self) -> None:
        """Write what is queued, close the pipe, wait for ffmpeg, and raise if it failed."""
        self._stop_thread()
        with contextlib.suppress(OSError):
            self._p.stdin.close()
        code = self._p.wait()
        if code != 0 or self._failure is not None:
            msg = self._message()
            err = errno.ENOSPC if "No space left" in msg else errno.EIO
            raise VideoWriteError(err, f"the encoder failed: {msg}", str(self.path))

    def kill(self) -> None:
        """Stop ffmpeg and the writer thread whatever state they are in."""
        if self._p.poll() is None:
            self._p.kill()
            self._p.wait()
        # A write blocked on the killed pipe now fails, so the thread ends.
        self._stop_thread(timeout=5.0)
        with contextlib.suppress(OSError, ValueError):
            self._p.stdin.close()
        self._err.close()

    @property
    def pid(self) -> int:
        """Process id of ffmpeg (tests kill it)."""
        return self._p.pid

