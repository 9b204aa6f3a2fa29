"""Scenarios: TOML files resolved into typed, validated parameters.

A scenario file has these tables (all optional but [path]); every key maps to
one field of a dataclass in ``controllers.params`` (the one home of the
paper's values) or to the run set-up below. Angles may be given in degrees by
suffixing the key with ``_deg``. Faults and disturbances have their own
tables, all off when absent: ``[sensing]`` (``marv_mujoco.sensing``),
``[limits]`` (``marv_mujoco.actuation``), ``[wind]``, ``[ground]`` and
``[[friction_patches]]`` (``marv_mujoco.disturbances``, MuJoCo backend only);
the ground's shape ``[terrain]`` with ``[[terrain.kerbs]]`` (``marv_mujoco.terrain``)
and the trailers' loads ``[[trailers]]`` (``terrain_table``).

The package's parts: ``tables`` (the dataclasses of a resolved scenario and
its limits), ``perception`` and ``planner_table`` (the [perception] and
[[decoys]] tables, the [planner] table), ``rules`` (per-field signs, ranges
and choices), ``coerce`` (one field at a time, and the one-line error),
``checks``, ``planned`` (a planned path's) and ``parse`` (the cross-field
checks, and the document resolved), ``start`` (initial conditions) and ``io``
(files, keys set by name, writing back).
"""

from marv_mujoco.controllers.params import Obstacle

from .io import (
    ARRAY_KEY,
    MAX_FILE_BYTES,
    anchor_files,
    coerce_value,
    dumps,
    key_choices,
    key_type,
    load,
    read_scenario,
    read_toml,
    scenario_path,
    set_key,
    to_dict,
    with_run,
    with_seed,
    with_settings,
)
from .parse import check_backend_support, parse
from .perception import MAX_RESOLUTION, OBSTACLE_RGB, SOURCES, Decoy, PerceptionSpec
from .start import initial_conditions
from .tables import (
    BACKENDS,
    BUILTIN,
    MAX_LOG_BYTES,
    MAX_MAGNITUDE,
    MAX_NAME_BYTES,
    MAX_PHYSICS_STEPS,
    MAX_STEPS,
    MIN_POSITIVE,
    ControllerSpec,
    InitialSpec,
    PathSpec,
    RunSpec,
    Scenario,
    ScenarioError,
    SegmentSpec,
    TrailerLoad,
)

__all__ = [
    "ARRAY_KEY", "BACKENDS", "BUILTIN", "MAX_FILE_BYTES", "MAX_LOG_BYTES", "MAX_MAGNITUDE",
    "MAX_NAME_BYTES", "MAX_PHYSICS_STEPS", "MAX_RESOLUTION", "MAX_STEPS", "MIN_POSITIVE",
    "OBSTACLE_RGB", "SOURCES", "ControllerSpec", "Decoy", "InitialSpec", "Obstacle", "PathSpec",
    "PerceptionSpec", "RunSpec", "Scenario", "ScenarioError", "SegmentSpec",
    "TrailerLoad",
    "anchor_files", "check_backend_support", "coerce_value", "dumps", "initial_conditions",
    "key_choices", "key_type", "load", "parse", "read_scenario", "read_toml", "scenario_path",
    "set_key", "to_dict",
    "with_run", "with_seed", "with_settings",
]
