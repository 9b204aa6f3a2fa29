"""What perception costs: ms per camera frame, and paper-circle-perceived against paper-circle.

    python scripts/bench_perception.py [--repeats 3]

For each backend it runs paper-circle (the oracle's obstacle list) and
paper-circle-perceived (the same run with the camera, the detector and the
map in the loop) in this process, best of `repeats` each, and prints the
wall-time ratio of the whole ``simulate`` call. The perceived runs are timed
part by part: render (the GL frame and its read-back), detect (colour,
components, the MARV's mask, back-projection and fits) and fuse (the map).
The GL renderer is printed with the numbers: llvmpipe is a software one.
"""

from __future__ import annotations

import argparse
import time

from marv_mujoco.video import gl

BACKEND = gl.select_backend()  # before anything imports mujoco

from marv_mujoco import scenario as scn  # noqa: E402
from marv_mujoco.perception import detect as detect_mod  # noqa: E402
from marv_mujoco.perception import obstacle_map, pipeline, render  # noqa: E402
from marv_mujoco.runner import simulate  # noqa: E402


class Timer:
    """Accumulates the time spent in wrapped functions, by part."""

    def __init__(self):
        self.total = {"render": 0.0, "detect": 0.0, "fuse": 0.0}
        self.calls = dict.fromkeys(self.total, 0)

    def wrap(self, part, fn):
        def timed(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.total[part] += time.perf_counter() - t
                self.calls[part] += 1
        return timed


def best_wall(sc, repeats):
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        r = simulate(sc)
        best = min(best, time.perf_counter() - t)
    return best, r


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"GL: {BACKEND.name}, {BACKEND.renderer}")
    timer = Timer()
    originals = (render.CameraRenderer.render, pipeline.detect, obstacle_map.ObstacleMap.update)
    for backend in ("mujoco", "kinematic"):
        def on(name, be=backend):
            sc = scn.load(name)
            return scn.with_run(sc, "bench_perception", backend=be)

        oracle, _ = best_wall(on("paper-circle"), args.repeats)
        timer.__init__()
        render.CameraRenderer.render = timer.wrap("render", originals[0])
        pipeline.detect = timer.wrap("detect", detect_mod.detect)
        obstacle_map.ObstacleMap.update = timer.wrap("fuse", originals[2])
        try:
            perceived, r = best_wall(on("paper-circle-perceived"), args.repeats)
        finally:
            render.CameraRenderer.render, pipeline.detect, obstacle_map.ObstacleMap.update = \
                originals
        frames = timer.calls["render"]
        per = {k: 1e3 * v / max(frames, 1) for k, v in timer.total.items()}
        print(f"{backend}: paper-circle {oracle:.2f} s, paper-circle-perceived {perceived:.2f} s "
              f"({r.status.value}), ratio {perceived / oracle:.2f}x")
        print(f"  per frame ({frames // args.repeats} frames a run, 160x120): render "
              f"{per['render']:.2f} ms, detect {per['detect']:.2f} ms, fuse {per['fuse']:.3f} ms,"
              f" total {sum(per.values()):.2f} ms")


if __name__ == "__main__":
    main()
