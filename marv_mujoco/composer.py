"""Compose a scenario's MuJoCo scene from the per-robot MJCF files with dm_control.mjcf.

The arena gets the Pioneer (free joint), N trailers attached hitch to hitch
(each by its own yaw and pitch hinges, under the name prefix ``trailer<i>/``),
the quadrotor (free joint), the obstacles as solid
cylinders of their physical radius, and visual-only markers for the path and
each obstacle's influence region. Every length comes from the scenario.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass

import numpy as np

# dm_control reads MUJOCO_GL at import; default to EGL (the renderer's choice).
os.environ.setdefault("MUJOCO_GL", "egl")
from dm_control import mjcf  # noqa: E402

from marv_mujoco import terrain_scene
from marv_mujoco.controllers import avoidance, paths
from marv_mujoco.models import model_dir, robots
from marv_mujoco.scenario import OBSTACLE_RGB, Scenario, ScenarioError
from marv_mujoco.terrain import Surface, obstacle_top

PATCH_THICKNESS = 0.002      # m, friction patches are sheets this thick on the floor
MARKER_LIFT = 0.003          # m, markers float this high: above the patches, no z-fighting
DECOY_THICKNESS = 0.002      # m, decoys are coloured sheets on the floor
# Menagerie's geom groups, set by each robot's default classes: visual 2, collision 3.
COLLISION_GROUP = 3
# Contact priorities: the caster (frictionless, 2) over everything; the floor and
# the patches (1) over wheels and bodies (0), so their friction decides contacts.
GROUND_PRIORITY = 1
HITCH_ROLL_RANGE = 0.35      # rad, a trailer's roll about its hitch, as its pitch's range


@dataclass(frozen=True)
class SceneNames:
    """Full names, in the compiled model, of what backends and tests look up.

    Attributes:
        tractor_joint: free joint of the Pioneer.
        uav_joint: free joint of the quadrotor.
        hitch_yaw_joints: (N,) hinges whose angle is gamma_i (axis -z).
        axle_sites: (N+1,) axle midpoints, tractor first.
        axle_velocimeters: (N+1,) velocimeter sensors at those sites.
        axle_gyros: (N+1,) gyro sensors at those sites.
        poi_site: rear of the last trailer.
        drive_actuators: (u, w) actuators of the Pioneer.
        uav_actuators: (ux, uy, uz, uyaw) actuators of the quadrotor.
        obstacle_geoms: (M,) solid obstacle cylinders.
        tractor_body: the Pioneer's body (the root of the MARV's kinematic tree).
        drive_wheel_joints: (left, right) hinges of the Pioneer's drive wheels.
        trailer_wheel_joints: (N,) (left, right) hinges of each trailer's wheels.
        uav_body: the quadrotor's body (where wind acts).
        patch_geoms: (P,) friction patches.
        kerb_geoms: (K,) kerbs (``[[terrain.kerbs]]``).
        trailer_bodies: (N,) the trailers' bodies (where a payload sits).
    """

    tractor_joint: str
    uav_joint: str
    hitch_yaw_joints: tuple[str, ...]
    axle_sites: tuple[str, ...]
    axle_velocimeters: tuple[str, ...]
    axle_gyros: tuple[str, ...]
    poi_site: str
    drive_actuators: tuple[str, str]
    uav_actuators: tuple[str, str, str, str]
    obstacle_geoms: tuple[str, ...]
    tractor_body: str
    drive_wheel_joints: tuple[str, str] = ()
    trailer_wheel_joints: tuple[tuple[str, str], ...] = ()
    uav_body: str = ""
    patch_geoms: tuple[str, ...] = ()
    kerb_geoms: tuple[str, ...] = ()
    trailer_bodies: tuple[str, ...] = ()

    @property
    def ground_geoms(self) -> tuple[str, ...]:
        """Everything a wheel stands on: the floor (plane or heightfield), patches, kerbs."""
        return ("floor", *self.patch_geoms, *self.kerb_geoms)


def _check_lengths(sc: Scenario) -> None:
    g = sc.controller.geometry
    half = robots.trailer().box_half_length
    for i, (lp, li) in enumerate(zip(g.hitch_offsets, g.trailer_lengths, strict=True)):
        rear = -robots.pioneer().chassis_rear if i == 0 else half
        if lp <= rear + 0.01:
            raise ScenarioError(
                f"{sc.source}: marv.hitch_offsets[{i}] = {lp}: the hitch must lie behind the "
                f"{'tractor' if i == 0 else f'trailer {i}'} body, > {rear + 0.01:.4f} m")
        if li <= half + 0.01:
            raise ScenarioError(
                f"{sc.source}: marv.trailer_lengths[{i}] = {li}: trailer {i + 1} is shorter than "
                f"its body and wheels; needs > {half + 0.01:.4f} m")
    if g.poi_offset > half + 0.1:
        raise ScenarioError(f"{sc.source}: marv.poi_offset = {g.poi_offset}: the PoI must lie "
                            f"on the last trailer, <= {half + 0.1:.4f} m")


def _configure_pioneer(p: mjcf.RootElement, sc: Scenario) -> None:
    c = sc.controller
    # The hitch sits at the trailers' hitch height, L_00 behind the axle.
    p.find("site", "hitch").pos = [-c.geometry.hitch_offsets[0], 0.0,
                                   robots.trailer().hitch_height - robots.pioneer().wheel_radius]
    for name, act in zip(("drive_u", "drive_w"), robots.pioneer_drive(c.pioneer.theta),
                         strict=True):
        a = p.find("actuator", name)
        a.dynprm = [act.time_constant]
        a.gainprm = [act.gain]
        a.biasprm = [0.0, 0.0, -act.kv]


def _configure_trailer(t: mjcf.RootElement, length: float, rear: float, is_last: bool,
                       load=None) -> None:
    """Move the trailer's parts for hitch-to-axle `length` and axle-to-rear `rear`.

    Args:
        t: the trailer's MJCF root.
        length: m, hitch to axle.
        rear: m, axle to the next hitch (or to the PoI, last trailer).
        is_last: the chain's last trailer (no rear hitch).
        load: its ``scenario.TrailerLoad``, or None (no payload).
    """
    dims = robots.trailer()
    ax = -length
    wz = dims.wheel_radius - dims.hitch_height
    half = dims.box_half_length
    t.find("site", "axle").pos = [ax, 0.0, wz]
    t.find("site", "hitch").pos = [ax - rear, 0.0, 0.0]
    t.find("site", "poi").pos = [ax - rear, 0.0, -dims.hitch_height]
    t.find("geom", "drawbar").fromto = [0.0, 0.0, 0.0, ax + half, 0.0, 0.0]
    t.find("geom", "rear_bar").fromto = [ax - half, 0.0, 0.0, ax - rear, 0.0, 0.0]
    for g in ("box", "box_visual"):
        t.find("geom", g).pos = [ax, 0.0, 0.0]
    for side, y in (("left_wheel", dims.wheel_offset), ("right_wheel", -dims.wheel_offset)):
        t.find("body", side).pos = [ax, y, wz]
    t.find("body", "body").inertial.pos = [ax, 0.0, 0.0]
    if load is not None and load.payload_mass > 0.0:
        _add_payload(t.find("body", "body"), load, (ax + load.payload_com[0], 0.0,
                                                    wz + load.payload_com[1]))
    if is_last:
        t.find("geom", "rear_bar").remove()
        t.find("site", "hitch").remove()
    else:
        t.find("site", "poi").remove()


def _add_hitch_roll(t: mjcf.RootElement) -> None:
    """A roll hinge after the hitch's yaw and pitch (terrain only): a ball hitch's third axis.

    On a plane the chain needs no roll between its elements; on rough ground or
    a kerb a trailer without it would stand on one wheel.
    """
    body = t.find("body", "body")
    pitch = t.find("joint", "hitch_pitch")
    at = body.all_children().index(pitch) + 1
    body.insert("joint", at, name="hitch_roll", type="hinge", axis=[1, 0, 0],
                range=[-HITCH_ROLL_RANGE, HITCH_ROLL_RANGE], damping=0.01)


def _add_payload(body, load, pos) -> None:
    """A solid crate of the load's mass at `pos` (body frame): inertial joined, and drawn."""
    inertial = body.inertial
    mass, com, full = terrain_scene.payload_inertial(
        float(inertial.mass), inertial.pos, inertial.diaginertia, load.payload_mass, pos)
    inertial.mass, inertial.pos, inertial.fullinertia = mass, com, full
    inertial.diaginertia = None
    body.add("geom", name="payload", type="box", size=list(terrain_scene.PAYLOAD_HALF),
             pos=list(pos), contype=0, conaffinity=0, group=2, density=0,
             rgba=list(terrain_scene.PAYLOAD_RGBA))


def _configure_bebop(b: mjcf.RootElement, sc: Scenario, world_ref) -> None:
    gains, drags = robots.bebop_actuators(sc.controller.bebop.K)
    for name, gain in zip(("ux", "uy", "uz", "uyaw"), gains, strict=True):
        b.find("actuator", name).gainprm = [gain]
    for name, damp in zip(("drag_x", "drag_y", "drag_z", "drag_yaw"), drags, strict=True):
        b.find("actuator", name).biasprm = [0.0, 0.0, -damp]
    # The drag and vertical actuators act along world axes: point their
    # refsite at the arena's fixed site, not at one that would fly with the body.
    for a in b.find_all("actuator"):
        if a.refsite is not None:
            a.refsite = world_ref
    b.find("site", "world_ref").remove()


def _add_markers(arena: mjcf.RootElement, sc: Scenario, surface: Surface | None) -> None:
    """Path dashes, obstacles and influence discs; on terrain, lying on the ground."""
    wb = arena.worldbody
    pts = paths.path_polyline(sc.path_geometry, samples=181)
    for k, (a, b) in enumerate(zip(pts[:-1], pts[1:], strict=True)):
        if k % 2 == 0:  # dashed; flat boxes cost a software renderer far less than capsules
            mid, seg = 0.5 * (a + b), b - a
            yaw = float(np.arctan2(seg[1], seg[0]))
            pose = dict(pos=[mid[0], mid[1], MARKER_LIFT + 0.002], euler=[0, 0, yaw]) \
                if surface is None else _on_ground(surface, mid, yaw, MARKER_LIFT + 0.002)
            wb.add("geom", name=f"path_{k}", type="box",
                   size=[0.5 * float(np.hypot(*seg)), 0.008, 0.002], **pose,
                   contype=0, conaffinity=0, group=1, rgba=[0.2, 0.35, 0.9, 0.8])
    r_inf = avoidance.influence_radius(sc.controller.potential)
    for i, o in enumerate(sc.obstacles):
        _add_obstacle(wb, i, o, surface, r_inf)


def _add_obstacle(wb, i: int, o, surface: Surface | None, r_inf: float) -> None:
    """One obstacle, a cylinder or a box, and its influence marker."""
    if o.is_box:
        hx, hy = 0.5 * o.size[0], 0.5 * o.size[1]
        c, s = np.cos(o.yaw), np.sin(o.yaw)
        u, v = np.meshgrid(np.linspace(-hx, hx, 5), np.linspace(-hy, hy, 5))
        rim = (o.x + c * u - s * v, o.y + s * u + c * v)
    else:
        ring = np.linspace(0.0, 2 * np.pi, 13)
        rim = (o.x + o.radius * np.cos(ring), o.y + o.radius * np.sin(ring))
    if surface is None:
        low, top = 0.0, o.height
    else:
        # Standing on the ground at its centre, reaching below it under its footprint.
        top = obstacle_top(surface, o.x, o.y, o.height)
        low = min(float(np.min(surface.height(*rim))) - 0.01, top - o.height)
    turn = dict(euler=[0, 0, o.yaw]) if o.is_box else {}
    body = wb.add("body", name=f"obstacle{i}", pos=[o.x, o.y, 0.5 * (low + top)], **turn)
    kind, size = ("box", [hx, hy, 0.5 * (top - low)]) if o.is_box \
        else ("cylinder", [o.radius, 0.5 * (top - low)])
    body.add("geom", name=f"obstacle{i}", type=kind, size=size,
             rgba=[*OBSTACLE_RGB, 1], friction=[0.8, 0.005, 0.0001])
    # A thin marker held clear of the floor: a face on z = 0 z-fights with it. A box's
    # is the box grown by the influence radius (the level set's corners are rounder).
    yaw = o.yaw if o.is_box else 0.0
    pose = dict(pos=[o.x, o.y, MARKER_LIFT + 0.0005], **turn) if surface is None \
        else _on_ground(surface, (o.x, o.y), yaw, MARKER_LIFT + 0.0005)
    if o.is_box:
        wb.add("geom", name=f"influence{i}", type="box", **pose,
               size=[hx + r_inf, hy + r_inf, 0.0005], contype=0, conaffinity=0, group=1,
               rgba=[0.9, 0.3, 0.2, 0.18])
    else:
        wb.add("geom", name=f"influence{i}", type="cylinder", **pose,
               size=[r_inf, 0.0005], contype=0, conaffinity=0, group=1,
               rgba=[0.9, 0.3, 0.2, 0.18])


def _on_ground(surface: Surface, xy, yaw: float, lift: float) -> dict:
    """The pos and quat of a flat marker lying on the terrain at `xy`, `lift` m above it."""
    pos, quat = terrain_scene.ground_pose(surface, float(xy[0]), float(xy[1]), yaw, lift)
    return dict(pos=pos, quat=quat)


def _add_decoys(arena: mjcf.RootElement, sc: Scenario, surface: Surface | None) -> None:
    """[[decoys]]: flat patches that only a camera sees (no contact, not markers)."""
    for i, p in enumerate(sc.decoys):
        pose = dict(pos=[p.center[0], p.center[1], DECOY_THICKNESS / 2], euler=[0, 0, p.yaw]) \
            if surface is None else _on_ground(surface, p.center, p.yaw, DECOY_THICKNESS / 2)
        arena.worldbody.add(
            "geom", name=f"decoy{i}", type="box",
            size=[p.size[0] / 2, p.size[1] / 2, DECOY_THICKNESS / 2], **pose,
            contype=0, conaffinity=0, group=0, rgba=[*p.rgb, 1.0])


def _add_ground(arena: mjcf.RootElement, sc: Scenario,
                surface: Surface | None) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Floor friction from [ground], the terrain, its kerbs and the [[friction_patches]].

    Returns:
        The friction patches' and the kerbs' geom names.
    """
    floor = arena.find("geom", "floor")
    floor.friction = [sc.ground.friction, *floor.friction[1:]]
    kerbs: tuple[str, ...] = ()
    if surface is not None:
        if surface.grid is not None:
            terrain_scene.add_ground(arena, surface)
        kerbs = terrain_scene.add_kerbs(arena, surface, floor.friction, GROUND_PRIORITY)
    names = []
    for i, p in enumerate(sc.friction_patches):
        name = f"friction_patch{i}"
        sheet = dict(condim=3, friction=[p.friction, *floor.friction[1:]],
                     priority=GROUND_PRIORITY, rgba=[0.35, 0.65, 0.85, 0.6])
        if surface is not None and surface.grid is not None:
            terrain_scene.add_patch(arena, name, terrain_scene.patch_grid(
                surface.grid, p.center, p.size, PATCH_THICKNESS), PATCH_THICKNESS, **sheet)
            names.append(name)
            continue
        # Top face PATCH_THICKNESS above the floor: wheels on the patch touch
        # only the patch (world geoms do not collide with each other).
        arena.worldbody.add(
            "geom", name=name, type="box",
            size=[p.size[0] / 2, p.size[1] / 2, PATCH_THICKNESS / 2],
            pos=[p.center[0], p.center[1], PATCH_THICKNESS / 2], **sheet)
        names.append(name)
    return tuple(names), kerbs


def _attach_pioneer(arena: mjcf.RootElement, sc: Scenario):
    """Attach the configured Pioneer on its own free joint.

    Returns:
        The Pioneer's MJCF root and its free joint (named ``tractor_root``).
    """
    pio = mjcf.from_path(str(model_dir() / "pioneer3dx" / "pioneer3dx.xml"))
    _configure_pioneer(pio, sc)
    pio.find("joint", "p3dx_root").remove()
    # The free joint moves to the attachment frame: put the body on the frame,
    # so that the joint's qpos is the body's pose (no hidden offset).
    pio.find("body", "tractor").pos = [0.0, 0.0, 0.0]
    pio.keyframe.remove()
    frame = arena.worldbody.attach(pio)
    return pio, frame.add("freejoint", name="tractor_root")


def _attach_trailers(pio: mjcf.RootElement, sc: Scenario):
    """Attach the N trailers hitch to hitch behind the Pioneer.

    Returns:
        The trailers' MJCF roots and their hitch yaw joints, first trailer first.
    """
    geom = sc.controller.geometry
    parent = pio
    n = geom.n_trailers
    trailers, yaw_joints = [], []
    for i in range(n):
        t = mjcf.from_path(str(model_dir() / "trailer" / "trailer.xml"))
        t.model = f"trailer{i + 1}"
        last = i == n - 1
        rear = geom.poi_offset if last else geom.hitch_offsets[i + 1]
        _configure_trailer(t, geom.trailer_lengths[i], rear, last,
                           sc.trailers[i] if sc.trailers else None)
        t.keyframe.remove()  # a per-robot key has the wrong size in the composed scene
        t.find("body", "body").pos = [0.0, 0.0, 0.0]  # its origin (the hitch) on the site
        parent.find("site", "hitch").attach(t)
        if not sc.terrain.flat:
            _add_hitch_roll(t)
        yaw_joints.append(t.find("joint", "hitch_yaw"))
        trailers.append(t)
        parent = t
    return trailers, yaw_joints


def _attach_bebop(arena: mjcf.RootElement, sc: Scenario):
    """Add the world reference site and attach the quadrotor on its own free joint.

    Returns:
        The quadrotor's MJCF root and its free joint (named ``uav_root``).
    """
    world_ref = arena.worldbody.add("site", name="world_ref", pos=[0, 0, 0], size=[0.001],
                                    group=5)
    beb = mjcf.from_path(str(model_dir() / "bebop" / "bebop.xml"))
    _configure_bebop(beb, sc, world_ref)
    beb.find("joint", "bebop_root").remove()
    beb.find("body", "bebop").pos = [0.0, 0.0, 0.0]
    beb.keyframe.remove()
    bf = arena.worldbody.attach(beb)
    return beb, bf.add("freejoint", name="uav_root")


def _fit_camera(arena: mjcf.RootElement, sc: Scenario, surface: Surface | None) -> None:
    """Place the overview camera over the path's first 20 m and the obstacles."""
    path = sc.path_geometry
    path_pts = np.array([(p.x, p.y) for p in (
        path.at(float(s)) for s in np.linspace(0.0, min(path.length, 20.0), 50))])
    allp = np.vstack([path_pts, *([[o.x, o.y]] for o in sc.obstacles)])
    c = 0.5 * (allp.min(0) + allp.max(0))
    span = float(np.max(allp.max(0) - allp.min(0))) + 1.5
    cam = arena.find("camera", "overview")
    # Fit the span in the 45 deg vertical field of view, with 5 % margin.
    height = 1.05 * (span / 2) / math.tan(math.radians(22.5))
    if surface is not None:  # above the highest ground under the path
        height += float(np.max(surface.height(path_pts[:, 0], path_pts[:, 1])))
    cam.pos = [c[0], c[1], height]


def _scene_names(sc: Scenario, joints: tuple, pio: mjcf.RootElement, trailers: list,
                 yaw_joints: list, beb: mjcf.RootElement, patches: tuple[str, ...]) -> SceneNames:
    """Full names of the composed scene's key elements.

    Args:
        sc: the scenario.
        joints: the (tractor, quadrotor) free joints.
        pio: the Pioneer's MJCF root.
        trailers: the trailers' MJCF roots, first trailer first.
        yaw_joints: their hitch yaw joints.
        beb: the quadrotor's MJCF root.
        patches: names of the friction patch geoms.
    """
    tractor_joint, uav_joint = joints
    elems = [pio, *trailers]
    return SceneNames(
        tractor_joint=tractor_joint.full_identifier,
        uav_joint=uav_joint.full_identifier,
        hitch_yaw_joints=tuple(j.full_identifier for j in yaw_joints),
        axle_sites=tuple(e.find("site", "axle").full_identifier for e in elems),
        axle_velocimeters=tuple(e.find("sensor", "axle_vel").full_identifier for e in elems),
        axle_gyros=tuple(e.find("sensor", "axle_gyro").full_identifier for e in elems),
        poi_site=trailers[-1].find("site", "poi").full_identifier,
        drive_actuators=tuple(pio.find("actuator", a).full_identifier
                              for a in ("drive_u", "drive_w")),
        uav_actuators=tuple(beb.find("actuator", a).full_identifier
                            for a in ("ux", "uy", "uz", "uyaw")),
        obstacle_geoms=tuple(f"obstacle{i}" for i in range(len(sc.obstacles))),
        tractor_body=pio.find("body", "tractor").full_identifier,
        drive_wheel_joints=tuple(pio.find("joint", j).full_identifier
                                 for j in ("left_wheel", "right_wheel")),
        trailer_wheel_joints=tuple(tuple(t.find("joint", j).full_identifier
                                         for j in ("left_wheel", "right_wheel"))
                                   for t in trailers),
        uav_body=beb.find("body", "bebop").full_identifier,
        patch_geoms=patches,
        trailer_bodies=tuple(t.find("body", "body").full_identifier for t in trailers),
    )


def compose(sc: Scenario) -> tuple[mjcf.RootElement, SceneNames]:
    """Build the scenario's scene.

    Args:
        sc: a resolved scenario.

    Returns:
        The composed MJCF root and the names of its key elements.

    Raises:
        ScenarioError: lengths that cannot be built.
    """
    _check_lengths(sc)
    arena = mjcf.from_path(str(model_dir() / "arena.xml"))
    arena.model = "marv"
    # The order of additions below fixes the compiled model's element order.
    pio, tractor_joint = _attach_pioneer(arena, sc)
    trailers, yaw_joints = _attach_trailers(pio, sc)
    beb, uav_joint = _attach_bebop(arena, sc)
    surface = None if sc.terrain.flat else Surface(sc.terrain)
    _add_markers(arena, sc, surface)
    patches, kerbs = _add_ground(arena, sc, surface)
    _add_decoys(arena, sc, surface)
    _fit_camera(arena, sc, surface)
    arena.option.timestep = sc.run.mujoco_timestep
    names = _scene_names(sc, (tractor_joint, uav_joint), pio, trailers, yaw_joints, beb, patches)
    return arena, dataclasses.replace(names, kerb_geoms=kerbs)


def to_xml(root: mjcf.RootElement) -> tuple[str, dict]:
    """MJCF text and its assets, ready for mujoco.MjModel.from_xml_string."""
    return root.to_xml_string(), root.get_assets()
