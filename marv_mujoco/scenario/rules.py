"""Per-field rules of the scenario tables: their dataclasses, signs, ranges and choices."""

from __future__ import annotations

from marv_mujoco.actuation import ActuatorLimits
from marv_mujoco.controllers import maneuver
from marv_mujoco.controllers.params import (
    LQ_CURVATURES,
    Ablation,
    AvoidanceDesign,
    BebopModel,
    CuspDesign,
    FormationGains,
    FormationShape,
    ForwardLaw,
    GainAdjustment,
    LqDesign,
    MarvGeometry,
    Obstacle,
    PioneerCompensatorGains,
    PioneerModel,
    PotentialParams,
    UavGains,
)
from marv_mujoco.disturbances import FrictionPatch, GroundSpec, WindSpec
from marv_mujoco.goal_element import ELEMENTS as GOAL_ELEMENTS
from marv_mujoco.sensing import PRESETS, SensingSpec
from marv_mujoco.status import RunStatus
from marv_mujoco.terrain import TerrainSpec

from .perception import SOURCES, Decoy, PerceptionSpec
from .planner_table import PlannerSpec
from .tables import (
    BACKENDS,
    PLANNED,
    ControllerSpec,
    InitialSpec,
    PathSpec,
    RunSpec,
    TrailerLoad,
)

_RESERVED_NAMES = frozenset({"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)),
                             *(f"LPT{i}" for i in range(1, 10))})
_RESERVED_CHARS = frozenset('<>:"/\\|?*')
# Ranges of integer fields other than +-MAX_MAGNITUDE: the seed is what numpy's
# generators accept; the LQ schedule's size is odd and bounded (params.LQ_CURVATURES).
_INT_RANGES = {"run.seed": range(2 ** 63), "terrain.noise_seed": range(2 ** 63),
               "lq.curvatures": LQ_CURVATURES}


# table name -> (dataclass, attribute of ControllerParams or None)
_TABLES: dict[str, tuple[type, str | None]] = {
    "run": (RunSpec, None),
    "path": (PathSpec, None),
    "initial": (InitialSpec, None),
    "marv": (MarvGeometry, "geometry"),
    "pioneer": (PioneerModel, "pioneer"),
    "bebop": (BebopModel, "bebop"),
    "formation": (FormationGains, "formation"),
    "shape": (FormationShape, "shape"),
    "pioneer_gains": (PioneerCompensatorGains, "pioneer_gains"),
    "gain_adjustment": (GainAdjustment, "gain_adjustment"),
    "potential": (PotentialParams, "potential"),
    "avoidance": (AvoidanceDesign, "avoidance"),
    "uav": (UavGains, "uav"),
    "ablation": (Ablation, "ablation"),
    "forward": (ForwardLaw, "forward"),
    "cusp": (CuspDesign, "cusp"),
    "lq": (LqDesign, "lq"),
    "controller": (ControllerSpec, None),
    "control": (None, None),
    "obstacles": (Obstacle, None),
    "sensing": (SensingSpec, None),
    "limits": (ActuatorLimits, None),
    "wind": (WindSpec, None),
    "ground": (GroundSpec, None),
    "friction_patches": (FrictionPatch, None),
    "perception": (PerceptionSpec, None),
    "decoys": (Decoy, None),
    "terrain": (TerrainSpec, None),
    "trailers": (TrailerLoad, None),
    "planner": (PlannerSpec, None),
}
# Tables of the run set-up beside the controller's (resolved into Scenario fields).
_SETUP_TABLES = ("sensing", "limits", "wind", "ground", "perception")
_ARRAYS = ("obstacles", "friction_patches", "decoys")
# Built by scenario.terrain_table, not field by field: nested arrays, files, defaults
# that depend on the path.
_TERRAIN_TABLES = ("terrain", "trailers")
# A table of a planned path only (``scenario.planned``): written back only with one.
_PLANNED_TABLE = "planner"
# Tuple fields whose ``_deg`` key gives only the entry at this index in degrees
# ([initial] pose_deg = [x, y, heading_deg]).
_DEG_ENTRIES = {("initial", "pose"): 2}
_CONTROL_KEYS = {"path_speed": float, "sample_time": float}

# Fields that must be > 0, by table. Everything else only has to be finite.
_POSITIVE = {
    "run": {"duration", "dt", "mujoco_timestep", "jackknife_limit", "divergence_path_error",
            "stall_time", "goal_tolerance", "goal_heading_tolerance", "tip_angle"},
    "path": {"radius", "half_width"},
    "marv": {"hitch_offsets", "trailer_lengths", "poi_offset"},
    "pioneer": set(),
    "bebop": {"K"},
    "formation": {"K1f", "K2f"},
    "shape": {"rho"},
    "pioneer_gains": {"ku", "kw"},
    "gain_adjustment": {"w0_threshold", "psi_rate_threshold", "last_psi_rate_threshold"},
    "potential": {"n", "a_obs", "b_obs", "K_obs", "U_d"},
    "avoidance": {"onset_ratio", "max_speed_ratio", "steady_gamma_limit", "release_ratio",
                  "element_clearance", "hitch_hold", "hitch_band"},
    "uav": {"Kd", "yaw_gain"},
    "forward": {"lookahead", "gain"},
    "cusp": {"acceleration", "switch_distance"},
    "lq": {"q_lateral", "q_heading", "q_gamma", "r_curvature", "curvatures"},
    "segments": {"radius"},
    "control": {"sample_time"},
    "obstacles": {"radius", "height"},
    "limits": {"tractor_wheel_speed", "tractor_track", "tractor_rotation_speed", "uav_command"},
    "wind": {"gust_time_constant"},
    "ground": {"friction"},
    "friction_patches": {"size", "friction"},
    "perception": {"rate_hz", "resolution", "hue_tolerance", "min_radius", "max_radius",
                   "roundness", "obstacle_height", "confirm_after", "gate", "smoothing",
                   "max_tracks", "max_detections"},
    "decoys": {"size"},
    "planner": {"resolution", "heading_bins", "budget", "turn_fraction", "replan_path_error",
                "replan_gamma_error"},
    "terrain": {"size", "resolution", "noise_wavelength", "rut_spacing", "rut_width"},
    "terrain.kerbs": {"size", "height"},
}
_NON_NEGATIVE = {"run": {"stall_fraction", "wheel_off_time", "uav_clearance"},
                 "gain_adjustment": {"lambda_K1f", "lambda_ku", "lambda_kw"},
                 "avoidance": {"min_tangential_speed"},
                 "sensing": {"position_std", "heading_std", "velocity_std", "rate_std",
                             "delay_steps", "drop_rate", "command_drop_rate",
                             "obstacle_position_std"},
                 "limits": {"tractor_acceleration", "tractor_rotation_acceleration"},
                 "wind": {"gust_std"},
                 "perception": {"min_saturation", "min_value", "border", "self_mask_margin",
                                "confirm_ratio",
                                "forget_after", "pixel_noise", "drop_rate"},
                 "decoys": {"rgb"},
                 "terrain": {"slope", "noise_amplitude", "rut_depth"},
                 "trailers": {"payload_mass"},
                 "planner": {"clearance", "gamma_margin", "goal_gamma", "settle_length",
                             "margin", "cusp_cost", "reverse_cost", "max_replans",
                             "max_expansions"}}
_WHY_BELOW_ONE = {"drop_rate": "a probability per control period",
                  "command_drop_rate": "a probability per control period",
                  "U_d": "the potential of eq. (20) never exceeds 1, so U > U_d could never "
                         "hold and its level set has no radius",
                  "stall_fraction": "of the distance V_e covers; 1 or more stalls every run"}
_BELOW_ONE = {"sensing": {"drop_rate", "command_drop_rate"}, "run": {"stall_fraction"},
              "potential": {"U_d"}}
# Entries of the tuple fields whose length the annotation does not fix.
_LENGTHS = {("formation", "K1f"): 6, ("formation", "K2f"): 6}
_CHOICES = {("path", "kind"): ("circle", "line", "figure-eight", "polyline", "segments",
                              PLANNED),
            ("segments", "kind"): ("line", "arc", "polyline"),
            ("segments", "direction"): (maneuver.FORWARD, maneuver.BACKWARD),
            ("run", "backend"): BACKENDS,
            ("run", "goal_element"): GOAL_ELEMENTS,
            ("avoidance", "elements"): ("poi", "all"),
            ("run", "stop_on"): (RunStatus.COLLISION.value, RunStatus.STALLED.value),
            ("sensing", "preset"): tuple(PRESETS),
            ("perception", "obstacles"): SOURCES,
            ("terrain.kerbs", "shape"): ("box", "ramp"),
            ("obstacles", "shape"): ("cylinder", "box")}


