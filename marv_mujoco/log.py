"""The trajectory log: one row per control instant, in the schema every backend shares.

``SCHEMA`` is the one description of trajectory.npz: each entry names a key,
its shape, unit and meaning, and says where its value comes from. The log's
arrays are allocated from it, ``TrajectoryLog.record`` fills them from it,
``schema_markdown`` writes the table of ``docs/outputs.md`` from it (a test
checks the two agree), and ``validate`` checks a loaded log against it.

Shapes are per row, in symbols: N trailers, M obstacles, nq the MuJoCo scene's
qpos size, D and K the logged detections and map tracks
(``[perception] max_detections`` and ``max_tracks``); T rows come first.
State keys are the true plant; q, q_tilde, U and the references are the
controller's, computed from what it measured. Without faults the two coincide.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from marv_mujoco.actuation import Actuation
from marv_mujoco.atomic import atomic_path
from marv_mujoco.controllers import chain, footprints
from marv_mujoco.controllers.state import SystemState

# Where a key comes from.
EVERY_RUN = "every run"
STATIC = "every run, once"   # no time axis
BOXES = "every run with a box obstacle, once"
_ONCE = (STATIC, BOXES)  # no time axis
MUJOCO = "MuJoCo backend"
MUJOCO_WIND = "MuJoCo backend, with [wind]"
CHAIN_TASK = 'with [avoidance] elements = "all"'
PERCEPTION = "with [perception] enabled"
TERRAIN = "with [terrain]"   # a terrain other than the flat floor (``backends.base.Pose3D``)
CONTROLLER = "every run whose controller reports it"  # ``controllers.interface`` signals
PLANNED = 'with [path] kind = "planned"'  # written by the runner (``planned_run``)


@dataclass(frozen=True)
class LoopSignals:
    """What the runner adds to one row beside the true state and the controller's output.

    Attributes:
        measured: the state the controller saw (the true one without sensing faults).
        fresh: the measurement was received (not held).
        actuation: what the robots executed.
        path_error: m, the reference element's distance to the path (the
            controller's, or the true one where the runner computes it).
        perception: the period's ``perception.PerceptionRow``, or None without perception.
        perceived: the controller avoids the perceived map, not the scenario's obstacles.
        path_s: m, the arc length of the controller's desired point, or of the
            true reference element's closest point when the controller reports none.
    """

    measured: SystemState
    fresh: bool
    actuation: Actuation
    path_error: float
    perception: Any = None
    perceived: bool = False
    path_s: float = math.nan


class _Row:
    """The values one row is filled from, with the chain's geometry worked out once."""

    __slots__ = ("state", "out", "loop", "psi", "axles", "gamma", "geom", "measured_psi",
                 "widths", "n_obstacles", "_map")

    def __init__(self, state: SystemState, out, loop: LoopSignals, geom, widths, n_obstacles):
        m = state.marv
        self.state, self.out, self.loop = state, out, loop
        # Plain floats: every key below reads them, every instant.
        self.psi = np.asarray(m.psi, float).tolist()
        self.geom = geom
        self.axles = chain.axle_list(m.x0, m.y0, self.psi, geom)
        self.gamma = chain.hitch_list(self.psi)
        self.measured_psi = loop.measured.marv.psi
        self.widths, self.n_obstacles = widths, n_obstacles
        self._map = None

    @property
    def U(self) -> np.ndarray:
        """The scenario's obstacles' potentials; NaN where the controller uses the map."""
        return np.full(self.n_obstacles, np.nan) if self.loop.perceived else self.out.U

    def _table(self, rows, width: int) -> np.ndarray:
        t = np.full((width, 4), np.nan)
        for i, r in enumerate(rows[:width]):
            t[i] = r
        return t

    @property
    def detections(self) -> np.ndarray:
        """(D, 4) x, y, radius, pixels of this period's detections."""
        res = self.loop.perception.result
        return self._table([(d.x, d.y, d.radius, d.pixels) for d in res.detections],
                           self.widths[0])

    @property
    def rejections(self) -> np.ndarray:
        """(D, 4) x, y, reason, pixels of this period's rejected blobs."""
        res = self.loop.perception.result
        return self._table([(r.x, r.y, int(r.reason), r.pixels) for r in res.rejections],
                           self.widths[0])

    def map_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K, 5) x, y, radius, sigma, hits; (K,) confirmed; (K,) the controller's U.

        Built once per row: three keys read it.
        """
        if self._map is None:
            self._map = self._build_map()
        return self._map

    def _build_map(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        k = self.widths[1]
        rows, conf, u = np.full((k, 5), np.nan), np.zeros(k, bool), np.full(k, np.nan)
        for tr in self.loop.perception.tracks:
            rows[tr.slot] = (tr.x, tr.y, tr.radius, tr.sigma, tr.hits)
            conf[tr.slot] = tr.order >= 0
            if self.loop.perceived and 0 <= tr.order < len(getattr(self.out, "U", ())):
                u[tr.slot] = self.out.U[tr.order]
        return rows, conf, u


@dataclass(frozen=True)
class Key:
    """One key of trajectory.npz.

    Attributes:
        name: the key.
        shape: per-row shape, in symbols N, N+1, M, nq or integers.
        unit: SI unit(s), rad for angles ("" for flags).
        meaning: what it holds.
        source: which runs write it (EVERY_RUN, CONTROLLER, STATIC, MUJOCO, MUJOCO_WIND,
            CHAIN_TASK, PERCEPTION, TERRAIN).
        dtype: "float" or "bool".
        value: the row's value, from the runner's signals (keys of every run only).
        signal: the controller output attribute it reads (``controllers.interface.SIGNALS``);
            the key is written only for a controller that reports it.
    """

    name: str
    shape: tuple[Any, ...]
    unit: str
    meaning: str
    source: str = EVERY_RUN
    dtype: str = "float"
    value: Callable[[_Row], Any] | None = None
    signal: str | None = None


def _k(name, shape, unit, meaning, value=None, dtype="float", source=EVERY_RUN) -> Key:
    return Key(name, shape, unit, meaning, source, dtype, value)


def _c(name, shape, unit, meaning, dtype="float", signal=None, source=CONTROLLER) -> Key:
    """A key of the controller's output attribute `signal` (default: its own name)."""
    attr = signal or name
    return Key(name, shape, unit, meaning, source, dtype, lambda r: getattr(r.out, attr), attr)


SCHEMA: tuple[Key, ...] = (
    _k("t", (), "s", "time", lambda r: r.state.t),
    _k("tractor_pose", (3,), "m, m, rad", "x, y, psi of the tractor's axle midpoint",
       lambda r: (r.state.marv.x0, r.state.marv.y0, r.psi[0])),
    _k("trailer_poses", ("N", 3), "m, m, rad", "x, y, psi of each trailer's axle midpoint",
       lambda r: [v for (x, y), p in zip(r.axles[1:], r.psi[1:], strict=True)
                  for v in (x, y, p)]),
    _k("poi", (3,), "m", "PoI, the rear of the last trailer (z: the ground's height under "
       "it, 0 on the flat floor)",
       lambda r: (*chain.poi_position(*r.axles[-1], r.psi[-1], r.geom.poi_offset),
                  r.state.marv.poi_z)),
    _k("gamma", ("N",), "rad", "hitch angles psi_{i-1} - psi_i",
       lambda r: r.gamma),
    _k("psi_rate", ("N+1",), "rad/s", "heading rate of every element, tractor first",
       lambda r: r.state.marv.psi_rate),
    _k("uav_pos", (3,), "m", "UAV position", lambda r: r.state.uav.pos),
    _k("uav_yaw", (), "rad", "UAV yaw", lambda r: r.state.uav.yaw),
    _k("uav_velocity", (4,), "m/s, rad/s", "UAV world vx, vy, vz and yaw rate",
       lambda r: (*r.state.uav.vel, r.state.uav.yaw_rate)),
    _c("q", (6,), "m, m, m, m, rad, rad", "formation variables x_f y_f z_f rho alpha beta "
       "(x_f, y_f: the PoI reversing, the tractor's axle midpoint forward)"),
    _c("q_desired", (6,), "m, m, m, m, rad, rad", "desired formation variables q_d"),
    _c("q_tilde", (6,), "m, m, m, m, rad, rad", "q_d - q, angles wrapped"),
    _c("desired_point", (2,), "m", "path point used as (x_fd, y_fd): the closest to the "
       "reference element (the PoI reversing, the tractor's axle forward)"),
    _k("path_s", (), "m", "arc length (manoeuvre progress on a segments path) of the desired "
       "point of a built-in controller without sensing faults; otherwise of the true "
       "reference element's closest point (what the judge used)",
       lambda r: r.loop.path_s),
    _k("path_error", (), "m", "distance of the reference element (the PoI reversing, the "
       "tractor's axle forward) to the path", lambda r: r.loop.path_error),
    _k("tractor_velocity", (2,), "m/s, rad/s", "measured u_0, w_0 of the tractor",
       lambda r: (r.state.marv.u0, r.state.marv.w0)),
    _c("tractor_kinematic_ref", (2,), "m/s, rad/s", "u_0ref, w_0ref before dynamic compensation"),
    _k("tractor_command", (2,), "m/s, rad/s",
       "the controller's u_0ref, w_0ref, after compensation (executed: tractor_applied)",
       lambda r: r.out.commands.tractor),
    _c("trailer_ref", (2,), "m/s, rad/s", "u_Nref, w_Nref of the last trailer"),
    _c("poi_velocity_ref", (2,), "m/s", "PoI velocity reference after avoidance (forward: the "
       "PoI velocity the tractor's reference implies)"),
    _k("uav_command", (4,), "1", "the controller's normalised body vx, vy, vz, yaw-rate "
       "commands for the autopilot (executed: uav_applied)", lambda r: r.out.commands.uav),
    _c("uav_velocity_ref", (4,), "m/s, rad/s", "UAV world velocity and yaw-rate reference"),
    _c("avoidance_active", (), "", "the avoidance weight is > 0", "bool"),
    _c("avoidance_weight", (), "1", "avoidance weight sigma in [0, 1]"),
    _c("chain_avoidance_weight", (), "1", "activation weight sigma_c of the chain task "
       "(controllers/chain_avoidance.py)", signal="chain_weight", source=CHAIN_TASK),
    _c("gain_adjust_active", (), "", "eqs. (31)-(33) in force", "bool"),
    _c("gains", (5,), "m/s, m/s, m/s, 1/s, 1/s", "K_1f x, y, z; k_u; k_w in use"),
    Key("U", ("M",), "1", "potential of each obstacle at its believed position (NaN with "
        'perceived obstacles: see map_U)', CONTROLLER, "float", lambda r: r.U, "U"),
    _k("measured_tractor_pose", (3,), "m, m, rad", "tractor_pose as the controller saw it",
       lambda r: (r.loop.measured.marv.x0, r.loop.measured.marv.y0, r.measured_psi[0])),
    _k("measured_gamma", ("N",), "rad", "gamma as the controller saw it",
       lambda r: r.gamma if r.measured_psi is r.state.marv.psi
       else chain.hitch_list(r.measured_psi)),
    _k("measured_uav_pos", (3,), "m", "uav_pos as the controller saw it",
       lambda r: r.loop.measured.uav.pos),
    _k("measurement_fresh", (), "", "False where the measurement was lost and the last held",
       lambda r: r.loop.fresh, "bool"),
    _k("tractor_applied", (2,), "m/s, rad/s",
       "u_0ref, w_0ref the Pioneer executed (after lost commands and actuator limits)",
       lambda r: r.loop.actuation.commands.tractor),
    _k("uav_applied", (4,), "1", "body commands the Bebop executed",
       lambda r: r.loop.actuation.commands.uav),
    _k("tractor_delivered", (), "", "the tractor received this period's command",
       lambda r: r.loop.actuation.tractor_delivered, "bool"),
    _k("uav_delivered", (), "", "the UAV received this period's command",
       lambda r: r.loop.actuation.uav_delivered, "bool"),
    _k("tractor_saturated", (), "", "an actuator limit changed the tractor's command",
       lambda r: r.loop.actuation.tractor_saturated, "bool"),
    _k("uav_saturated", (), "", "an actuator limit changed the UAV's command",
       lambda r: r.loop.actuation.uav_saturated, "bool"),
    _k("frame_processed", (), "", "a camera frame was rendered and processed this period",
       lambda r: r.loop.perception.frame, "bool", PERCEPTION),
    _k("frame_dropped", (), "", "this period's camera frame was lost",
       lambda r: r.loop.perception.dropped, "bool", PERCEPTION),
    _k("detections", ("D", 4), "m, m, m, px", "x, y, radius and pixel count of each obstacle "
       "detected in this period's frame (NaN rows: none)", lambda r: r.detections,
       source=PERCEPTION),
    _k("rejections", ("D", 4), "m, m, 1, px", "x, y (at the obstacles' top height), reason "
       "(1 border, 2 MARV body, 3 size, 4 shape) and pixel count of each rejected blob",
       lambda r: r.rejections, source=PERCEPTION),
    _k("map", ("K", 5), "m, m, m, m, 1", "each map track's x, y, radius, centre sigma and "
       "detections fused (NaN rows: free slots)", lambda r: r.map_rows()[0], source=PERCEPTION),
    _k("map_confirmed", ("K",), "", "the track is confirmed (only these reach the controller)",
       lambda r: r.map_rows()[1], "bool", PERCEPTION),
    _k("map_U", ("K",), "1", "potential of each confirmed track as the controller computed it "
       "(with perceived obstacles; NaN otherwise)", lambda r: r.map_rows()[2],
       source=PERCEPTION),
    _k("map_overflow", (), "1", "detections dropped so far because every map slot was taken "
       "(perception.max_tracks): an obstacle first seen while it is full never reaches the "
       "controller",
       lambda r: r.loop.perception.overflow, source=PERCEPTION),
    _k("obstacles_in_view", ("M",), "", "ground truth: the obstacle's top lies wholly in the "
       "frame, seen from the true UAV pose", lambda r: r.loop.perception.in_view, "bool",
       PERCEPTION),
    _k("obstacles", ("M", 3), "m", "x, y, radius (NaN: a box) of each obstacle", source=STATIC),
    _k("obstacle_boxes", ("M", 3), "m, m, rad", "length, width and yaw of each box obstacle "
       "(its sides along its own x and y; NaN rows for cylinders)", source=BOXES),
    _k("obstacles_believed", ("M", 3), "m", "the obstacles as the controller knows them "
       "(NaN with perceived obstacles: see map)", source=STATIC),
    _k("qpos", ("nq",), "MuJoCo", "the scene's full qpos (for replaying and video)",
       source=MUJOCO),
    _k("axle_lateral_slip", ("N+1",), "m/s",
       "sideways velocity of each axle midpoint, tractor first", source=MUJOCO),
    _k("wheel_slip", (2,), "m/s",
       "rim speed minus ground speed of the left and right drive wheels", source=MUJOCO),
    _k("marv_obstacle_distance", ("M",), "m",
       "smallest signed distance from any MARV collision geom to each obstacle", source=MUJOCO),
    _k("uav_obstacle_distance", ("M",), "m",
       "smallest signed distance from the UAV's collision geoms to each obstacle",
       source=MUJOCO),
    _k("obstacle_contact", ("M",), "", "a body other than the floor touches each obstacle",
       dtype="bool", source=MUJOCO),
    _k("wind_velocity", (2,), "m/s", "wind held over the period, world x, y",
       source=MUJOCO_WIND),
    _k("element_z", ("N+1",), "m", "height of each axle midpoint, tractor first",
       source=TERRAIN),
    _k("element_roll", ("N+1",), "rad", "roll of each element about its forward axis (left "
       "side up +)", source=TERRAIN),
    _k("element_pitch", ("N+1",), "rad", "pitch of each element about its left axis (nose "
       "down +; z-y-x Euler angles after the heading psi)", source=TERRAIN),
    _k("wheel_contact", ("N+1", 2), "", "each element's left and right wheel touches the "
       "ground", dtype="bool", source=TERRAIN),
    _k("plan_version", (), "1", "the plan the controller follows: 0 the first, one more per "
       "replan (summary: replans)", source=PLANNED),
)
BY_NAME = {k.name: k for k in SCHEMA}


def row_shape(key: Key, n_trailers: int, n_obstacles: int, nq: int | None = None,
              widths: tuple[int, int] = (0, 0)) -> tuple:
    """A key's per-row shape in numbers (nq None: that axis is left as -1).

    Args:
        key: the key.
        n_trailers: N.
        n_obstacles: M.
        nq: the scene's qpos size, or None.
        widths: (D, K), the perception keys' widths.
    """
    sizes = {"N": n_trailers, "N+1": n_trailers + 1, "M": n_obstacles,
             "nq": -1 if nq is None else nq, "D": widths[0], "K": widths[1]}
    return tuple(sizes[d] if isinstance(d, str) else d for d in key.shape)


def row_bytes(n_trailers: int, n_obstacles: int, nq: int | None,
              widths: tuple[int, int] = (0, 0)) -> int:
    """Bytes of one row of the log, at most.

    Every run's keys, the chain task's, a terrain's, a plan's, the MuJoCo backend's
    when nq is given, and perception's (widths (D, K); zero-width without perception).
    """
    total = 0
    for k in SCHEMA:
        if k.source in (EVERY_RUN, CONTROLLER, CHAIN_TASK, PERCEPTION, TERRAIN, PLANNED) or (
                nq is not None and k.source in (MUJOCO, MUJOCO_WIND)):
            size = int(np.prod(row_shape(k, n_trailers, n_obstacles, nq, widths),
                               dtype=np.int64))
            total += size * (1 if k.dtype == "bool" else 8)
    return total


def _shape_text(key: Key) -> str:
    dims = ("T", *key.shape) if key.source not in _ONCE else key.shape
    return "(" + ",".join(str(d) for d in dims) + ("," if len(dims) == 1 else "") + ")"


def schema_markdown() -> str:
    """The Markdown table of docs/outputs.md, one line per key of ``SCHEMA``."""
    lines = ["| key | shape | unit | meaning | written by |", "|---|---|---|---|---|"]
    for k in SCHEMA:
        lines.append(f"| `{k.name}` | {_shape_text(k)} | {k.unit or 'bool'} | {k.meaning} | "
                     f"{k.source} |")
    return "\n".join(lines) + "\n"


def widths(spec) -> tuple[int, int]:
    """(D, K) of a ``[perception]`` table: the widths of the perception keys."""
    return (spec.max_detections, spec.max_tracks)


class LogError(ValueError):
    """A trajectory file that is not a log of this tool (the message says what is wrong)."""


def row_sources(chain_task: bool = False, perception=None, terrain: bool = False,
                planned: bool = False) -> frozenset[str]:
    """The sources whose keys a run writes on every row (the controller's own aside).

    The one answer to "which keys does this run's log hold", for the writer
    (``TrajectoryLog``) and the reader (``load``) alike. The TERRAIN keys (the
    backend's ``extra``, as the MuJoCo backend's) and the PLANNED key come from the runner.

    Args:
        chain_task: ``[avoidance] elements = "all"``.
        perception: the ``[perception]`` table, or None.
        terrain: the run has a terrain other than the flat floor.
        planned: the run plans its path.
    """
    on = perception is not None and perception.enabled
    flags = {CHAIN_TASK: chain_task, PERCEPTION: on, TERRAIN: terrain, PLANNED: planned}
    return frozenset({EVERY_RUN, CONTROLLER, *(s for s, f in flags.items() if f)})


def scenario_sources(sc) -> frozenset[str]:
    """``row_sources`` of a scenario's run, and BOXES where it has a box."""
    rows = row_sources(sc.controller.avoidance.elements == "all", sc.perception,
                       not sc.terrain.flat, sc.path.planned)
    return rows | {BOXES} if any(o.is_box for o in sc.obstacles) else rows


def terrain_row(pose) -> dict[str, np.ndarray]:
    """The TERRAIN keys of one instant from the backend's ``base.Pose3D``."""
    return {"element_z": pose.z, "element_roll": pose.roll, "element_pitch": pose.pitch,
            "wheel_contact": pose.wheel_contact}


def validate(arrays: dict[str, np.ndarray], n_trailers: int, n_obstacles: int,
             widths: tuple[int, int] = (0, 0), sources=frozenset({EVERY_RUN})) -> list[str]:
    """What is wrong with a loaded log, against ``SCHEMA`` and the scenario's sizes.

    Args:
        arrays: the log's arrays.
        n_trailers: N of its scenario.
        n_obstacles: M of its scenario.
        widths: (D, K) of its ``[perception]`` table.
        sources: the sources whose keys it must hold (``row_sources``) besides the
            static ones; a controller's signal's key is never required.

    Returns:
        One line per problem; empty for a sound log.
    """
    problems = []
    required = (set(sources) - {CONTROLLER}) | {STATIC}
    missing = [k.name for k in SCHEMA if k.source in required and k.signal is None
               and k.name not in arrays]
    if missing:
        problems.append("missing " + ", ".join(missing))
    unknown = sorted(set(arrays) - set(BY_NAME))
    if unknown:
        problems.append("unknown keys " + ", ".join(unknown))
    t = arrays.get("t")
    rows = len(t) if isinstance(t, np.ndarray) and t.ndim == 1 else None
    for name, a in ((n, a) for n, a in arrays.items() if n in BY_NAME):
        key = BY_NAME[name]
        nq = a.shape[-1] if name == "qpos" and a.ndim == 2 else None
        want = row_shape(key, n_trailers, n_obstacles, nq, widths)
        if key.source not in _ONCE:
            want = (rows if rows is not None else -1, *want)
        if a.shape != want:
            problems.append(f"{name} has shape {a.shape}, expected "
                            f"{tuple('T' if d == -1 else d for d in want)}")
        elif (key.dtype == "bool") != (a.dtype == bool) or a.dtype.kind not in "fb":
            problems.append(f"{name} has dtype {a.dtype}")
    if rows == 0:
        problems.append("no rows")
    elif rows is not None and t.dtype.kind == "f":
        if not np.all(np.isfinite(t)):
            problems.append("t is not finite")
        elif np.any(np.diff(t) <= 0):
            problems.append("t does not increase")
    return problems


def load(path, sc) -> dict[str, np.ndarray]:
    """Read trajectory.npz and check it against the schema and its scenario.

    Args:
        path: the .npz file.
        sc: the run's scenario (for N and M).

    Returns:
        The arrays.

    Raises:
        LogError: unreadable, not an npz of arrays, or not matching the schema.
    """
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise LogError(f"{path}: no such trajectory file") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise LogError(f"{path}: not a readable trajectory ({type(exc).__name__}: "
                       f"{exc})") from None
    problems = validate(arrays, sc.controller.geometry.n_trailers, len(sc.obstacles),
                        widths(sc.perception), scenario_sources(sc))
    if problems:
        raise LogError(f"{path}: not a trajectory of this scenario: " + "; ".join(problems[:4])
                       + (f"; and {len(problems) - 4} more" if len(problems) > 4 else ""))
    return arrays


class TrajectoryLog:
    """Preallocated arrays filled one control instant at a time.

    Args:
        capacity: maximum number of rows.
        geom: chain lengths (for the trailer poses).
        obstacles: the scenario's obstacles.
        chain_task: also the chain task's keys (``[avoidance] elements = "all"``).
        perception: the ``[perception]`` table: with it enabled, also its keys.
        signals: the controller's ``signals`` (``controllers.interface``): its keys
            are written, the other controllers' are absent; None writes them all.
    """

    def __init__(self, capacity: int, geom, obstacles, chain_task: bool = False,
                 perception=None, signals=None):
        n, m = geom.n_trailers, len(obstacles)
        self.geom = geom
        self.capacity = capacity
        self.n = 0
        sources = row_sources(chain_task, perception)
        self.widths = widths(perception) if PERCEPTION in sources else (0, 0)
        self._keys = tuple(k for k in SCHEMA if k.source in sources
                           and (k.signal is None or signals is None or k.signal in signals))
        # One (capacity, width) buffer per dtype, each key a view of its columns:
        # a row is written with one assignment per dtype (``record``).
        shapes = {k.name: row_shape(k, n, m, None, self.widths) for k in self._keys}
        self._groups = []
        self.data = {}
        for dtype, fill in ((float, np.nan), (bool, False)):
            keys = tuple(k for k in self._keys if (k.dtype == "bool") == (dtype is bool))
            sizes = [math.prod(shapes[k.name]) for k in keys]
            buf = np.full((capacity, sum(sizes)), fill, dtype)
            start = 0
            for k, size in zip(keys, sizes, strict=True):
                view = buf[:, start:start + size].reshape(capacity, *shapes[k.name])
                if view.size and not np.shares_memory(view, buf):  # never a copy
                    raise RuntimeError(f"log key {k.name}: not a view of the row buffer")
                self.data[k.name] = view
                start += size
            self._groups.append((buf, keys))
        self.static = footprints.log_tables(obstacles)
        self.static["obstacles_believed"] = self.static["obstacles"].copy()
        self.extra: dict[str, np.ndarray] = {}

    def signal_shapes(self, perceived: bool = False) -> dict[str, tuple | None]:
        """Per-row shape of each controller signal this log writes or the runner reads.

        path_s and path_error are scalars; None stands for any length.

        Args:
            perceived: the controller avoids the perceived map: its U has the map's
                length (the log's U is then NaN, ``map_U`` holds it).
        """
        shapes: dict[str, tuple | None] = {"path_s": (), "path_error": ()}
        shapes.update({k.signal: self.data[k.name].shape[1:] for k in self._keys
                       if k.signal is not None})
        if perceived and "U" in shapes:
            shapes["U"] = None
        return shapes

    def set_believed_obstacles(self, obstacles, known: bool = True) -> None:
        """Record the obstacles as the controller knows them (default: the true ones).

        Args:
            obstacles: the controller's obstacles, one per scenario obstacle.
            known: False when the controller perceives them instead (rows of NaN).
        """
        table = footprints.obstacle_table(obstacles)
        self.static["obstacles_believed"] = table if known else np.full_like(table, np.nan)

    def last_time(self) -> float:
        """Time of the last row, s (0 if empty)."""
        return float(self.data["t"][self.n - 1]) if self.n else 0.0

    def record(self, state: SystemState, out, extra: dict, loop: LoopSignals) -> None:
        """Append one control instant.

        Args:
            state: the true state.
            out: the controller's output (``controllers.ControllerOutput``).
            extra: backend-specific signals, keys of ``SCHEMA``.
            loop: measured state, actuation and true PoI.
        """
        k = self.n
        row = _Row(state, out, loop, self.geom, self.widths, self.static["obstacles"].shape[0])
        for buf, keys in self._groups:
            flat = []
            for key in keys:  # C order, as numpy writes a value; inline: 40 keys a row
                value = key.value(row)
                kind = type(value)
                if kind is float or kind is bool or kind is np.float64 or kind is int:
                    flat.append(value)
                elif kind is np.ndarray:
                    flat += value.ravel().tolist()
                elif kind is tuple or kind is list:
                    flat += value  # flat ones (a nested one fails the size check below)
                else:
                    flat += np.ravel(value).tolist()
            try:
                if len(flat) != buf.shape[1]:
                    raise ValueError("row of the wrong size")
                buf[k] = flat
            except (ValueError, TypeError):  # a value of another shape: key by key, to name it
                self._record_keys(k, keys, row)
        for name, v in extra.items():
            v = np.asarray(v)
            if name not in self.extra:  # allocated on its first row, like the others up front
                self.extra[name] = np.zeros((self.capacity, *v.shape), v.dtype)
            self.extra[name][k] = v
        self.n = k + 1

    def _record_keys(self, k: int, keys, row: _Row) -> None:
        """Write row k key by key (raises ValueError naming a key whose value does not fit)."""
        for key in keys:
            column = self.data[key.name]
            value = np.asarray(key.value(row))
            try:
                column[k] = value.reshape(column.shape[1:])
            except (ValueError, TypeError) as exc:
                raise ValueError(f"log key {key.name}: a value of shape {value.shape} "
                                 f"where {column.shape[1:]} is logged ({exc})") from None

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows logged so far, plus static and backend-specific keys."""
        out = {k: v[: self.n].copy() for k, v in self.data.items()}
        out.update(self.static)
        # Complete rows only: an interrupt in record() can leave an extra key a row ahead.
        out.update({k: v[: self.n].copy() for k, v in self.extra.items()})
        return out


def save_npz(path, arrays: dict[str, np.ndarray]) -> None:
    """Write a trajectory with np.savez_compressed, atomically (see ``marv_mujoco.atomic``)."""
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, **arrays)
