"""The closed loop: backend -> controller stack -> log, under a zero-order hold.

The runner knows neither how a backend integrates nor how the controller
computes; it samples the state every T_s, holds the commands for T_s, logs
every instant and decides how the run ended.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from marv_mujoco import controller_kinds
from marv_mujoco.actuation import Actuation, CommandChannel
from marv_mujoco.backends import BackendDivergedError, KinematicBackend
from marv_mujoco.backends.kinematic import Bodies
from marv_mujoco.backends.kinematic_terrain import Stance
from marv_mujoco.controllers import ControllerConfig, chain, interface, maneuver
from marv_mujoco.controllers.state import Commands, SystemState
from marv_mujoco.guard import ControllerError, Guard, read_only
from marv_mujoco.judge import Judge
from marv_mujoco.models import robots
from marv_mujoco.perception import BlindCameraError
from marv_mujoco.planned_run import Replanner
from marv_mujoco.planning.problem import ChainStart, NoPlanError
from marv_mujoco.scenario import Scenario, check_backend_support, initial_conditions
from marv_mujoco.sensing import Sensor, believed_obstacles
from marv_mujoco.status import RunStatus, Terminated
from marv_mujoco.terrain import Surface

from .log import LoopSignals, TrajectoryLog, terrain_row


@dataclass
class RunResult:
    """A finished (or stopped) run.

    Attributes:
        status: how it ended.
        reason: human-readable reason, with the time.
        log: everything logged up to the end.
        wall_time: s spent in the loop.
        backend: the backend that ran (for what only it can write, e.g. its model).
        plans: a planned run's plans, in order (``planned_run.PlanRecord``); empty
            for every other path.
    """

    status: RunStatus
    reason: str
    log: TrajectoryLog
    wall_time: float
    backend: object = None
    plans: tuple = field(default=())


def make_backend(sc: Scenario, surface: Surface | None = None):
    """Build the scenario's backend at its initial conditions.

    Args:
        sc: the scenario.
        surface: the scenario's ``terrain.Surface`` where the caller has built it
            (the kinematic backend drives on it); None builds it when there is a terrain.

    Raises:
        ScenarioError: disturbances the backend cannot simulate.
    """
    check_backend_support(sc)
    tractor, gamma, uav_pos, uav_yaw = initial_conditions(sc)
    if sc.run.backend == "mujoco":
        from marv_mujoco.backends.mujoco_backend import MujocoBackend
        return MujocoBackend(sc, tractor, gamma, uav_pos, uav_yaw)
    if sc.run.backend == "kinematic":
        c = sc.controller
        uav = robots.bebop()
        bodies = Bodies(sc.obstacles, robots.chain_hull(c.geometry.n_trailers),
                        (uav.footprint.rear, uav.footprint.front, uav.footprint.half_width),
                        uav.hull_half_height)
        if surface is None and not sc.terrain.flat:
            surface = Surface(sc.terrain)
        p = robots.pioneer()
        stance = Stance(p.track, 2.0 * robots.trailer().wheel_offset, p.caster)
        return KinematicBackend(c.geometry, c.pioneer, c.bebop, tractor, gamma, uav_pos,
                                uav_yaw, dt=sc.run.dt, bodies=bodies, surface=surface,
                                stance=stance)
    raise ValueError(f"unknown backend {sc.run.backend!r}")  # validated by the scenario


CUSP_BAND = 0.25  # m: how far short of a cusp the truth follows a tractor that has turned


class _Truth:
    """The true reference element's path progress and path error.

    The reference element is the PoI where the MARV reverses and the tractor's
    axle midpoint where it drives forward (``controllers.maneuver``).
    """

    def __init__(self, path, geometry, path_s: float, speed: float, switch: float = 0.0):
        self.path, self.geometry, self.s, self.speed = path, geometry, path_s, speed
        self.switch = switch  # m, [cusp] switch_distance

    def _on_legs(self, state) -> tuple[float, float]:
        """The true element's progress and error on a manoeuvre.

        The leg changes as ``maneuver.drive`` changes it, at the switch distance
        from the leg's end (or within ``CUSP_BAND`` of it once the tractor drives
        the next leg's way), and the new element is searched on all of its leg (a
        hint would keep the truth on the old leg, and the judge would see a stall).
        """
        man = self.path
        i = man.leg_at(self.s)
        leg = man.legs[i]
        x, y = maneuver.reference_point(state.marv, leg.sign, self.geometry)
        cp = leg.path.closest(x, y, leg.local(self.s - leg.start))
        remaining = leg.length - leg.progress(cp.s)
        # A controller switches on what it measured: with a biased measurement the true
        # element can stop short of the switch distance, and the tractor then drives
        # the next leg's way (sign of the true u_0) within CUSP_BAND of the end.
        turned = leg.sign * state.marv.u0 < 0.0 and remaining <= CUSP_BAND
        if (remaining <= self.switch or turned) and i + 1 < len(man.legs):
            leg = man.legs[i + 1]
            x, y = maneuver.reference_point(state.marv, leg.sign, self.geometry)
            cp = leg.path.closest(x, y, None)
        self.s = leg.start + leg.progress(cp.s)
        return self.s, math.hypot(cp.x - x, cp.y - y)

    def __call__(self, state) -> tuple[float, float]:
        if isinstance(self.path, maneuver.Maneuver):
            return self._on_legs(state)
        sign = maneuver.direction(self.path, self.s, self.speed)
        x, y = maneuver.reference_point(state.marv, sign, self.geometry)
        cp = self.path.closest(x, y, self.s)
        self.s = cp.s
        return cp.s, math.hypot(cp.x - x, cp.y - y)


class Plant:
    """One run's plant as a control loop sees it: the backend behind sensing and links.

    Everything here is built from the scenario alone: the runner and the
    environments (``marv_mujoco.envs``) drive the same plant through the same
    methods, so they sense, transmit, advance and judge alike, in one order.
    One control period is :meth:`step` (transmit, what the loop records,
    advance T_s, sense); :meth:`check` judges the instant last sensed. The
    runner checks an instant once its controller has spoken (the verdict takes
    that instant's commands and, from the paper's controller, its path
    progress); an environment checks the instant it returns, after ``step``.

    Args:
        sc: the scenario.
        backend: a Backend; by default the scenario's, at its initial conditions.
        controller: a controller (``controllers.interface``) instead of the scenario's
            ``[controller] kind``.

    Attributes:
        backend: the simulation.
        controller: the scenario's controller (``controllers.interface``).
        config: the controller's parameters, path and believed obstacles.
        believed: the obstacles as the controller knows them (``sensing``).
        sample_time: T_s, s.
        n_steps: control periods of the run (n_steps + 1 instants).
        sensor: the sensing layer.
        channel: the command links and actuator limits.
        truth: the true PoI's path progress.
        judge: the run's checks.
        sensing_faults: the measured state may differ from the true one.
        terrain: the scenario has a terrain other than the flat floor.
        surface: its ``terrain.Surface`` (None on the flat floor).
        true_state, measured, fresh: the last :meth:`sense` (None before it).
        path_s, path_error, contacts: what the last :meth:`check` judged on
            (m, m, the backend's contacts).
        judges_pose: whether :meth:`check` reads the backend's ``pose3d`` for the
            judge's tipping checks (not for the kinematic backend on the flat floor).
        plan_version: the version of the plan the controller follows (``plan_version``
            in the log); None on a path that is not planned.
    """

    def __init__(self, sc: Scenario, backend=None, controller=None):
        self.terrain = not sc.terrain.flat
        self.surface = Surface(sc.terrain) if self.terrain else None
        self.backend = make_backend(sc, self.surface) if backend is None else backend
        seed = sc.run.seed
        self.believed = believed_obstacles(sc.sensing, sc.obstacles, seed)
        self.controller = controller_kinds.load(sc.controller_spec.kind) if controller is None \
            else controller
        self.config = ControllerConfig(sc.controller, sc.path_geometry, self.believed,
                                       robots.chain_hull(sc.controller.geometry.n_trailers),
                                       sc.initial.path_s)
        self.sample_time = sc.controller.sample_time
        self.geometry = sc.controller.geometry
        self.n_steps = int(round(sc.run.duration / self.sample_time))
        self.sensor = Sensor(sc.sensing, seed)
        self.channel = CommandChannel(sc.sensing.command_drop_rate, sc.limits,
                                      self.sample_time, seed)
        self.truth = _Truth(self.config.path, sc.controller.geometry, sc.initial.path_s,
                            sc.controller.path_speed, sc.controller.cusp.switch_distance)
        self.judge = Judge(sc, self.n_steps, self.surface)
        self.sensing_faults = sc.sensing.active
        self.true_state = self.measured = self.fresh = None
        self.path_s = self.path_error = math.nan
        self.contacts = ()
        # The ideal chain on the flat floor never tips: its pose is not read (flat runs'
        # cost and results stay as they were).
        self.judges_pose = not (sc.terrain.flat and self.backend.name == "kinematic")
        self.plan_version = 0 if sc.path.planned else None

    def follow(self, path, version: int) -> None:
        """Follow a new plan's manoeuvre from its start: the truth's and the judge's path."""
        self.config = replace(self.config, path=path, start_s=0.0)
        self.truth = _Truth(path, self.geometry, 0.0, self.truth.speed, self.truth.switch)
        self.judge.follow(path)
        self.plan_version = version

    def sense(self) -> tuple[SystemState, SystemState, bool]:
        """Observe the backend and measure it: (true state, measured state, fresh).

        Both states are read-only (``guard.read_only``): whoever is handed one, a
        controller or an agent's code, cannot rewrite the plant, the judge or the log.
        """
        state = self.backend.observe()
        self.true_state = read_only(state if self.surface is None else self._on_ground(state))
        measured, self.fresh = self.sensor.measure(self.true_state)
        self.measured = measured if measured is self.true_state else read_only(measured)
        return self.true_state, self.measured, self.fresh

    def _on_ground(self, state: SystemState) -> SystemState:
        """`state` with the ground's heights under the tractor's axle and the PoI filled in.

        The controllers' formation z_f (``MarvState.z0``, ``poi_z``): what a terrain
        map and the tracked pose give, read here so that controllers never see the terrain.
        """
        m = state.marv
        px, py = chain.poi_of(m.x0, m.y0, np.asarray(m.psi, float), self.geometry)
        marv = replace(m, z0=self.surface.height_at(m.x0, m.y0),
                       poi_z=self.surface.height_at(px, py))
        return replace(state, marv=marv)

    def step(self, commands: Commands, record=None, advance: bool = True) -> Actuation:
        """One control period: transmit `commands`, record, advance T_s, sense.

        Args:
            commands: what the controller or the agent asked for.
            record: called with the period's ``Actuation`` before the backend
                advances (the runner logs the instant there).
            advance: False at the last instant of a run: transmit and record only.

        Returns:
            What the robots executed.
        """
        act = self.channel.transmit(commands)
        if record is not None:
            record(act)
        if advance:
            self.backend.advance(act.commands, self.sample_time)
            self.sense()
        return act

    def check(self, commands: Commands, path: tuple[float, float] | None = None):
        """Judge the instant last sensed, on the true plant (``judge.Judge.check``).

        Args:
            commands: the commands of the instant (their finiteness is judged).
            path: (path_s, path_error), m, of the reference element, where the
                controller's own are the truth; None computes them from the truth.

        Returns:
            The verdict that ends the run, or None.
        """
        self.path_s, self.path_error = self.truth(self.true_state) if path is None else path
        self.contacts = self.backend.obstacle_contacts()
        pose = self.backend.pose3d() if self.judges_pose else None
        return self.judge.check(self.true_state, self.path_s, self.path_error, commands,
                                self.contacts, pose)

    def extra_log(self) -> dict:
        """The backend's own per-instant signals, and on a terrain its 3D pose (``log.TERRAIN``)."""
        extra = self.backend.extra_log()
        if self.terrain:
            extra = {**extra, **terrain_row(self.backend.pose3d())}
        if self.plan_version is not None:
            extra = {**extra, "plan_version": float(self.plan_version)}
        return extra

    def final(self) -> tuple[RunStatus, str]:
        """Status and reason of a run or episode that lasted its whole duration."""
        return self.judge.final(f"ran the full {self.n_steps * self.sample_time:g} s")


def _record(log: TrajectoryLog, plant: Plant, perceived: bool, reports_s: bool, out, prow,
            act: Actuation) -> None:
    """Log the instant the plant last sensed, as ``Plant.step`` records it (before advancing).

    Args:
        log: the run's log.
        plant: the plant, at the instant.
        perceived: the controller avoids the perceived map.
        reports_s: the controller reports its path progress (``path_s``).
        out: the controller's output of the instant.
        prow: the instant's ``perception.PerceptionRow``, or None.
        act: what the robots executed.
    """
    log.record(plant.true_state, out, plant.extra_log(),
               LoopSignals(plant.measured, plant.fresh, act, plant.path_error, prow, perceived,
                           out.path_s if reports_s else plant.path_s))


def _first_plan(sc: Scenario, replanner: Replanner | None) -> tuple[Scenario, str | None]:
    """The scenario driving its first plan, and None; or itself and why no plan was found.

    A planned run plans from its start (``[initial] pose``) around what its
    controller knows then: the believed obstacles, or with perceived obstacles
    only the ``known`` ones (the map is empty). Any other scenario is returned as it is.
    """
    if replanner is None:
        return sc, None
    tractor, gamma, _uav, _yaw = initial_conditions(sc)
    believed = believed_obstacles(sc.sensing, sc.obstacles, sc.run.seed)
    obstacles = tuple(o for o in believed if o.known) if sc.perception.perceived else believed
    try:
        plan = replanner.first(ChainStart.from_pose(tractor, gamma), obstacles)
    except NoPlanError as exc:
        return sc, f"no_plan: no plan at the start: {exc}"
    return sc.with_plan(plan.maneuver), None


def _replan(replanner: Replanner, plant: Plant, guard: Guard, cfg, mem, k: int, confirmed):
    """(config, memory): a new plan's, with fresh controller memory, where the plan broke.

    Raises:
        NoPlanError: the replan found none (``planned_run.Replanner.replan``).
    """
    marv = plant.measured.marv
    why = replanner.why(k, marv, plant.path_s, confirmed,
                        plant.judge.recent_progress(replanner.stall_rows))
    if why is None:
        return cfg, mem
    # Around what the controller knows now: the believed obstacles, or the map's and known.
    plan = replanner.replan(marv, cfg.obstacles, plant.measured.t, k, why)
    cfg = replace(cfg, path=plan.maneuver, start_s=0.0)
    plant.follow(plan.maneuver, replanner.version)
    return cfg, guard.reset(cfg)


def _new_log(sc: Scenario, plant: Plant) -> TrajectoryLog:
    """The run's empty log, with the obstacles as its controller believes them."""
    log = TrajectoryLog(plant.n_steps + 1, sc.controller.geometry, sc.obstacles,
                        sc.controller.avoidance.elements == "all", sc.perception,
                        plant.controller.signals)
    log.set_believed_obstacles(plant.believed, known=not sc.perception.perceived)
    return log


def _truths(plant: Plant) -> tuple[bool, bool]:
    """(own_truth, reports_s): the runner computes the path progress; the log has the controller's.

    A built-in controller's path progress is the truth unless the sensing layer
    altered what it saw, or it reports none; any other's is only its claim, and
    a claim must not decide the status or the summary (judged on the plant).
    The log's path_s is the one the judge used, so the summary's goal, segments and
    progress agree with the status (under sensing faults the controller's is measured).
    """
    controller = plant.controller
    trusted = controller_kinds.is_builtin(controller)
    own_truth = plant.sensing_faults or not trusted or \
        not {"path_s", "path_error"} <= controller.signals
    return own_truth, trusted and "path_s" in controller.signals and not own_truth


def simulate(sc: Scenario, backend=None, progress=None, controller=None,
             planner=None) -> RunResult:
    """Run a scenario in closed loop.

    Args:
        sc: the scenario.
        backend: a Backend; by default the scenario's, at its initial conditions.
        progress: optional callable(fraction) called every simulated second.
        controller: a controller instance (``controllers.interface``) instead of the
            scenario's ``[controller] kind``; it is checked against the protocol.
        planner: ``(problem, spec) -> Plan`` instead of ``planning.plan`` (``planned_run``).

    Returns:
        The result; a run that fails (``judge``), whose controller fails (status
        error, ``guard``), that finds no plan (status no_plan) or that is
        interrupted keeps its log.
    """
    if controller is not None:
        interface.check(controller)
    replanner = Replanner(sc, planner) if sc.path.planned else None
    planned_sc, no_plan = _first_plan(sc, replanner)
    plant = Plant(planned_sc, backend, controller)
    backend, cfg, n_steps = plant.backend, plant.config, plant.n_steps
    controller, perceived = plant.controller, sc.perception.perceived
    log = _new_log(sc, plant)
    plans = () if replanner is None else replanner.records
    if no_plan is not None:  # nothing to follow: the run ends before its first period
        return RunResult(RunStatus.NO_PLAN, no_plan, log, 0.0, backend, tuple(plans))
    perception = None
    if sc.perception.enabled:
        from marv_mujoco.perception.pipeline import Perception
        perception = Perception(sc, backend)
    # Unseen obstacles do not exist for the controller, but for those on the prior map
    # (``known``), given after the map's confirmed ones (whose order is kept).
    known, seen = tuple(o for o in plant.believed if o.known and perceived), ()
    if perceived:
        cfg = cfg.with_obstacles(known)
    prow = None
    guard = Guard(controller, log.signal_shapes(perceived))
    own_truth, reports_s = _truths(plant)
    record = partial(_record, log, plant, perceived, reports_s)
    t0 = time.perf_counter()
    try:
        mem = guard.reset(cfg)
        plant.sense()
        for k in range(n_steps + 1):
            state = plant.measured
            if perception is not None:
                prow = perception.step(k, plant.true_state, state)
                if perceived and perception.obstacles() is not seen:
                    seen = perception.obstacles()
                    cfg = cfg.with_obstacles(seen + known)
            if replanner is not None:
                cfg, mem = _replan(replanner, plant, guard, cfg, mem, k, seen)
            out = guard.step(state, mem, cfg)
            mem = out.memory
            # The run is judged on the plant, not on the measurement.
            verdict = plant.check(out.commands,
                                  None if own_truth else (out.path_s, out.path_error))
            last = verdict is not None or k == n_steps
            plant.step(out.commands, partial(record, out, prow), advance=not last)
            if last:
                break
            if progress is not None and k % 10 == 0:
                progress((k + 1) / n_steps)
        status, reason = (verdict.status, verdict.reason) if verdict is not None else \
            plant.final()
    except BackendDivergedError as exc:
        status, reason = RunStatus.DIVERGED, f"diverged: {exc}"
    except (ControllerError, BlindCameraError) as exc:  # never a silent "nothing seen"
        status, reason = RunStatus.ERROR, str(exc)
    except NoPlanError as exc:  # a replan found none: what was driven so far is kept
        status, reason = RunStatus.NO_PLAN, f"no_plan: {exc}"
    except KeyboardInterrupt as exc:
        what = "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted"
        status, reason = RunStatus.INTERRUPTED, f"{what} at t = {log.last_time():.1f} s"
    finally:
        if perception is not None:
            perception.close()
    return RunResult(status, reason, log, time.perf_counter() - t0, backend, tuple(plans))
