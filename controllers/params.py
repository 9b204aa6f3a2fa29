"""Every controller and vehicle-model parameter, once, as frozen dataclasses.

Defaults are the values of the paper's Section 4 (see ``docs/paper-errata.md``
and ``docs/controller.md``).
Each field gives its unit and the equation it belongs to. Scenarios override
them from TOML (``marv_mujoco.scenario``); nothing here is mutable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

DEG = math.pi / 180.0


@dataclass(frozen=True)
class MarvGeometry:
    """Off-axle MARV chain lengths, eqs. (1)-(2).

    Attributes:
        hitch_offsets: L_{i-1,0}, m: axle midpoint of element i-1 to the hitch of
            element i, one per trailer (paper: L_00 = 0.30, L_10 = 0.28).
        trailer_lengths: L_i, m: hitch to the axle midpoint of trailer i
            (paper: L_1 = L_2 = 0.455).
        poi_offset: b, m: axle midpoint of the last trailer to the PoI behind it,
            eq. (1) (paper: 0.20).
    """

    hitch_offsets: tuple[float, ...] = (0.30, 0.28)
    trailer_lengths: tuple[float, ...] = (0.455, 0.455)
    poi_offset: float = 0.20

    @property
    def n_trailers(self) -> int:
        """Number of passive trailers N."""
        return len(self.trailer_lengths)


@dataclass(frozen=True)
class PioneerModel:
    """Identified Pioneer 3-DX dynamics, eq. (6), values of eq. (7).

    Attributes:
        theta: theta_1..theta_6 (theta_1: s, theta_2: s, theta_3: s*m/rad^2,
            theta_4: 1, theta_5: s/m, theta_6: 1), so that
            theta_1 du/dt = theta_3 w^2 - theta_4 u + u_ref and
            theta_2 dw/dt = -theta_5 u w - theta_6 w + w_ref.
    """

    theta: tuple[float, float, float, float, float, float] = (
        0.23882, 0.23938, 0.0038418, 0.9435, -0.007849, 0.92249)


@dataclass(frozen=True)
class BebopModel:
    """Identified Bebop 2 dynamics, eq. (8), values of Table 1.

    Attributes:
        K: K1..K8. K_u = diag(K1, K3, K5, K7) (1/s for x, y, z; 1/s for yaw),
            K_v = diag(K2, K4, K6, K8) (1/s).
    """

    K: tuple[float, float, float, float, float, float, float, float] = (
        0.8417, 0.1823, 0.8354, 0.1710, 3.966, 4.001, 9.8524, 4.7295)

    @property
    def Ku(self) -> tuple[float, float, float, float]:
        """Input gains diag(K1, K3, K5, K7), eq. (8)."""
        return (self.K[0], self.K[2], self.K[4], self.K[6])

    @property
    def Kv(self) -> tuple[float, float, float, float]:
        """Drag gains diag(K2, K4, K6, K8), eq. (8)."""
        return (self.K[1], self.K[3], self.K[5], self.K[7])


@dataclass(frozen=True)
class FormationGains:
    """Formation law gains, eq. (9).

    Attributes:
        K1f: saturation diag, (m/s, m/s, m/s, m/s, rad/s, rad/s) for
            (x_f, y_f, z_f, rho_f, alpha_f, beta_f).
        K2f: gain diag inside tanh, (1/m, 1/m, 1/m, 1/m, 1/rad, 1/rad).
    """

    K1f: tuple[float, ...] = (1.0, 1.0, 1.0, 2.0, 2.0, 2.0)
    K2f: tuple[float, ...] = (1.0, 1.0, 1.0, 2.0, 2.0, 2.0)


@dataclass(frozen=True)
class FormationShape:
    """Desired formation shape (rho_fd, alpha_fd, beta_fd); the paper gives none.

    alpha_fd is measured from the MARV's direction of travel along the path
    (not from the world x axis), so the UAV keeps the same place relative to the
    moving vehicle, ahead of the PoI, looking at the ground it is about to cross.

    Attributes:
        rho: rho_fd, m: PoI-to-UAV distance.
        alpha_offset: rad: alpha_fd minus the direction of travel.
        beta: beta_fd, rad: elevation above the ground plane; must stay away
            from +-90 deg, where alpha is undefined.
    """

    rho: float = 1.5
    alpha_offset: float = 0.0
    beta: float = 60.0 * DEG


@dataclass(frozen=True)
class PioneerCompensatorGains:
    """Pioneer dynamic compensation gains, eqs. (27)-(28).

    Attributes:
        ku: k_u, 1/s.
        kw: k_w, 1/s.
    """

    ku: float = 4.0
    kw: float = 4.0


@dataclass(frozen=True)
class GainAdjustment:
    """Gain adjustment, eqs. (31)-(33), with |w| (erratum 4 of docs/paper-errata.md).

    Attributes:
        lambda_K1f: s/rad, eq. (31).
        lambda_ku: s/rad, eq. (32).
        lambda_kw: s/rad, eq. (33).
        w0_threshold: rad/s on |w_0ref| (25 deg/s).
        psi_rate_threshold: rad/s on |psi_0 rate| and |psi_1 rate| (25 deg/s).
        last_psi_rate_threshold: rad/s on |psi_N rate| (15 deg/s).
    """

    lambda_K1f: float = 0.45
    lambda_ku: float = 0.06
    lambda_kw: float = 0.03
    w0_threshold: float = 25.0 * DEG
    psi_rate_threshold: float = 25.0 * DEG
    last_psi_rate_threshold: float = 15.0 * DEG


@dataclass(frozen=True)
class PotentialParams:
    """Obstacle potential and avoidance law, eqs. (20)-(23).

    Attributes:
        n: even exponent of eq. (20).
        a_obs: m, length scale along x, eq. (20).
        b_obs: m, length scale along y, eq. (20).
        K_obs: 1/s, gain of eq. (23).
        U_d: desired potential (dimensionless), eq. (23); U > U_d is the
            influence region.
    """

    n: int = 2
    a_obs: float = 0.3
    b_obs: float = 0.3
    K_obs: float = 1.5
    U_d: float = 0.01


@dataclass(frozen=True)
class AvoidanceDesign:
    """The project's resolution of the NSB traps (the paper is silent).

    See ``controllers/avoidance.py`` for the derivation.

    Attributes:
        onset_ratio: the blend starts at U = U_d / onset_ratio and is complete
            at U = U_d (dimensionless, > 1); removes the activation jump.
        min_tangential_speed: m/s along the level set while avoiding; removes
            the NSB local minimum. None means |V_e|.
        max_speed_ratio: cap on |PoI velocity reference| as a multiple of
            |V_e| (dimensionless), so the tanh saturation (docs/paper-errata.md,
            "saturation scale") cannot ask a reversing chain for five times the
            path speed.
        steady_gamma_limit: rad. The last trailer's yaw-rate reference is
            softly capped at kappa_max max(|u_N|, |V_e|), where kappa_max is the
            curvature whose steady turn has max |gamma_i| = this limit
            (``chain.curvature_for_gamma_limit``): a reversing chain asked to turn
            tighter than that overshoots towards jackknife.
        release_ratio: the committed side is kept until U < U_d / release_ratio
            (hysteresis).
        elements: which points avoid the obstacles: "poi", the paper's law on
            the PoI alone, or "all", which adds a task over every element's
            footprint (``controllers/chain_avoidance.py``) above it.
        element_clearance: m, the gap between an element's collision hull and an
            obstacle's surface at which that task holds (its level set U = U_d).
        hitch_hold: rad, with "all": the chain task also holds every |gamma_i|
            at or below this, so that its pushes do not fold the chain (below
            the run's 95 deg jackknife limit).
        hitch_band: rad, the hitch terms fade in over this margin below hitch_hold.
    """

    onset_ratio: float = 10.0
    min_tangential_speed: float | None = None
    max_speed_ratio: float = 1.5
    steady_gamma_limit: float = 35.0 * DEG
    release_ratio: float = 20.0
    elements: str = "poi"
    element_clearance: float = 0.15
    hitch_hold: float = 80.0 * DEG
    hitch_band: float = 10.0 * DEG


@dataclass(frozen=True)
class UavGains:
    """UAV kinematic controller and dynamic compensator, eq. (34).

    Attributes:
        Kd: diag K_d of eq. (34), 1/s for (x, y, z, yaw).
        yaw_gain: 1/s, proportional yaw gain towards the MARV heading (the paper
            gives none).
    """

    Kd: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 0.6)
    yaw_gain: float = 1.0


@dataclass(frozen=True)
class ForwardLaw:
    """Forward driving (``controllers/forward.py``; the paper drives only in reverse).

    Attributes:
        lookahead: d, m: the controlled point lies d ahead of the tractor's axle
            midpoint. The axle's lateral error then decays at the rate u_0 / d
            (1/s), and a smaller d asks for sharper turns (w_0 = v_n / d).
        gain: k, 1/s: the point's error to its reference decays as exp(-k t).
    """

    lookahead: float = 0.15
    gain: float = 0.8


@dataclass(frozen=True)
class CuspDesign:
    """Speed through a cusp of a manoeuvre (``controllers/maneuver.py``).

    Attributes:
        acceleration: a, m/s^2: the path speed ramps at most this fast, down to
            a cusp (|v| <= sqrt(v_c^2 + 2 a d), d the distance left) and up from
            it (|v| <= v_c + a t); v_c = a T_s / 2 is the creep speed at the cusp,
            so the speed changes by at most a T_s per period through it. While
            it ramps, the tractor's u_0ref is held to the same step.
        switch_distance: m: a leg ends when its reference element is this close
            to the leg's end (or past it).
    """

    acceleration: float = 0.05
    switch_distance: float = 0.01


# The LQ schedule's sizes: odd, so that the line (kappa = 0) is a grid point, and at
# most 1001: each costs a Newton and a Riccati solve at setup (about 5 ms), so the
# largest takes seconds, and linear interpolation is far finer than any path needs.
LQ_CURVATURES = range(3, 1002, 2)


@dataclass(frozen=True)
class LqDesign:
    """The LQ baseline's weights (``controllers/lq.py``), on deviations from the steady turn.

    Attributes:
        q_lateral: 1/m^2, weight of the PoI's lateral path error.
        q_heading: 1/rad^2, weight of the last trailer's heading error.
        q_gamma: 1/rad^2, weight of every hitch angle's deviation.
        r_curvature: m^2, weight of the deviation of the tractor's curvature
            w_0 / |u_0| (the LQ is posed per metre of path, so its gains do not
            depend on the speed).
        curvatures: how many curvatures the gains are scheduled on, evenly
            over [-kappa_max, kappa_max]: one of ``LQ_CURVATURES``.
    """

    q_lateral: float = 4.0
    q_heading: float = 1.0
    q_gamma: float = 1.0
    r_curvature: float = 1.0
    curvatures: int = 21


@dataclass(frozen=True)
class Ablation:
    """Switches for each mechanism, so the paper's claims can be tested.

    Attributes:
        gain_adjustment: eqs. (31)-(33).
        avoidance: eqs. (20)-(25).
        dynamic_compensation: eqs. (26)-(30) and (34); off means the kinematic
            references go straight to the robots.
    """

    gain_adjustment: bool = True
    avoidance: bool = True
    dynamic_compensation: bool = True


@dataclass(frozen=True)
class Obstacle:
    """A static ground obstacle: an upright cylinder (the paper's) or a box.

    Attributes:
        x: m, world, the centre.
        y: m, world.
        radius: m, a cylinder's physical radius (the potential's shape is
            PotentialParams); unused by a box.
        height: m, the obstacle's height (what the UAV must clear).
        shape: "cylinder" or "box".
        size: m, a box's (length, width): its sides along its own x and y axes;
            unused by a cylinder.
        yaw: rad, a box's heading: its x axis from the world's x, counter-clockwise.
        known: on a prior map: the controller is given it even when it avoids
            only what it perceives (``perception.obstacles = "perceived"``).
    """

    x: float
    y: float
    radius: float = 0.15
    height: float = 0.35
    shape: str = "cylinder"
    size: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    known: bool = False

    @property
    def is_box(self) -> bool:
        """Whether the footprint is a rectangle (else a disc)."""
        return self.shape == "box"


@dataclass(frozen=True)
class ControllerParams:
    """Everything the controller stack needs besides the path and obstacles.

    Attributes:
        path_speed: V_e, m/s, eq. (10); negative for backward motion.
        sample_time: T_s, s (the paper's 100 ms).
    """

    path_speed: float = -0.15
    sample_time: float = 0.1
    geometry: MarvGeometry = field(default_factory=MarvGeometry)
    pioneer: PioneerModel = field(default_factory=PioneerModel)
    bebop: BebopModel = field(default_factory=BebopModel)
    formation: FormationGains = field(default_factory=FormationGains)
    shape: FormationShape = field(default_factory=FormationShape)
    pioneer_gains: PioneerCompensatorGains = field(default_factory=PioneerCompensatorGains)
    gain_adjustment: GainAdjustment = field(default_factory=GainAdjustment)
    potential: PotentialParams = field(default_factory=PotentialParams)
    avoidance: AvoidanceDesign = field(default_factory=AvoidanceDesign)
    uav: UavGains = field(default_factory=UavGains)
    ablation: Ablation = field(default_factory=Ablation)
    forward: ForwardLaw = field(default_factory=ForwardLaw)
    cusp: CuspDesign = field(default_factory=CuspDesign)
    lq: LqDesign = field(default_factory=LqDesign)
