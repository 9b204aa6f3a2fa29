"""metrics.perception_summary against a hand-made perception log whose answers are known.

The log has four rows (t = 1.0 .. 1.3 s) and a map of four slots; every y is
offset by 0.5 m, so that no coordinate is 0. Obstacle A (a cylinder) is first
confirmed at a track exactly ``gate`` from its centre, obstacle B (a box) one
row later; C is only ever near an unconfirmed track. One track, confirmed only
in the last row, is near no obstacle (a false track) but lies exactly at a
decoy's reach; the other decoy collects rejected blobs, one of them exactly at
its reach.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from marv_mujoco import metrics
from marv_mujoco.controllers.params import Obstacle
from marv_mujoco.scenario.perception import Decoy

NAN = np.nan
GATE = 0.25
Y0 = 0.5
A = Obstacle(0.0, Y0, radius=0.2)
B = Obstacle(3.0, Y0, shape="box", size=(0.4, 0.2))
C = Obstacle(10.0, 10.0, radius=0.3)
# Reach: half-diagonal 0.25 + gate = 0.5 m, exactly (hypot(0.3, 0.4) = 0.5 in binary too).
D = Decoy(center=(-3.0, Y0), size=(0.3, 0.4))
# Reach: 0.5 + 0.25 = 0.75 m; the false track at (6, 7) is exactly that far.
E = Decoy(center=(6.0, 7.75), size=(0.6, 0.8))


def scenario(obstacles=(A, B, C), decoys=(D, E)):
    return SimpleNamespace(perception=SimpleNamespace(gate=GATE, max_tracks=4),
                           obstacles=obstacles, decoys=decoys)


def track(x, y, r=0.2):
    return [x, y + Y0, r, 0.01, 3.0]


FREE = [NAN] * 5


def perception_log():
    maps = np.array([
        [track(0.1, 0.0, 0.25), FREE, FREE, FREE],
        [track(0.25, 0.0), track(3.2, 0.0), FREE, FREE],
        [track(0.1, 0.05), track(3.1, 0.1), track(6.0, 7.0 - Y0), FREE],
        [track(0.25, 0.0, 0.23), track(3.1, 0.1, 0.3), track(6.0, 7.0 - Y0), track(10.1, 9.5)],
    ])
    confirmed = np.array([
        [False, False, False, False],
        [True, False, False, False],
        [True, True, False, False],
        [True, True, True, False],
    ])
    rejections = np.full((4, 2, 4), NAN)
    rejections[0] = [[-3.45, Y0, 4, 50], [-3.55, Y0, 3, 9]]  # shape hit; size 0.55 m off
    rejections[1] = [[-3.0, Y0 + 0.1, 2, 80], [0.0, 5.0, 1, 30]]  # body hit; border elsewhere
    rejections[2] = [[-2.9, Y0, 4, 40], [-2.9, Y0 + 0.05, 4, 41]]  # two hits in one frame
    rejections[3, 0] = [-3.5, Y0, 3, 12]  # size, exactly at the reach
    detections = np.full((4, 3, 4), NAN)
    detections[0, 0] = [0.1, Y0, 0.25, 100]
    detections[1, :2] = [[0.2, Y0, 0.2, 90], [3.2, Y0, 0.2, 70]]
    detections[3, 1] = [3.1, Y0 + 0.1, 0.3, 60]
    return {
        "t": np.array([1.0, 1.1, 1.2, 1.3]),
        "poi": np.array([[5.0, 5.0, 0.0], [1.0, Y0, 0.0], [3.0, 2.0 + Y0, 0.0],
                         [4.0, 4.0, 0.0]]),
        "map": maps, "map_confirmed": confirmed, "rejections": rejections,
        "detections": detections,
        "frame_processed": np.array([True, True, False, True]),
        "frame_dropped": np.array([False, False, True, False]),
        "map_overflow": np.array([0, 0, 2, 2]),
    }


def test_the_boundary_cases_are_exact_in_binary():
    assert math.hypot(*D.size) == 0.5 and math.hypot(*E.size) == 1.0
    assert np.hypot(6.0 - 6.0, 7.0 - 7.75) == 0.75


def test_no_perception_gives_no_keys():
    log = perception_log()
    del log["map"]
    assert metrics.perception_summary(log, scenario()) == {}


def test_each_obstacle_is_confirmed_at_the_first_confirmed_track_within_the_gate():
    obstacles = metrics.perception_summary(perception_log(), scenario())["perception"]["obstacles"]
    a, b, c = obstacles
    # A's row-0 track is nearer but unconfirmed; row 1's is exactly the gate away.
    assert a["first_confirmed_s"] == 1.1
    assert a["poi_distance_at_confirmation_m"] == pytest.approx(1.0 - 0.2, abs=1e-15)
    assert b["first_confirmed_s"] == 1.2
    # The PoI (3, 2) is 2 m from the box's centre, 1.9 m from its long side.
    assert b["poi_distance_at_confirmation_m"] == pytest.approx(1.9, abs=1e-15)
    assert c == {"first_confirmed_s": None, "poi_distance_at_confirmation_m": None,
                 "centre_error_m": None, "radius_error_m": None}


def test_the_final_map_gives_centre_and_radius_errors_and_none_for_a_box_radius():
    a, b, _ = metrics.perception_summary(perception_log(), scenario())["perception"]["obstacles"]
    # A's final track lies exactly the gate away: still A's.
    assert a["centre_error_m"] == GATE
    assert a["radius_error_m"] == pytest.approx(0.03, abs=1e-15)
    assert b["centre_error_m"] == pytest.approx(math.hypot(0.1, 0.1), abs=1e-15)
    assert b["radius_error_m"] is None


def test_the_flat_keys_count_confirmed_obstacles_false_tracks_and_the_worst_error():
    s = metrics.perception_summary(perception_log(), scenario())
    assert s["perception_obstacles_confirmed"] == 2
    # A's final track, exactly the gate from A, is not a false one.
    assert s["perception_false_tracks"] == s["perception"]["false_tracks"] == 1
    assert s["perception_max_centre_error_m"] == GATE


def test_frames_detections_rejections_and_overflow_are_counted():
    p = metrics.perception_summary(perception_log(), scenario())["perception"]
    assert p["frames"] == 3
    assert p["frames_dropped"] == 1
    assert p["detections"] == 4  # of 12 slots
    assert p["rejections"] == {"border": 1, "marv_body": 1, "size": 2, "shape": 3}
    assert p["map_overflow"] == {"dropped_detections": 2, "first_s": 1.2, "max_tracks": 4}


def test_a_decoy_counts_rejected_frames_within_its_half_diagonal_plus_the_gate():
    d, e = metrics.perception_summary(perception_log(), scenario())["perception"]["decoys"]
    # 0.45 m off counts (beyond the gate, inside the reach), 0.5 m too; 0.55 m off does not.
    assert d == {"rejected_frames": 4,
                 "rejections": {"border": 0, "marv_body": 1, "size": 1, "shape": 3},
                 "confirmed_as_obstacle": False}
    # The false track lies exactly E's reach away, beyond the gate.
    assert e == {"rejected_frames": 0,
                 "rejections": {"border": 0, "marv_body": 0, "size": 0, "shape": 0},
                 "confirmed_as_obstacle": True}


def test_without_obstacles_every_confirmed_track_is_false_and_no_error_is_reported():
    s = metrics.perception_summary(perception_log(), scenario(obstacles=(), decoys=()))
    assert s["perception_false_tracks"] == 3
    assert s["perception_obstacles_confirmed"] == 0
    assert s["perception_max_centre_error_m"] is None
    assert s["perception"]["obstacles"] == [] and s["perception"]["decoys"] == []


def test_an_empty_log_confirms_nothing():
    log = {k: v[:0] for k, v in perception_log().items()}
    s = metrics.perception_summary(log, scenario())
    assert s["perception_obstacles_confirmed"] == 0
    assert s["perception_false_tracks"] == 0
    assert [d["confirmed_as_obstacle"] for d in s["perception"]["decoys"]] == [False, False]
    assert s["perception"]["frames"] == 0
    at_origin = metrics.perception_summary(log, scenario(obstacles=(Obstacle(0.0, 0.0),)))
    assert at_origin["perception"]["obstacles"][0]["centre_error_m"] is None
