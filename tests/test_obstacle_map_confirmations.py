"""The obstacle map's confirmations at their limits: the gate, the ratio, the slots, the ties.

What reaches the controller is decided here: which detections fuse into
which track, when a track is confirmed, which one is forgotten and where a
new one goes. Each rule is seen at its boundary.
"""

import math

import pytest

from marv_mujoco.perception.obstacle_map import ObstacleMap, Track
from marv_mujoco.scenario.perception import PerceptionSpec

from .conftest import always, never
from .conftest import detection as det


def test_a_detection_exactly_at_the_gate_fuses_and_one_just_past_it_starts_a_track():
    m = ObstacleMap(PerceptionSpec(gate=0.5, confirm_after=10))
    m.update((det(0.0, 0.0),), 0.0, always)
    m.update((det(0.3, 0.4),), 0.2, always)  # 0.5 m away
    assert len(m.tracks) == 1 and m.tracks[0].hits == 2
    m = ObstacleMap(PerceptionSpec(gate=0.5, confirm_after=10))
    m.update((det(0.0, 0.0),), 0.0, always)
    m.update((det(0.3, 0.4001),), 0.2, always)
    assert [t.hits for t in m.tracks] == [1, 1]


def test_a_track_takes_one_detection_per_frame_the_nearest():
    m = ObstacleMap(PerceptionSpec(gate=1.0, confirm_after=10))
    m.update((det(0.0, 0.0),), 0.0, always)
    m.update((det(0.3, 0.0), det(0.1, 0.0)), 0.2, always)
    assert [(t.hits, t.slot) for t in m.tracks] == [(2, 0), (1, 1)]
    assert m.tracks[0].x == pytest.approx(0.05)  # fused with (0.1, 0), equal variances
    assert (m.tracks[1].x, m.tracks[1].y) == (0.3, 0.0)


def test_ties_go_to_the_first_detection_and_the_first_track():
    m = ObstacleMap(PerceptionSpec(gate=1.0, confirm_after=10))
    m.update((det(0.0, 0.0),), 0.0, always)
    m.update((det(0.2, 0.0), det(-0.2, 0.0)), 0.2, always)
    assert m.tracks[0].x == pytest.approx(0.1) and m.tracks[1].x == -0.2
    m = ObstacleMap(PerceptionSpec(gate=1.0, confirm_after=10))
    m.update((det(-0.2, 0.0), det(0.2, 0.0)), 0.0, always)
    m.update((det(0.0, 0.0),), 0.2, always)
    assert [t.hits for t in m.tracks] == [2, 1]


def test_a_new_track_is_a_single_detection_with_its_variance():
    m = ObstacleMap(PerceptionSpec())
    m.update((det(1.0, 2.0, 0.2, 0.03),), 0.0, always)
    (tr,) = m.tracks
    assert tr == Track(0, 1.0, 2.0, 0.2, pytest.approx(0.03 ** 2), 1, 1, 0, None, -1)
    assert tr.sigma == pytest.approx(0.03)


def test_fusing_resets_the_misses_and_counts_the_look():
    m = ObstacleMap(PerceptionSpec(confirm_after=10, forget_after=5))
    m.update((det(0, 0),), 0.0, always)
    m.update((), 0.2, always)
    m.update((), 0.4, always)
    assert (m.tracks[0].misses, m.tracks[0].looks, m.tracks[0].hits) == (2, 3, 1)
    m.update((det(0, 0),), 0.6, always)
    assert (m.tracks[0].misses, m.tracks[0].looks, m.tracks[0].hits) == (0, 4, 2)
    m.update((), 0.8, never)
    assert (m.tracks[0].misses, m.tracks[0].looks) == (0, 4)


def test_the_track_is_kept_at_forget_after_misses_and_dropped_past_them():
    m = ObstacleMap(PerceptionSpec(confirm_after=10, forget_after=3))
    m.update((det(0, 0),), 0.0, always)
    for k in range(3):
        m.update((), 0.2 * (k + 1), always)
    assert len(m.tracks) == 1 and m.tracks[0].misses == 3
    m.update((), 1.0, always)
    assert m.tracks == []


def test_a_track_at_exactly_the_confirm_ratio_is_confirmed():
    # 2 hits in 4 looks = 0.5: confirmed at the fourth frame, not before.
    m = ObstacleMap(PerceptionSpec(confirm_after=2, confirm_ratio=0.5, forget_after=10))
    for k, seen in enumerate([1, 0, 0]):
        m.update((det(0, 0),) if seen else (), 0.2 * k, always)
    assert m.obstacles() == ()
    m.update((det(0, 0),), 0.6, always)
    assert m.tracks[0].confirmed_at == pytest.approx(0.6) and len(m.obstacles()) == 1
    # 2 hits in 5 looks: 0.4 < 0.5.
    m = ObstacleMap(PerceptionSpec(confirm_after=2, confirm_ratio=0.5, forget_after=10))
    for k, seen in enumerate([1, 0, 0, 0, 1]):
        m.update((det(0, 0),) if seen else (), 0.2 * k, always)
    assert m.obstacles() == () and m.tracks[0].confirmed_at is None


def test_confirm_after_one_confirms_a_first_detection_at_once():
    m = ObstacleMap(PerceptionSpec(confirm_after=1))
    m.update((det(1.0, 1.0, 0.2),), 0.4, always)
    assert m.tracks[0].confirmed_at == 0.4 and m.tracks[0].order == 0
    (o,) = m.obstacles()
    assert (o.x, o.y, o.radius, o.height) == (1.0, 1.0, 0.2, PerceptionSpec().obstacle_height)


def test_the_confirmed_obstacles_carry_the_spec_height_and_keep_their_order():
    sp = PerceptionSpec(confirm_after=1, obstacle_height=0.5, forget_after=0)
    m = ObstacleMap(sp)
    m.update((det(5, 5),), 0.0, always)
    m.update((det(0, 0),), 0.2, always)
    m.update((det(9, 9),), 0.4, always)
    assert [(o.x, o.height) for o in m.obstacles()] == [(5, 0.5), (0, 0.5), (9, 0.5)]
    assert [t.order for t in m.tracks] == [0, 1, 2] and m.n_confirmed == 3
    # Confirmed tracks are never forgotten, however long they are missed in view.
    for k in range(5):
        m.update((), 1.0 + k, always)
    assert [o.x for o in m.obstacles()] == [5, 0, 9]


def test_a_forgotten_track_frees_its_slot_for_the_next_new_one_lowest_first():
    m = ObstacleMap(PerceptionSpec(confirm_after=10, forget_after=0, max_tracks=3))
    m.update((det(0, 0), det(5, 0), det(9, 0)), 0.0, always)
    assert [t.slot for t in m.tracks] == [0, 1, 2]
    m.update((det(9, 0),), 0.2, lambda x, _y: x < 6)  # (0, 0) and (5, 0) missed: forgotten
    assert [t.slot for t in m.tracks] == [2]
    m.update((det(9, 0), det(20, 0), det(30, 0)), 0.4, always)
    assert [(t.slot, t.x) for t in m.tracks] == [(2, 9.0), (0, 20.0), (1, 30.0)]
    assert m.overflow == 0
    m.update((det(40, 0), det(50, 0)), 0.6, never)
    assert m.overflow == 2 and len(m.tracks) == 3


def test_the_fused_variance_and_gain_are_the_kalman_filters():
    tr = Track(0, 0.0, 0.0, 0.1, 4e-4)
    d = det(0.3, -0.3, 0.4, 0.01)  # r = 1e-4: gain 0.8
    f = tr.fused(d)
    assert (f.x, f.y, f.radius) == pytest.approx((0.24, -0.24, 0.34))
    assert f.var == pytest.approx(4e-4 * 1e-4 / 5e-4)
    assert (f.hits, f.looks, f.misses) == (2, 2, 0)
    assert math.isclose(f.sigma, math.sqrt(f.var))


def test_a_new_map_has_no_obstacles():
    assert ObstacleMap(PerceptionSpec()).obstacles() == ()


def test_a_pair_skipped_for_a_taken_track_does_not_end_the_association():
    m = ObstacleMap(PerceptionSpec(gate=0.5, confirm_after=10))
    m.update((det(0.0, 0.0), det(-0.3, 0.0)), 0.0, always)
    # (0, 0) takes the first track; (-0.1, 0) is nearer to it than to the second
    # (-0.3, 0), which it then takes.
    m.update((det(0.0, 0.0), det(-0.1, 0.0)), 0.2, always)
    assert [t.hits for t in m.tracks] == [2, 2]


def test_in_view_is_asked_about_the_tracks_own_position():
    m = ObstacleMap(PerceptionSpec(confirm_after=10, forget_after=5))
    m.update((det(3.0, 1.0), det(3.0, -1.0)), 0.0, always)
    m.update((), 0.2, lambda x, y: x == 3.0 and y > 0)
    assert [(t.y, t.misses) for t in m.tracks] == [(1.0, 1), (-1.0, 0)]
