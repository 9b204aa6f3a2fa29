"""The robots' numbers, read from their MJCF files: the one place Python gets them.

Sizes and positions come straight from the XML with the standard library's
parser, so that the scenario loader and the figures can use them without
importing MuJoCo (which must wait until a GL backend is chosen). What MuJoCo
derives (the Pioneer's effective mass and yaw inertia) comes from compiling
the robot's own model, on first use.

The actuator parameters that realise the identified models (eqs. (6)-(8))
are computed here from those numbers and the identified parameters; the
composer writes them into every composed scene, and a test checks that each
robot's own XML holds the values for the paper's parameters.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

_HERE = Path(__file__).resolve().parent
PIONEER_XML = _HERE / "pioneer3dx" / "pioneer3dx.xml"
TRAILER_XML = _HERE / "trailer" / "trailer.xml"
BEBOP_XML = _HERE / "bebop" / "bebop.xml"


def _floats(el: ET.Element, attr: str) -> tuple[float, ...]:
    return tuple(float(v) for v in el.attrib[attr].split())


def _ctrl_range(root: ET.Element, names: tuple[str, ...]) -> tuple[tuple[float, ...], ...]:
    """(lows, highs) of the named actuators' ctrlrange, set on each or by its default class."""
    defaults = {d.get("class"): d.find("general") for d in root.iter("default")}
    ranges = []
    for name in names:
        el = _named(root, "general", name)
        if "ctrlrange" not in el.attrib:
            el = defaults[el.get("class")]
        ranges.append(_floats(el, "ctrlrange"))
    return tuple(r[0] for r in ranges), tuple(r[1] for r in ranges)


def _named(root: ET.Element, tag: str, name: str) -> ET.Element:
    for el in root.iter(tag):
        if el.get("name") == name:
            return el
    raise KeyError(f"no <{tag} name={name!r}> in the model")  # pragma: no cover


@dataclass(frozen=True)
class Footprint:
    """A body's rectangle on the ground, in its own frame (x forward, from the axle midpoint).

    Attributes:
        rear: m, x of the rear edge (negative: behind the axle).
        front: m, x of the front edge.
        half_width: m, half the width, tyres included.
    """

    rear: float
    front: float
    half_width: float

    @property
    def length(self) -> float:
        """m, front to rear."""
        return self.front - self.rear

    @property
    def centre(self) -> float:
        """m, x of the rectangle's centre."""
        return 0.5 * (self.front + self.rear)


@dataclass(frozen=True)
class Pioneer:
    """The Pioneer 3-DX's numbers (``pioneer3dx/pioneer3dx.xml``).

    Attributes:
        wheel_radius: m, tyre radius (the axle's height above the ground).
        track: m, wheel track d.
        footprint: the chassis between its ends, as wide as the tyres' outer faces.
        chassis_rear: m, x of the chassis' rear face (the hitch must lie behind it).
        hull: the collision geoms seen from above (``collision_hull``), about the axle.
        servo_kv: (forward N s/m, turn N m s/rad) gains of the drive's velocity servos.
        top: m, the highest face of the tractor's boxes above the ground.
        ctrl_range: ((u low, w low), (u high, w high)): the drive's input range, the
            actuators' ctrlrange (m/s, rad/s of command).
        caster: m, x of the caster's contact from the axle midpoint (negative: behind),
            the tractor's third support.
    """

    wheel_radius: float
    track: float
    footprint: Footprint
    chassis_rear: float
    hull: tuple[Footprint, ...]
    servo_kv: tuple[float, float]
    top: float
    ctrl_range: tuple[tuple[float, ...], tuple[float, ...]]
    caster: float


@dataclass(frozen=True)
class Trailer:
    """A trailer's numbers (``trailer/trailer.xml``); its frame's origin is the hitch.

    Attributes:
        box_half_length: m, half the box's length (centred on the axle).
        box_half_width: m.
        wheel_radius: m.
        wheel_offset: m, lateral offset of each wheel from the centre line.
        hitch_height: m, height of the hitch (the model's origin) above the ground.
        footprint: the box, as wide as the tyres' outer faces, about the axle.
        hull: the collision geoms seen from above (``collision_hull``), about the axle.
        bar_radius: m, the drawbar's and rear bar's radius (visual only: no contact).
        top: m, the box's top face above the ground.
    """

    box_half_length: float
    box_half_width: float
    wheel_radius: float
    wheel_offset: float
    hitch_height: float
    footprint: Footprint
    hull: tuple[Footprint, ...]
    bar_radius: float
    top: float


@dataclass(frozen=True)
class Bebop:
    """The quadrotor's numbers (``bebop/bebop.xml``).

    Attributes:
        mass: kg.
        izz: kg m^2, yaw inertia.
        footprint: the collision hull seen from above, about the centre of mass.
        hull_half_height: m, half the hull's height.
        ctrl_range: (lows, highs) of the (ux, uy, uz, uyaw) commands, the actuators'
            ctrlrange (normalised).
        camera_pos: (3,) m, the ``down`` camera in the body frame (it looks along the
            body's -z, image right along +x and image up along +y).
        camera_fovy: rad, its vertical field of view.
    """

    mass: float
    izz: float
    footprint: Footprint
    hull_half_height: float
    ctrl_range: tuple[tuple[float, ...], tuple[float, ...]]
    camera_pos: tuple[float, float, float]
    camera_fovy: float


def collision_hull(root: ET.Element, body: str, collision_class: str,
                   axle_x: float) -> tuple[Footprint, ...]:
    """A body's collision geoms seen from above, as rectangles centred on its centre line.

    A box is its own rectangle; a sphere (a tyre) its bounding square. Each is
    mirrored about the centre line (the robots are symmetric) and a rectangle
    inside another is dropped. Only unrotated box and sphere geoms occur.

    Args:
        root: the robot's MJCF.
        body: the root body's name.
        collision_class: the default class of its collision geoms.
        axle_x: m, x of the axle midpoint in the body's frame.

    Returns:
        Rectangles (rear, front, half_width), m, about the axle midpoint.
    """
    rects = set()

    def walk(el: ET.Element, x: float, y: float) -> None:
        for child in el:
            if child.tag == "body":
                bx, by = _floats(child, "pos")[:2] if "pos" in child.attrib else (0.0, 0.0)
                walk(child, x + bx, y + by)
            elif child.tag == "geom" and child.get("class") == collision_class:
                gx, gy = _floats(child, "pos")[:2] if "pos" in child.attrib else (0.0, 0.0)
                size = _floats(child, "size")
                sx, sy = (size[0], size[1]) if child.get("type") == "box" else (size[0], size[0])
                cx, cy = x + gx - axle_x, abs(y + gy)
                rects.add((round(cx - sx, 9), round(cx + sx, 9), round(cy + sy, 9)))

    walk(_named(root, "body", body), 0.0, 0.0)
    keep = [r for r in rects if not any(o != r and o[0] <= r[0] and r[1] <= o[1] and r[2] <= o[2]
                                        for o in rects)]
    return tuple(Footprint(*r) for r in sorted(keep))


@functools.cache
def pioneer() -> Pioneer:
    """The Pioneer's numbers, read from its MJCF."""
    root = ET.parse(PIONEER_XML).getroot()
    r = _floats(_named(root, "geom", "left_tire"), "size")[0]
    left = _floats(_named(root, "body", "left_wheel"), "pos")[1]
    right = _floats(_named(root, "body", "right_wheel"), "pos")[1]
    cx, size = (_floats(_named(root, "geom", "chassis"), a) for a in ("pos", "size"))
    tyre_half = _floats(_named(root, "geom", "left_tire_visual"), "size")[1]
    kv = tuple(-_floats(_named(root, "general", a), "biasprm")[2] for a in ("drive_u", "drive_w"))
    rear = cx[0] - size[0]
    axle_x = _floats(_named(root, "site", "axle"), "pos")[0]
    tractor = _named(root, "body", "tractor")
    top = _floats(tractor, "pos")[2] + max(
        _floats(g, "pos")[2] + _floats(g, "size")[2] for g in tractor.findall("geom")
        if g.get("type") == "box")
    return Pioneer(r, left - right, Footprint(rear, cx[0] + size[0], left + tyre_half),
                   rear, collision_hull(root, "tractor", "p3dx_collision", axle_x), kv, top,
                   _ctrl_range(root, ("drive_u", "drive_w")),
                   _floats(_named(root, "body", "caster"), "pos")[0] - axle_x)


@functools.cache
def trailer() -> Trailer:
    """A trailer's numbers, read from its MJCF."""
    root = ET.parse(TRAILER_XML).getroot()
    box = _floats(_named(root, "geom", "box"), "size")
    r = _floats(_named(root, "geom", "left_tire"), "size")[0]
    y = _floats(_named(root, "body", "left_wheel"), "pos")[1]
    axle = _floats(_named(root, "site", "axle"), "pos")
    tyre_half = _floats(_named(root, "geom", "left_tire_visual"), "size")[1]
    hitch_height = r - axle[2]
    return Trailer(box[0], box[1], r, y, hitch_height, Footprint(-box[0], box[0], y + tyre_half),
                   collision_hull(root, "body", "trailer_collision", axle[0]),
                   _floats(_named(root, "geom", "drawbar"), "size")[0], hitch_height + box[2])


@functools.cache
def bebop() -> Bebop:
    """The quadrotor's numbers, read from its MJCF."""
    root = ET.parse(BEBOP_XML).getroot()
    inertial = next(_named(root, "body", "bebop").iter("inertial"))
    hull = _floats(_named(root, "geom", "hull"), "size")
    cam = _named(root, "camera", "down")
    if any(k in cam.attrib for k in ("quat", "euler", "xyaxes", "zaxis", "axisangle")):
        raise ValueError("the down camera must keep the body's axes (perception assumes it)")
    return Bebop(float(inertial.attrib["mass"]), _floats(inertial, "diaginertia")[2],
                 Footprint(-hull[0], hull[0], hull[1]), hull[2],
                 _ctrl_range(root, ("ux", "uy", "uz", "uyaw")),
                 _floats(cam, "pos"), math.radians(float(cam.attrib["fovy"])))


_QPOS_SIZE = {"free": 7, "ball": 4, "hinge": 1, "slide": 1}


def _qpos_size(path: Path) -> int:
    body = ET.parse(path).getroot().find("worldbody")  # not the defaults' <joint> elements
    return (7 * sum(1 for _ in body.iter("freejoint"))
            + sum(_QPOS_SIZE[j.get("type", "hinge")] for j in body.iter("joint")))


def scene_qpos_size(n_trailers: int) -> int:
    """Qpos size of a composed scene: the Pioneer, N trailers and the quadrotor."""
    return (_qpos_size(PIONEER_XML) + n_trailers * _qpos_size(TRAILER_XML)
            + _qpos_size(BEBOP_XML))


def chain_hull(n_trailers: int) -> tuple[tuple[int, float, float, float], ...]:
    """The chain's collision hull: (element, rear, front, half_width) rectangles, m.

    Each rectangle is about its element's axle midpoint (x forward), element 0
    the tractor and 1..N the trailers. Both backends' contact checks and the
    controller's element tasks use these.

    Args:
        n_trailers: N.

    Returns:
        The parts, tractor first.
    """
    parts = [(0, f.rear, f.front, f.half_width) for f in pioneer().hull]
    for i in range(1, n_trailers + 1):
        parts += [(i, f.rear, f.front, f.half_width) for f in trailer().hull]
    return tuple(parts)


def chain_half_width() -> float:
    """m, half the width of the widest element (tractor or trailer), tyres included."""
    return max(pioneer().footprint.half_width, trailer().footprint.half_width)


@dataclass(frozen=True)
class DriveActuator:
    """One of the Pioneer's two drive actuators (MuJoCo ``general``, filterexact + affine).

    Attributes:
        time_constant: s, dynprm[0]: the filter's time constant.
        gain: gainprm[0].
        kv: the servo's velocity gain, biasprm = (0, 0, -kv).
    """

    time_constant: float
    gain: float
    kv: float


@functools.cache
def _drive_inertia() -> tuple[float, float]:
    """(m_eff kg, I_eff kg m^2): what each servo accelerates, from the compiled model.

    The free joint's translational and yaw entries of the mass matrix at the
    home pose (the chassis, tyres and caster moving as one, about the axle
    midpoint), plus both tyres' spin inertia (tyre and armature) reflected
    through the tendons: 2 J / r^2 forward, 2 J (d / 2r)^2 in yaw.
    """
    import mujoco
    import numpy as np

    m = mujoco.MjModel.from_xml_path(str(PIONEER_XML))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, full)  # MuJoCo 4
    except TypeError:
        mujoco.mj_fullM(m, full, d.qM)  # MuJoCo 3
    dofs = [m.joint(j).dofadr[0] for j in ("left_wheel", "right_wheel")]
    spin = sum(float(full[k, k]) for k in dofs)
    p = pioneer()
    r = p.wheel_radius
    return (float(full[0, 0]) + spin / r ** 2,
            float(full[5, 5]) + spin * (p.track / 2 / r) ** 2)


def pioneer_drive(theta) -> tuple[DriveActuator, DriveActuator]:
    """The (forward, turn) actuators that give the drive eq. (6)'s linear part.

    Each filter takes the identified time constant (theta1/theta4 forward,
    theta2/theta6 in yaw) less the servo's own lag m_eff/kv, so that the
    drive as a whole has the identified time constant; the gain kv/theta4
    (kv/theta6) makes the steady state command/theta4 (command/theta6).

    Args:
        theta: theta_1..theta_6 of eq. (7).

    Returns:
        The forward (``drive_u``) and turn (``drive_w``) actuators.
    """
    t1, t2, _t3, t4, _t5, t6 = theta
    m_eff, i_eff = _drive_inertia()
    kv_u, kv_w = pioneer().servo_kv
    return (DriveActuator(max(t1 / t4 - m_eff / kv_u, 1e-3), kv_u * (1 / t4), kv_u),
            DriveActuator(max(t2 / t6 - i_eff / kv_w, 1e-3), kv_w * (1 / t6), kv_w))


def bebop_actuators(K) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Gains of eq. (8) as forces: (m K1, m K3, m K5, Izz K7) and drag (m K2, m K4, m K6, Izz K8).

    Args:
        K: K1..K8 of Table 1.

    Returns:
        The input gains of ux, uy, uz, uyaw and the drag coefficients of
        drag_x, drag_y, drag_z, drag_yaw.
    """
    b = bebop()
    scale = (b.mass, b.mass, b.mass, b.izz)
    return (tuple(s * K[2 * i] for i, s in enumerate(scale)),
            tuple(s * K[2 * i + 1] for i, s in enumerate(scale)))
