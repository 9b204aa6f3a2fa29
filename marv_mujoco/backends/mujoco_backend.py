"""Contact-rich MuJoCo physics behind the same interface as the kinematic backend.

The scene is composed from the scenario (``marv_mujoco.composer``). Commands
go to native actuators (the identified drive and the eq. (8) quadrotor; see
the model files) and the physics runs ``mj_step(..., nstep=k)`` between
control instants: no Python runs inside a control period. Everything the
controller sees is measured from MjData: poses from site frames, gamma from
the hitch joints, speeds and rates from velocimeter and gyro sensors and
the quadrotor's free-joint velocity. Nothing is ever written into qpos or
qvel after the start.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from marv_mujoco import atomic
from marv_mujoco.composer import COLLISION_GROUP, SceneNames, compose, to_xml
from marv_mujoco.controllers import chain
from marv_mujoco.controllers.state import Commands, MarvState, SystemState, UavState
from marv_mujoco.disturbances import GustProcess
from marv_mujoco.models import robots
from marv_mujoco.terrain import Surface

from . import mujoco_terrain
from .base import BackendDivergedError, Contact, Pose3D

SETTLE_TIME = 0.2     # s of physics with zero commands before t = 0, to seat the contacts
# Physics steps per native call: a long control period returns to Python this often,
# so that Ctrl-C and SIGTERM are served (a chunked mj_step gives the same state).
MAX_NSTEP = 10_000


def _yaw_from_xmat(xmat: np.ndarray) -> float:
    return math.atan2(xmat[3], xmat[0])


def _quat_yaw(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


class MujocoBackend:
    """The scenario's scene in MuJoCo.

    Args:
        sc: the scenario (lengths, models, obstacles, timestep).
        tractor_pose: (x0, y0, psi0) initial tractor axle pose, m, rad.
        gamma: (N,) initial hitch angles, rad.
        uav_pos: (3,) initial UAV position, m.
        uav_yaw: initial UAV yaw, rad.
    """

    name = "mujoco"

    def __init__(self, sc, tractor_pose, gamma, uav_pos, uav_yaw: float):
        root, names = compose(sc)
        xml, assets = to_xml(root)
        self.root, self.xml, self.assets = root, xml, assets
        self._scenario = sc  # composes the MJCF tree again after unpickling
        self.model = mujoco.MjModel.from_xml_string(xml, assets)
        self.data = mujoco.MjData(self.model)
        self.names: SceneNames = names
        m = self.model
        self._tractor_q = m.joint(names.tractor_joint).qposadr[0]
        self._uav_q = m.joint(names.uav_joint).qposadr[0]
        self._uav_v = m.joint(names.uav_joint).dofadr[0]
        self._hitch_q = np.array([m.joint(j).qposadr[0] for j in names.hitch_yaw_joints])
        self._axle_sites = np.array([m.site(s).id for s in names.axle_sites])
        self._vel_adr = np.array([m.sensor(s).adr[0] for s in names.axle_velocimeters])
        self._gyro_adr = np.array([m.sensor(s).adr[0] for s in names.axle_gyros])
        self._drive = [m.actuator(a).id for a in names.drive_actuators]
        self._uav_act = [m.actuator(a).id for a in names.uav_actuators]
        self._obs_geoms = [m.geom(g).id for g in names.obstacle_geoms]
        self._obs_index = {g: i for i, g in enumerate(self._obs_geoms)}
        self._marv_geoms = self._collision_geoms(names.tractor_body)
        self._uav_geoms = self._collision_geoms(names.uav_body)
        self._floor = m.geom("floor").id
        self._wheel_v = np.array([m.joint(j).dofadr[0] for j in names.drive_wheel_joints])
        self._uav_body = m.body(names.uav_body).id
        # Wind force per m/s of air speed: the identified drag m K2, m K4 of eq. (8).
        K = sc.controller.bebop.K
        self._wind_gain = m.body_mass[self._uav_body] * np.array([K[1], K[3]])
        self._wind = GustProcess(sc.wind, sc.controller.sample_time, sc.run.seed) \
            if sc.wind.active else None
        self._steps = round(sc.controller.sample_time / m.opt.timestep)
        self._dt = m.opt.timestep
        self._terrain_addresses(names)
        self._set_initial(tractor_pose, gamma, uav_pos, uav_yaw)

    def _terrain_addresses(self, names: SceneNames) -> None:
        """Ids the 3-D pose and the start on terrain read (None surface: the flat floor)."""
        m = self.model
        self._surface = None if self._scenario.terrain.flat else Surface(self._scenario.terrain)
        self._bodies = np.array([m.body(b).id for b in (names.tractor_body,
                                                        *names.trailer_bodies)])
        self._hinges_q = tuple(tuple(int(m.joint(j.replace("hitch_yaw", f"hitch_{h}")).qposadr[0])
                                     for h in ("yaw", "pitch", "roll"))
                               for j in names.hitch_yaw_joints) if self._surface else ()
        self._trailer_wheel_bodies = np.array([[m.jnt_bodyid[m.joint(j).id] for j in pair]
                                               for pair in names.trailer_wheel_joints])
        pio, trl = robots.pioneer(), robots.trailer()
        self._radii = np.array([pio.wheel_radius] + [trl.wheel_radius] * len(names.trailer_bodies))
        pairs = (names.drive_wheel_joints, *names.trailer_wheel_joints)
        self._wheel_geoms = np.empty((len(pairs), 2), object)
        for i, pair in enumerate(pairs):
            for k, j in enumerate(pair):
                body = m.jnt_bodyid[m.joint(j).id]
                self._wheel_geoms[i, k] = np.nonzero((m.geom_bodyid == body)
                                                     & (m.geom_group == COLLISION_GROUP))[0]
        self._ground_geoms = np.array([m.geom(g).id for g in names.ground_geoms])
        self._caster_x = float(m.body(names.tractor_body.rsplit("/", 1)[0] + "/caster").pos[0])

    def _collision_geoms(self, root_body: str) -> np.ndarray:
        """Ids of the collision geoms (group 3) of the kinematic tree rooted at a body."""
        m = self.model
        root = m.body_rootid[m.body(root_body).id]
        mine = m.body_rootid[m.geom_bodyid] == root
        collides = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
        return np.nonzero(mine & collides & (m.geom_group == COLLISION_GROUP))[0]

    def _set_initial(self, tractor_pose, gamma, uav_pos, uav_yaw) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        a = self._tractor_q
        if self._surface is None:
            d.qpos[a:a + 3] = [tractor_pose[0], tractor_pose[1], robots.pioneer().wheel_radius]
            d.qpos[a + 3:a + 7] = _quat_yaw(float(tractor_pose[2]))
            d.qpos[self._hitch_q] = np.asarray(gamma, float)
        else:
            self._place_on_terrain(tractor_pose, gamma)
        b = self._uav_q
        d.qpos[b:b + 3] = uav_pos
        d.qpos[b + 3:b + 7] = _quat_yaw(float(uav_yaw))
        self._warnings = d.warning.number.copy()
        mujoco.mj_step(m, d, round(SETTLE_TIME / self._dt))
        self._check("settling, before t = 0")
        d.time = 0.0
        mujoco.mj_forward(m, d)
        self.initial_qpos = d.qpos.copy()
        self._warnings = d.warning.number.copy()

    @property
    def pose_on_terrain(self) -> bool:
        """Whether the scene has a terrain the chain stands on (``standing_qpos``)."""
        return self._surface is not None

    def standing_qpos(self, qpos: np.ndarray, tractor_pose, gamma) -> np.ndarray:
        """`qpos` with the chain stood on the terrain at a ground-plane pose (as the start is).

        The scene pose of a kinematic run's instant (``scene_pose.qpos_track``):
        the tractor's free joint and every hitch hinge solved on the surface;
        the rest of `qpos` (wheels, UAV) is kept. The backend's own state is
        not touched.

        Args:
            qpos: (nq,) the pose to start from.
            tractor_pose: (x, y, psi_0) of the tractor's axle midpoint, m, rad, ground plane.
            gamma: (N,) hitch angles, rad.

        Returns:
            (nq,) a new array; `qpos` itself where the scene has no terrain.
        """
        if self._surface is None:
            return qpos
        d = mujoco.MjData(self.model)
        d.qpos[:] = qpos
        self._place_on_terrain(tractor_pose, gamma, d)
        return d.qpos.copy()

    def _place_on_terrain(self, tractor_pose, gamma, d=None) -> None:
        """Stand the chain on the surface (``mujoco_terrain``): no gap, no penetration."""
        m, d = self.model, self.data if d is None else d
        a = self._tractor_q
        psi = chain.headings(float(tractor_pose[2]), np.asarray(gamma, float))
        pos, quat = mujoco_terrain.place_tractor(
            self._surface, float(tractor_pose[0]), float(tractor_pose[1]), float(psi[0]),
            0.5 * robots.pioneer().track, self._caster_x, float(self._radii[0]))
        d.qpos[a:a + 3], d.qpos[a + 3:a + 7] = pos, quat
        d.qpos[self._hitch_q] = np.asarray(gamma, float)
        mujoco_terrain.place_trailers(m, d, self._surface, psi, self._hinges_q,
                                      self._bodies[1:], self._trailer_wheel_bodies,
                                      float(self._radii[1]))

    def _check(self, when: str) -> None:
        d = self.data
        counts = d.warning.number
        new = np.nonzero(counts > self._warnings)[0]
        if new.size:
            raise BackendDivergedError(
                f"MuJoCo warning {mujoco.mjtWarning(int(new[0])).name} during {when}")
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise BackendDivergedError(f"non-finite state during {when}")

    def advance(self, commands: Commands, duration: float) -> None:
        """Hold the commands and step the physics natively for `duration` s."""
        m, d = self.model, self.data
        d.ctrl[self._drive] = commands.tractor
        d.ctrl[self._uav_act] = commands.uav
        if self._wind is not None:
            # Held over the period like the commands (gusts vary over seconds).
            d.xfrc_applied[self._uav_body, :2] = self._wind_gain * self._wind.current()
            self._wind.step()
        n = max(1, round(duration / self._dt))
        t0 = d.time
        while n > 0:
            k = min(n, MAX_NSTEP)
            mujoco.mj_step(m, d, k)
            n -= k
        # Sensors and frames are computed at the start of a step; refresh them
        # so that what the controller sees belongs to the current time.
        mujoco.mj_forward(m, d)
        # MuJoCo resets MjData after a bad-acceleration warning, so name the
        # period by its start rather than by d.time.
        self._check(f"the control period t = {t0:.2f} .. {t0 + duration:.2f} s")

    def observe(self) -> SystemState:
        """State measured from MjData."""
        d = self.data
        # The tractor's heading from its frame, the rest from the hitch joints, so
        # that psi stays continuous along the chain.
        psi0 = _yaw_from_xmat(d.site_xmat[self._axle_sites[0]])
        if self._surface is None:
            psi = chain.headings(psi0, d.qpos[self._hitch_q])
            p0 = d.site_xpos[self._axle_sites[0]]
        else:
            # On a tilted body the hinges' angles are not ground-plane angles: each
            # element's heading is its x axis projected on the ground plane, and its
            # position the axle's ground point.
            psi = mujoco_terrain.ground_headings(d, self._bodies, psi0)
            p0 = mujoco_terrain.ground_points(d, self._axle_sites[:1], self._bodies[:1],
                                              self._radii[:1])[0]
        sd = d.sensordata
        marv = MarvState(float(p0[0]), float(p0[1]), psi, float(sd[self._vel_adr[0]]),
                         float(sd[self._gyro_adr[0] + 2]), sd[self._gyro_adr + 2].copy())
        b, v = self._uav_q, self._uav_v
        q = d.qpos[b + 3:b + 7]
        yaw = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        uav = UavState(d.qpos[b:b + 3].copy(), d.qvel[v:v + 3].copy(), yaw, float(d.qvel[v + 5]))
        return SystemState(float(d.time), marv, uav)

    def pose3d(self) -> Pose3D:
        """Axle ground-point heights, roll and pitch of each body, and wheel contacts now."""
        d = self.data
        z = mujoco_terrain.ground_points(d, self._axle_sites, self._bodies, self._radii)[:, 2]
        angles = np.array([mujoco_terrain.euler_zyx(d.xmat[b]) for b in self._bodies])
        contact = mujoco_terrain.wheel_contacts(self.model, d, self._wheel_geoms,
                                                self._ground_geoms)
        return Pose3D(z, angles[:, 2].copy(), angles[:, 1].copy(), contact)

    def __getstate__(self) -> dict:
        """Everything but the MJCF tree, which does not unpickle (dm_control's recursion).

        ``model`` and ``data`` pickle whole (MuJoCo's own support), so an
        unpickled backend continues bit for bit; the tree, needed only by
        ``save_model``, is composed again from the scenario.
        """
        state = dict(self.__dict__)
        state["root"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.root = compose(self._scenario)[0]

    def save_model(self, path) -> None:
        """Write the composed scene (self-contained MJCF), so the run can be replayed.

        It carries a keyframe "initial": the settled pose at t = 0.
        """
        key = self.root.keyframe.add("key", name="initial", qpos=self.initial_qpos.tolist())
        try:
            atomic.write_text(path, self.root.to_xml_string())
        finally:
            key.remove()

    def _min_distance(self, geoms: np.ndarray, obs_geom: int) -> float:
        """Exact minimum signed distance from any of `geoms` to an obstacle geom, m.

        Bounding spheres prune the search without changing the result: a geom
        whose sphere-to-sphere gap exceeds the smallest centre distance cannot
        be the closest (every geom here contains its own centre). Each call's
        search radius is the pair's centre distance plus both bounding radii, an
        upper bound of their distance, so the true distance is returned however
        far apart they are (mj_geomDistance returns its search radius beyond it).
        """
        m, d = self.model, self.data
        centre = np.linalg.norm(d.geom_xpos[geoms] - d.geom_xpos[obs_geom], axis=1)
        reach = m.geom_rbound[geoms] + m.geom_rbound[obs_geom]
        keep = centre - reach <= centre.min()
        return min(mujoco.mj_geomDistance(m, d, int(g), obs_geom, float(far) + 1e-3, None)
                   for g, far in zip(geoms[keep], (centre + reach)[keep], strict=True))

    def obstacle_contacts(self) -> tuple[Contact, ...]:
        """MuJoCo's contacts between an obstacle and any geom but the floor's."""
        m, d = self.model, self.data
        out = []
        for a, b in zip(d.contact.geom1[: d.ncon].tolist(), d.contact.geom2[: d.ncon].tolist(),
                        strict=True):
            for g, other in ((a, b), (b, a)):
                if g in self._obs_index and other != self._floor:
                    c = Contact(self._obs_index[g], m.geom(other).name,
                                "uav" if other in self._uav_geoms else "marv")
                    if c not in out:
                        out.append(c)
        return tuple(out)

    def wheel_slip(self) -> np.ndarray:
        """(2,) longitudinal slip of the left and right drive wheels, m/s.

        Rim speed r * dq/dt minus the ground speed of the wheel's contact point
        u -+ w d / 2 (0 when the wheel rolls).
        """
        d = self.data
        u = float(d.sensordata[self._vel_adr[0]])
        w = float(d.sensordata[self._gyro_adr[0] + 2])
        dims = robots.pioneer()
        rim = dims.wheel_radius * d.qvel[self._wheel_v]
        return rim - np.array([u - 0.5 * dims.track * w, u + 0.5 * dims.track * w])

    def extra_log(self) -> dict[str, np.ndarray]:
        """Axle side slip, wheel slip, body-obstacle distances, contacts (and wind)."""
        d = self.data
        slip = d.sensordata[self._vel_adr + 1].copy()
        marv = np.array([self._min_distance(self._marv_geoms, o) for o in self._obs_geoms])
        uav = np.array([self._min_distance(self._uav_geoms, o) for o in self._obs_geoms])
        contact = np.zeros(len(self._obs_geoms), bool)
        for c in self.obstacle_contacts():
            contact[c.obstacle] = True
        out = {"qpos": d.qpos.copy(), "axle_lateral_slip": slip,
               "wheel_slip": self.wheel_slip(),
               "marv_obstacle_distance": marv.reshape(-1),
               "uav_obstacle_distance": uav.reshape(-1), "obstacle_contact": contact}
        if self._wind is not None:
            out["wind_velocity"] = self._wind.current()
        return out
