"""Every summary metric against a hand-made log whose answers are known."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from marv_mujoco import clearance, metrics
from marv_mujoco import scenario as scn
from marv_mujoco.controllers import chain, footprints
from marv_mujoco.metrics import path_progress, run_summary, scalars
from marv_mujoco.models import robots
from marv_mujoco.status import RunStatus

SC = scn.with_settings(scn.load("paper-circle"), {"run.backend": "kinematic"}, "test")
L = 2 * math.pi * 2.0  # the circle's length, m
T = 10.0 + np.array([0.0, 0.1, 0.2, 0.3, 0.4])  # a log need not start at t = 0
Y = np.array([2.0, 1.5, 1.0, 1.2, 3.0])  # the chain lies along y = Y, heading +x
R_OBS, X_OBS, Y_OBS = 0.1, -1.0, 0.25


def chain_rows():
    """Tractor axle at (0, Y); trailers and PoI behind it on the same line (psi = 0)."""
    g = SC.controller.geometry
    x1 = -g.hitch_offsets[0] - g.trailer_lengths[0]
    x2 = x1 - g.hitch_offsets[1] - g.trailer_lengths[1]
    tractor = np.column_stack([np.zeros(5), Y, np.zeros(5)])
    trailers = np.stack([np.column_stack([np.full(5, x), Y, np.zeros(5)]) for x in (x1, x2)], 1)
    poi = np.column_stack([np.full(5, x2 - g.poi_offset), Y, np.zeros(5)])
    return tractor, trailers, poi


def synthetic_log(extra=True):
    tractor, trailers, poi = chain_rows()
    q_tilde = np.zeros((5, 6))
    q_tilde[:, 3] = [0.1, -0.1, 0.1, -0.1, 0.1]
    q_tilde[:, 4] = 0.2
    q_tilde[:, 5] = [0, 0, 0, 0, 0.5]
    log = {
        "t": T, "tractor_pose": tractor, "trailer_poses": trailers, "poi": poi,
        "gamma": np.array([[0.1, -0.2], [0.3, 0.1], [-0.5, 0.2], [0.2, 0.4], [0.0, 0.0]]),
        "obstacles": np.array([[X_OBS, Y_OBS, R_OBS]]),
        # V_e < 0: s decreases, through the wrap at 0 == L.
        "path_s": np.array([0.1, L - 0.1, L - 0.4, L - 0.6, L - 1.0]),
        # Lowest inside the avoidance episode, so "after it" is told apart from "during it".
        "path_error": np.array([0.0, 0.05, 4.0, 0.7, 0.2]),
        "q_tilde": q_tilde,
        "avoidance_active": np.array([False, True, True, False, False]),
        "gain_adjust_active": np.array([True, False, False, False, True]),
        "tractor_command": np.array([[0.1, -0.3], [-0.2, 0.5], [0.05, 0.1], [0, 0], [0, -0.7]]),
        "tractor_saturated": np.array([True, False, False, False, False]),
        "uav_saturated": np.zeros(5, bool),
        "measurement_fresh": np.array([True, True, False, True, True]),
        "tractor_delivered": np.array([True, False, True, True, True]),
        "uav_delivered": np.ones(5, bool),
    }
    if extra:  # what the MuJoCo backend adds
        log.update({
            "marv_obstacle_distance": np.array([[0.5], [0.4], [0.0], [-0.01], [0.3]]),
            "uav_obstacle_distance": np.array([[0.9], [0.8], [-0.02], [0.6], [1.0]]),
            "obstacle_contact": np.array([[False], [True], [True], [False], [True]]),
            "axle_lateral_slip": np.array([[0.0, 1e-3, -2e-3]] * 4 + [[3e-3, 0.0, 0.0]]),
        })
    return log


def summary(log):
    result = SimpleNamespace(status=RunStatus.COMPLETED, reason="ran", wall_time=2.0,
                             log=SimpleNamespace(arrays=lambda: log))
    return run_summary(result, SC)


@pytest.fixture  # per test, so mutation testing sees which tests read which metric
def s():
    return summary(synthetic_log())


def test_hitch_angles(s):
    assert s["max_abs_gamma_deg"] == pytest.approx([math.degrees(0.5), math.degrees(0.4)])
    assert s["jackknife"] is False
    log = synthetic_log()
    log["gamma"][2, 1] = math.radians(96.0)
    assert summary(log)["jackknife"] is True


def test_clearances(s):
    x_poi = chain_rows()[2][0, 0]
    centre = math.hypot(x_poi - X_OBS, 1.0 - Y_OBS)  # closest at Y = 1.0
    assert s["min_poi_obstacle_center_distance_m"] == pytest.approx([centre])
    assert s["min_poi_obstacle_distance_m"] == pytest.approx(centre - R_OBS)
    # The obstacle lies under the chain's span: its centre line passes at Y = 1.0.
    assert s["min_chain_obstacle_distance_m"] == pytest.approx(1.0 - Y_OBS - R_OBS)
    # The hull's nearest corner: trailer 1's tyre rectangle at Y = 1.0.
    g, tyres = SC.controller.geometry, robots.trailer().hull[1]
    corner = (-g.hitch_offsets[0] - g.trailer_lengths[0] + tyres.rear, 1.0 - tyres.half_width)
    assert s["min_hull_obstacle_distance_m"] == pytest.approx(
        math.hypot(corner[0] - X_OBS, corner[1] - Y_OBS) - R_OBS, abs=1e-12)


def test_progress_laps_and_path_error(s):
    assert s["path_progress_m"] == pytest.approx(1.1)  # 0.2 + 0.3 + 0.2 + 0.4, backwards
    assert s["laps"] == pytest.approx(1.1 / L)
    assert s["path_error_rms_m"] == pytest.approx(math.sqrt((0.0025 + 16 + 0.49 + 0.04) / 5))
    assert s["path_error_max_m"] == 4.0
    assert s["avoidance_episodes"] == 1
    assert s["path_error_after_avoidance_min_m"] == [0.2]


def test_a_line_has_progress_but_no_laps():
    line = scn.with_settings(SC, {"path.kind": "line"}, "test")
    log = synthetic_log()
    log["path_s"] = np.array([0.0, -0.2, -0.5, -0.7, -1.1])  # s is signed on a line
    result = SimpleNamespace(status=RunStatus.COMPLETED, reason="ran", wall_time=2.0,
                             log=SimpleNamespace(arrays=lambda: log))
    s = run_summary(result, line)
    assert s["path_progress_m"] == pytest.approx(1.1) and s["laps"] is None


def test_path_progress_on_open_paths_and_against_the_direction():
    assert path_progress(np.array([0.0, 1.0, 2.5]), math.inf, 0.2) == pytest.approx(2.5)
    assert path_progress(np.array([0.0, 1.0, 2.5]), math.inf, -0.2) == pytest.approx(-2.5)
    assert path_progress(np.array([3.0]), 10.0, 0.2) == 0.0


def test_formation_shape_errors(s):
    sh = s["formation_shape_error_rms"]
    assert sh["rho_m"] == pytest.approx(0.1)
    assert sh["alpha_deg"] == pytest.approx(math.degrees(0.2))
    assert sh["beta_deg"] == pytest.approx(math.degrees(0.5 / math.sqrt(5)))


def test_commands_and_fractions(s):
    assert s["max_abs_tractor_rate_command_rad_s"] == 0.7
    assert s["max_abs_tractor_speed_command_m_s"] == 0.2
    assert s["gain_adjust_fraction"] == pytest.approx(0.4)
    assert s["tractor_saturated_fraction"] == pytest.approx(0.2)
    assert s["uav_saturated_fraction"] == 0.0
    assert s["measurement_held_fraction"] == pytest.approx(0.2)
    assert s["tractor_command_lost_fraction"] == pytest.approx(0.2)
    assert s["uav_command_lost_fraction"] == 0.0


def test_time_and_labels(s):
    assert s["sim_time_s"] == pytest.approx(0.4)
    assert s["wall_time_s"] == 2.0 and s["realtime_factor"] == pytest.approx(0.2)
    assert (s["status"], s["reason"], s["scenario"], s["backend"]) == \
        ("completed", "ran", "paper-circle", "kinematic")
    assert s["ablation"] == {"gain_adjustment": True, "avoidance": True,
                             "dynamic_compensation": True}


def test_contacts_and_slip(s):
    assert s["min_body_obstacle_distance_m"] == -0.02
    assert s["collisions"] == 2
    assert s["collision_events"] == [
        {"obstacle": 0, "t_start_s": 10.1, "t_end_s": pytest.approx(10.3)},
        {"obstacle": 0, "t_start_s": 10.4, "t_end_s": pytest.approx(10.5)}]
    assert s["axle_slip_rms_m_s"] == pytest.approx(
        [math.sqrt(9e-6 / 5), math.sqrt(4e-6 / 5), math.sqrt(16e-6 / 5)])
    assert s["axle_slip_max_m_s"] == pytest.approx([3e-3, 1e-3, 2e-3])


def test_no_contacts_without_the_mujoco_keys():
    s = summary(synthetic_log(extra=False))
    assert "collisions" not in s and "min_body_obstacle_distance_m" not in s


def test_no_obstacles_means_infinite_clearances():
    log = synthetic_log(extra=False)
    log["obstacles"] = np.zeros((0, 3))
    s = summary(log)
    assert s["min_poi_obstacle_distance_m"] == math.inf
    assert s["min_chain_obstacle_distance_m"] == math.inf
    assert s["min_hull_obstacle_distance_m"] == math.inf
    assert s["min_poi_obstacle_center_distance_m"] == []


def test_scalars_flatten_lists_and_drop_labels(s):
    row = scalars(s)
    assert row["max_abs_gamma_deg"] == pytest.approx(math.degrees(0.5))
    assert row["max_abs_gamma_2_deg"] == pytest.approx(math.degrees(0.4))
    assert row["shape_rms_rho_m"] == pytest.approx(0.1)
    assert row["axle_slip_max_m_s_3"] == pytest.approx(2e-3)
    assert row["min_poi_obstacle_1_center_distance_m"] == s["min_poi_obstacle_center_distance_m"][0]
    for gone in ("status", "reason", "wall_time_s", "realtime_factor", "collision_events",
                 "formation_shape_error_rms", "ablation"):
        assert gone not in row


def rows(log, index):
    """The log's rows at `index` (obstacles are not rows)."""
    return {k: v if k == "obstacles" else v[index] for k, v in log.items()}


def test_path_error_after_each_avoidance_episode_up_to_the_next():
    log = rows(synthetic_log(), [0, 1, 2, 3, 4, 4, 4])
    log["avoidance_active"] = np.array([True, False, True, False, True, False, False])
    log["path_error"] = np.array([0.5, 3.0, 0.1, 1.0, 0.2, 2.0, 4.0])
    s = summary(log)
    assert s["avoidance_episodes"] == 3
    # Between one episode's end and the next's start; the last one to the end of the log.
    assert s["path_error_after_avoidance_min_m"] == [3.0, 1.0, 2.0]
    log["avoidance_active"][-1] = True  # an episode running when the log ends: no "after"
    after = summary(log)["path_error_after_avoidance_min_m"]
    assert after[:3] == [3.0, 1.0, 2.0] and math.isnan(after[3]) and len(after) == 4


def test_an_empty_log_summarises_to_zeros():
    s = summary(rows(synthetic_log(), slice(0, 0)))
    assert s["sim_time_s"] == 0.0 and s["realtime_factor"] == 0.0
    assert s["max_abs_gamma_deg"] == [0.0, 0.0] and s["jackknife"] is False
    for key in ("path_progress_m", "path_error_rms_m", "path_error_max_m",
                "gain_adjust_fraction", "max_abs_tractor_rate_command_rad_s",
                "max_abs_tractor_speed_command_m_s"):
        assert s[key] == 0.0, key
    assert s["min_chain_obstacle_distance_m"] == math.inf
    assert s["min_hull_obstacle_distance_m"] == math.inf
    assert s["avoidance_episodes"] == 0 and s["collisions"] == 0
    assert s["min_poi_obstacle_center_distance_m"] == [math.inf]
    assert s["axle_slip_rms_m_s"] == s["axle_slip_max_m_s"] == [0.0, 0.0, 0.0]
    assert s["formation_shape_error_rms"] == {"rho_m": 0.0, "alpha_deg": 0.0, "beta_deg": 0.0}


def test_jackknife_means_beyond_the_limit_not_at_it():
    log = synthetic_log()
    log["gamma"][2, 1] = SC.run.jackknife_limit
    assert summary(log)["jackknife"] is False
    log["gamma"][2, 1] = -np.nextafter(SC.run.jackknife_limit, 4.0)
    assert summary(log)["jackknife"] is True


@pytest.mark.parametrize(("wall", "factor"), [(0.5, 0.8), (0.0, None)])
def test_realtime_factor_is_simulated_over_wall_time(wall, factor):
    result = SimpleNamespace(status=RunStatus.COMPLETED, reason="ran", wall_time=wall,
                             log=SimpleNamespace(arrays=synthetic_log))
    assert run_summary(result, SC)["realtime_factor"] == pytest.approx(factor)


def test_the_log_passed_in_is_the_one_summarised():
    result = SimpleNamespace(status=RunStatus.COMPLETED, reason="ran", wall_time=1.0,
                             log=SimpleNamespace(arrays=synthetic_log))
    shorter = rows(synthetic_log(), slice(0, 2))
    assert run_summary(result, SC, shorter)["sim_time_s"] == pytest.approx(0.1)


def test_path_progress_of_two_samples_is_their_difference():
    assert path_progress(np.array([1.0, 1.5]), 10.0, 0.2) == pytest.approx(0.5)
    assert path_progress(np.array([0.2, 9.9]), 10.0, -0.2) == pytest.approx(0.3)


def test_no_obstacles_with_contact_keys_means_no_body_distance():
    log = synthetic_log()
    log["obstacles"] = np.zeros((0, 3))
    for key in ("marv_obstacle_distance", "uav_obstacle_distance", "obstacle_contact"):
        log[key] = log[key][:, :0]
    s = summary(log)
    assert s["min_body_obstacle_distance_m"] is None and s["collisions"] == 0


def test_chain_clearance_ends_at_the_logged_poi():
    log = synthetic_log()
    g = SC.controller.geometry
    # An obstacle just past the PoI, on its line; the logged PoI (the backend's site) is
    # 5 cm further out than the axle-and-offset reconstruction.
    log["poi"][:, 0] -= 0.05
    x_poi = log["poi"][0, 0]
    log["obstacles"] = np.array([[x_poi - 0.3, Y[2], R_OBS]])
    assert g.poi_offset > 0
    assert summary(log)["min_chain_obstacle_distance_m"] == pytest.approx(0.3 - R_OBS)


SCALAR_COLUMNS = {
    "max_abs_gamma_deg", "max_abs_gamma_1_deg", "max_abs_gamma_2_deg", "jackknife",
    "shape_rms_rho_m", "shape_rms_alpha_deg", "shape_rms_beta_deg",
    "min_poi_obstacle_distance_m", "min_poi_obstacle_1_center_distance_m",
    "min_chain_obstacle_distance_m", "min_hull_obstacle_distance_m", "path_progress_m",
    "laps", "path_error_rms_m",
    "path_error_max_m", "path_error_final_m", "avoidance_episodes", "gain_adjust_fraction",
    "max_abs_tractor_rate_command_rad_s", "tractor_rate_command_rms_rad_s",
    "max_abs_tractor_speed_command_m_s",
    "tractor_saturated_fraction", "uav_saturated_fraction", "measurement_held_fraction",
    "tractor_command_lost_fraction", "uav_command_lost_fraction", "sim_time_s",
    "min_body_obstacle_distance_m", "collisions", "axle_slip_rms_m_s_1", "axle_slip_rms_m_s_2",
    "axle_slip_rms_m_s_3", "axle_slip_max_m_s_1", "axle_slip_max_m_s_2", "axle_slip_max_m_s_3",
}


def test_scalars_are_exactly_one_column_per_number(s):
    row = scalars({**s, "notes": ["not", "numbers"]})
    assert set(row) == SCALAR_COLUMNS
    for key in ("jackknife", "path_progress_m", "laps", "path_error_rms_m", "collisions",
                "sim_time_s", "min_body_obstacle_distance_m"):
        assert row[key] == s[key], key


def test_hull_clearance_places_each_rectangle_with_its_own_heading():
    from marv_mujoco.clearance import hull_obstacle_clearance

    g = SC.controller.geometry
    # Two rows; every element heads its own way, and the second row is the closer.
    rows = [(np.array([0.2, 0.1, 1.4]), (3.0, 1.0)), (np.array([0.9, 0.4, -0.5]), (0.0, 0.0))]
    poses = [(np.array([*xy, p[0]]), chain.axle_positions(*xy, p, g), p) for p, xy in rows]
    near = poses[1][1][2]
    log = {"t": np.array([0.0, 0.1]), "tractor_pose": np.array([tr for tr, _, _ in poses]),
           "trailer_poses": np.array([np.column_stack([a[1:], p[1:]]) for _, a, p in poses]),
           "obstacles": np.array([[near[0] + 0.35, near[1] - 0.3, 0.1]])}
    # Brute force: points 1 mm apart over every rectangle, placed by its element's pose.
    best = math.inf
    ox, oy, r = log["obstacles"][0]
    for _, axles, psi in poses:
        for e, rear, front, half in robots.chain_hull(2):
            u, v = np.meshgrid(np.arange(rear, front, 1e-3), np.arange(-half, half, 1e-3))
            c, s_ = math.cos(psi[e]), math.sin(psi[e])
            x = axles[e, 0] + u * c - v * s_
            y = axles[e, 1] + u * s_ + v * c
            best = min(best, float(np.min(np.hypot(x - ox, y - oy))) - r)
    assert hull_obstacle_clearance(log, 2) == pytest.approx(best, abs=2e-3)


@pytest.mark.parametrize(("row", "expected"), [
    ({"status": "completed", "path_error_final_m": 0.0}, True),
    ({"status": "completed", "path_error_final_m": "0.01"}, True),   # a CSV cell
    ({"status": "completed", "path_error_final_m": None}, False),
    ({"status": "completed", "path_error_final_m": ""}, False),
    ({"status": "completed", "path_error_final_m": "None"}, False),
    ({"status": "completed"}, False),
    ({"status": "jackknife", "path_error_final_m": 0.0}, False),
    ({"path_error_final_m": 0.0}, False),
])
def test_recovered_needs_a_completed_run_near_its_path(row, expected):
    assert metrics.recovered(row) is expected


def test_recovered_is_strictly_within_the_tolerance():
    tol = metrics.RECOVERY_TOLERANCE
    ok = {"status": "completed"}
    assert metrics.recovered({**ok, "path_error_final_m": math.nextafter(tol, 0.0)})
    assert not metrics.recovered({**ok, "path_error_final_m": tol})
    assert not metrics.recovered({**ok, "path_error_final_m": str(tol * 1.01)})


def goal_sc(element, goal):
    """A 4 m reversing line ending at s = 0 with `goal` (x, y), heading 0, of `element`."""
    return scn.with_settings(SC, {
        "path.kind": "polyline", "path.waypoints": [[0.0, 0.0], [4.0, 0.0]],
        "initial.path_s": 4.0, "run.goal": list(goal), "run.goal_heading_deg": 0.0,
        "run.goal_element": element}, "test")


@pytest.mark.parametrize("element, goal, pos, heading", [
    ("tractor", (0.0, 3.0), 0.0, 0.05),   # the tractor on its goal, turned 0.05 rad
    ("poi", (0.0, 3.0), 1.69, 0.0),        # the PoI 1.69 m behind it, straight
    ("poi", (-1.69, 3.0), 0.0, 0.0),
    ("tractor", (-1.69, 3.0), 1.69, 0.05)])
def test_goal_summary_measures_the_goal_element(element, goal, pos, heading):
    # The last row: the tractor's axle at (0, 3) facing 0.05 rad, its PoI at (-1.69, 3)
    # and the trailers facing 0; the instant arrives at the line's end.
    log = synthetic_log()
    log["tractor_pose"][-1, 2] = 0.05
    log["path_s"] = np.array([0.4, 0.3, 0.2, 0.1, 0.0])
    s = metrics.goal_summary(log, goal_sc(element, goal))
    assert s["goal_position_error_m"] == pytest.approx(pos, abs=1e-12)
    assert s["goal_heading_error_rad"] == pytest.approx(heading, abs=1e-12)
    assert s["goal_reached"] is (pos == 0.0)


def test_map_overflow_counts_the_last_cumulative_value_and_the_first_full_row():
    log = {"t": T, "map_overflow": np.array([0, 0, 1, 1, 4])}
    assert metrics.map_overflow(log, 6) == {"dropped_detections": 4, "first_s": T[2],
                                            "max_tracks": 6}
    never = {"t": T, "map_overflow": np.zeros(5, int)}
    assert metrics.map_overflow(never, 3) == {"dropped_detections": 0, "first_s": None,
                                              "max_tracks": 3}
    empty = {"t": T[:0], "map_overflow": np.zeros(0, int)}
    assert metrics.map_overflow(empty, 3)["dropped_detections"] == 0


def test_overflow_warning_names_the_slots_the_time_and_the_drops_or_is_none():
    full = {"perception": {"map_overflow": {"dropped_detections": 4, "first_s": 10.2,
                                            "max_tracks": 6}}}
    assert metrics.overflow_warning(full) == (
        "warning: the obstacle map was full (6 tracks) from t = 10.2 s and dropped 4 "
        "detections: obstacles first seen while it was full never reached the controller "
        "(raise perception.max_tracks)")
    never = {"perception": {"map_overflow": {"dropped_detections": 0, "first_s": None,
                                             "max_tracks": 6}}}
    assert metrics.overflow_warning(never) is None
    assert metrics.overflow_warning({"perception": {}}) is None
    assert metrics.overflow_warning({}) is None


def test_hull_gaps_are_each_obstacles_in_order_and_their_least_is_the_clearance():
    from marv_mujoco.clearance import hull_obstacle_clearance, hull_obstacle_gaps

    g = SC.controller.geometry
    psi = np.array([0.3, 0.1, -0.2])
    axles = chain.axle_positions(0.0, 0.0, psi, g)
    log = {"t": np.array([0.0]), "tractor_pose": np.array([[0.0, 0.0, psi[0]]]),
           "trailer_poses": np.array([np.column_stack([axles[1:], psi[1:]])]),
           # One far out along +x, then one 0.6 m behind the last trailer's axle.
           "obstacles": np.array([[5.0, 0.0, 0.2], [axles[2, 0] - 0.6, axles[2, 1], 0.1]])}
    far, near = hull_obstacle_gaps(log, 2)
    assert far > 3.0 and near < 0.5  # in the log's order, not sorted
    alone = dict(log, obstacles=log["obstacles"][1:])
    assert hull_obstacle_gaps(alone, 2) == [near]  # one obstacle's gap ignores the others
    assert hull_obstacle_clearance(log, 2) == near
    assert hull_obstacle_gaps({**log, "t": np.array([])}, 2) == [math.inf, math.inf]
    assert hull_obstacle_clearance(dict(log, obstacles=np.zeros((0, 3))), 2) == math.inf


def test_signals_a_controller_does_not_report_are_summarised_as_none():
    log = synthetic_log()
    del log["q_tilde"], log["avoidance_active"]
    s = summary(log)
    assert s["formation_shape_error_rms"] == {"rho_m": None, "alpha_deg": None,
                                              "beta_deg": None}
    assert s["avoidance_episodes"] is None


def test_chain_clearance_to_a_box_is_the_gap_to_its_edge_not_to_a_circle():
    log = synthetic_log()
    # A 0.4 x 0.2 m box under the chain's span: its top edge at y = 0.7, 0.3 m below
    # the centre line at Y = 1.0; its logged radius is its bounding circle's.
    x_box = chain_rows()[1][0, 1, 0]  # under trailer 2's axle, far from the line's start
    log["obstacles"] = np.array([[X_OBS, Y_OBS, R_OBS], [x_box, 0.6, math.hypot(0.2, 0.1)]])
    log["obstacle_boxes"] = np.array([[np.nan] * 3, [0.4, 0.2, 0.0]])
    assert clearance.chain_obstacle_clearance(log, SC.controller.geometry) == pytest.approx(
        0.3, abs=1e-12)
    # Turned a quarter turn it stands 0.4 m tall: its top at y = 0.8.
    log["obstacle_boxes"][1, 2] = math.pi / 2
    assert clearance.chain_obstacle_clearance(log, SC.controller.geometry) == pytest.approx(
        0.2, abs=1e-12)


def test_chain_clearance_to_a_box_follows_a_bent_chain_segment_by_segment():
    # Bent into a hook, the chain's centre line passes far from the chord between its
    # ends; a small box on that chord is as far as the nearest of the line's segments.
    g = SC.controller.geometry
    psi = np.array([0.0, 1.2, 2.4])
    axles = chain.axle_positions(0.0, 0.0, psi, g)
    poi = np.array(chain.poi_of(0.0, 0.0, psi, g))
    centre = (axles[0] + poi) / 2
    log = {"t": np.zeros(1), "tractor_pose": np.array([[0.0, 0.0, 0.0]]),
           "trailer_poses": np.column_stack([axles[1:], psi[1:]])[None],
           "poi": poi[None], "obstacles": np.array([[*centre, math.hypot(0.05, 0.05)]]),
           "obstacle_boxes": np.array([[0.1, 0.1, 0.0]])}
    line = chain.centre_line(axles, psi, g, poi=poi)
    u = np.linspace(0.0, 1.0, 20001)[:, None, None]
    dense = (line[:-1] + u * (line[1:] - line[:-1])).reshape(-1, 2)
    box = footprints.log_obstacles(log)[0]
    expected = float(footprints.point_gap(box, dense[:, 0], dense[:, 1]).min())
    assert expected > 0.2  # the chord itself crosses the box
    assert clearance.chain_obstacle_clearance(log, g) == pytest.approx(expected, abs=1e-6)


def test_a_step_onto_a_new_plan_adds_no_progress():
    """A replan restarts the plan's arc length at 0: that step is not travel."""
    s = np.array([0.0, 1.0, 2.0, 0.0, 0.5, 1.5])
    version = np.array([0, 0, 0, 1, 1, 1])
    assert path_progress(s, math.inf, 0.2, version) == 3.5
    assert path_progress(s, math.inf, 0.2) == 1.5
    two = np.array([0, 0, 1, 2, 2, 2])  # each change of version, by any step, adds nothing
    assert path_progress(s, math.inf, 0.2, two) == 1.0 + 0.5 + 1.0


def test_the_final_path_error_is_the_last_rows_and_none_without_rows(s):
    assert s["path_error_final_m"] == 0.2
    assert summary(rows(synthetic_log(), slice(0, 0)))["path_error_final_m"] is None


def test_an_unreported_gain_adjustment_summarises_to_none():
    log = synthetic_log()
    del log["gain_adjust_active"]
    assert summary(log)["gain_adjust_fraction"] is None


def test_the_pois_clearance_to_a_box_is_its_gap_to_the_boxs_outline():
    """A 0.4 x 0.2 box centred at (X_OBS, Y_OBS): the PoI, on y = Y, is nearest at Y = 1.0,
    x_poi is more than 0.2 m from X_OBS, so the nearest point of the outline is a corner."""
    log = synthetic_log()
    log["obstacles"] = np.array([[X_OBS, Y_OBS, np.nan]])
    log["obstacle_boxes"] = np.array([[0.4, 0.2, 0.0]])
    x_poi = chain_rows()[2][0, 0]
    assert abs(x_poi - X_OBS) > 0.2
    corner = (X_OBS + math.copysign(0.2, x_poi - X_OBS), Y_OBS + 0.1)
    got = summary(log)
    assert got["min_poi_obstacle_distance_m"] == pytest.approx(
        math.hypot(x_poi - corner[0], 1.0 - corner[1]), abs=1e-12)
    assert got["min_poi_obstacle_center_distance_m"] == pytest.approx(
        [math.hypot(x_poi - X_OBS, 1.0 - Y_OBS)])


def test_the_summarys_progress_skips_the_step_onto_a_new_plan():
    log = synthetic_log()
    with_plans = {**log, "plan_version": np.array([0, 0, 1, 1, 1])}
    # The closed circle's steps: -0.2, -0.3, -0.2, -0.4 (backwards); the second is a replan.
    assert summary(with_plans)["path_progress_m"] == pytest.approx(0.8)


def test_a_goal_missed_by_its_heading_alone_is_not_reached():
    log = synthetic_log()
    log["tractor_pose"][-1, 2] = 0.3  # beyond goal_heading_tolerance (0.1 rad)
    log["path_s"] = np.array([0.4, 0.3, 0.2, 0.1, 0.0])
    s = metrics.goal_summary(log, goal_sc("tractor", (0.0, 3.0)))
    assert s["goal_position_error_m"] == 0.0 and s["goal_heading_error_rad"] == 0.3
    assert s["goal_reached"] is False


def test_segments_reached_in_the_same_period_both_count_with_a_zero_duration():
    """Three backward segments, ends 2.0, 2.01 and 4.0 m: one period jumps over the short one."""
    from marv_mujoco.controllers import maneuver as mv

    path = mv.Maneuver((mv.line_segment((0, 0), (2, 0), mv.BACKWARD),
                        mv.line_segment((2, 0), (2.01, 0), mv.BACKWARD),
                        mv.line_segment((2.01, 0), (4, 0), mv.BACKWARD)))
    controller = SimpleNamespace(cusp=SimpleNamespace(switch_distance=0.001), path_speed=0.15)
    sc = SimpleNamespace(path_geometry=path, controller=controller)
    log = {"t": np.array([10.0, 10.5, 11.0, 12.5]), "path_s": np.array([0.0, 1.0, 2.5, 4.0])}
    s = metrics.segment_summary(log, sc)
    assert s == {"segments_reached": 3, "segment_end_times_s": [11.0, 11.0, 12.5],
                 "segment_durations_s": [1.0, 0.0, 1.5]}


def test_the_summary_names_the_controller_and_carries_the_perception_keys():
    log = synthetic_log()
    n = len(log["t"])
    free = np.full((n, 2, 5), np.nan)
    o = SC.obstacles[0]  # the scenario's, which perception is judged against
    free[2:, 0] = [o.x + 0.05, o.y, o.radius, 0.01, 2.0]  # one track, confirmed from row 2
    log.update({"map": free, "map_confirmed": ~np.isnan(free[..., 0]),
                "rejections": np.full((n, 1, 4), np.nan), "detections": np.full((n, 1, 4), np.nan),
                "frame_processed": np.ones(n, bool), "frame_dropped": np.zeros(n, bool),
                "map_overflow": np.zeros(n, int)})
    s = summary(log)
    assert s["controller"] == "paper"
    assert s["perception"] == metrics.perception_summary(log, SC)["perception"]
    assert s["perception"]["obstacles"][0]["first_confirmed_s"] == T[2]
