"""A segment of a manoeuvre is drawn from its own kind's keys: none missing, no other kind's."""

import tomllib

import pytest

from marv_mujoco import scenario as scn
from marv_mujoco.scenario import ScenarioError

LINE = {"kind": "line", "direction": "forward", "start": [0.0, 0.0], "end": [3.0, 0.0]}
ARC = {"kind": "arc", "direction": "forward", "center": [0.0, 2.0], "radius": 2.0,
       "start_angle_deg": -90.0, "sweep_deg": 90.0}
POLY = {"kind": "polyline", "direction": "forward", "waypoints": [[0.0, 0.0], [3.0, 0.0]]}


def parse(seg):
    doc = {"run": {"name": "k", "backend": "kinematic", "duration": 5.0},
           "control": {"path_speed": 0.15}, "path": {"kind": "segments", "segments": [seg]}}
    return scn.parse(doc, "test")


def without(seg, key):
    return {k: v for k, v in seg.items() if k != key}


@pytest.mark.parametrize("seg, key, says", [
    (without(LINE, "end"), "end", "missing: a line segment takes start, end"),
    (without(LINE, "start"), "start", "missing"),
    (without(ARC, "radius"), "radius", "missing: an arc"),
    (without(ARC, "sweep_deg"), "sweep", "missing"),
    (without(POLY, "waypoints"), "waypoints", "missing"),
    ({**LINE, "radius": 2.0}, "radius", "not a key of this segment: a line segment takes"),
    ({**LINE, "waypoints": [[0.0, 0.0], [1.0, 1.0]]}, "waypoints", "not a key"),
    ({**ARC, "end": [5.0, 5.0]}, "end", "not a key"),
    ({**POLY, "sweep_deg": 45.0}, "sweep", "not a key"),
])
def test_a_segment_missing_its_geometry_or_setting_another_kinds_is_refused(seg, key, says):
    with pytest.raises(ScenarioError) as err:
        parse(seg)
    msg = str(err.value)
    assert f"path.segments[0].{key} = " in msg and says in msg, msg
    assert "\n" not in msg


def test_complete_segments_and_a_resolved_scenario_load():
    for seg in (LINE, ARC, POLY):
        sc = parse(seg)
        again = scn.parse(tomllib.loads(scn.dumps(sc)), "resolved")  # every field of every segment written
        assert again.path == sc.path


def test_a_switch_distance_no_leg_before_a_cusp_can_be_driven_within_is_refused():
    back = {"kind": "line", "direction": "backward", "start": [3.0, 0.0], "end": [0.0, 0.0]}
    doc = {"run": {"name": "k", "backend": "kinematic", "duration": 5.0},
           "control": {"path_speed": 0.15}, "cusp": {"switch_distance": 3.0},
           "path": {"kind": "segments", "segments": [LINE, back]}}
    # At 3 m the 3 m first leg would be left at t = 0, never driven.
    with pytest.raises(ScenarioError, match=r"cusp\.switch_distance = 3\.0: must be shorter "
                                            r"than every leg that ends at a cusp \(leg 0"):
        scn.parse(doc, "test")
    doc["cusp"]["switch_distance"] = 2.9
    scn.parse(doc, "test")
    # The last leg ends at the path's end, not at a cusp: one leg takes any distance.
    doc["path"]["segments"] = [LINE]
    doc["cusp"]["switch_distance"] = 50.0
    scn.parse(doc, "test")
