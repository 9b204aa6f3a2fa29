"""The manoeuvre's own rules, by direct calls on hand-made paths and states (no runs).

Segments and their samples, legs and their orientation, the segment index at
boundaries, closest-point selection per leg, the cusp speed ramp, the
tractor's u_0ref ramp, the period's leg switch, and the end arrival rules of
docs/control-interface.md ("Reaching the end").
"""

import math
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np
import pytest

from marv_mujoco.controllers import maneuver as mv
from marv_mujoco.controllers import paths
from marv_mujoco.controllers.params import ControllerParams, CuspDesign


def seg(points, direction):
    return mv.Segment(np.asarray(points, float), direction)


def two_legs():
    """Forward 0..2 along x, then backward from (2, 0) to (2, 3) (progress 2..5)."""
    return mv.Maneuver((mv.line_segment((0, 0), (2, 0), mv.FORWARD),
                        mv.line_segment((2, 0), (2, 3), mv.BACKWARD)))


# --- segments -------------------------------------------------------------------------

def test_line_samples_are_evenly_spaced_at_most_arc_step_apart_without_repeats():
    s = mv.line_segment((0, 0), (0.105, 0), mv.FORWARD)
    assert s.kind == "line" and s.direction == mv.FORWARD
    assert len(s.points) == 12  # ceil(0.105 / 0.01) = 11 steps
    assert s.points[0] == pytest.approx((0, 0)) and s.points[-1] == pytest.approx((0.105, 0))
    assert np.diff(s.points[:, 0]) == pytest.approx(np.full(11, 0.105 / 11))
    short = mv.line_segment((0, 0), (0.004, 0), mv.FORWARD)
    assert len(short.points) == 2  # one step: just its ends


def test_polyline_samples_every_waypoint_in_travel_order():
    s = mv.polyline_segment([(0, 0), (0.02, 0), (0.02, 0.03)], mv.BACKWARD)
    assert s.kind == "polyline" and s.direction == mv.BACKWARD
    np.testing.assert_allclose(s.points, [(0, 0), (0.01, 0), (0.02, 0), (0.02, 0.01),
                                          (0.02, 0.02), (0.02, 0.03)], atol=1e-12)
    assert s.length == pytest.approx(0.05)


def test_arc_sample_count_and_geometry():
    s = mv.arc_segment((1.0, 2.0), 2.0, 0.0, math.pi / 2, mv.FORWARD)
    assert s.kind == "arc" and s.direction == mv.FORWARD
    assert len(s.points) == math.ceil(math.pi / 2 * 2.0 / mv.ARC_STEP) + 1
    assert s.points[0] == pytest.approx((3.0, 2.0)) and s.points[-1] == pytest.approx((1.0, 4.0))
    np.testing.assert_allclose(np.hypot(s.points[:, 0] - 1, s.points[:, 1] - 2), 2.0)
    tiny = mv.arc_segment((0, 0), 1.0, 0.0, 0.001, mv.FORWARD)
    assert len(tiny.points) == 2


# --- legs -----------------------------------------------------------------------------

def test_an_empty_manoeuvre_and_a_gap_are_refused_by_name():
    with pytest.raises(ValueError, match="at least one segment"):
        mv.Maneuver(())
    a, b = seg([(0, 0), (1, 0)], mv.FORWARD), seg([(1.002, 0), (2, 0)], mv.FORWARD)
    with pytest.raises(ValueError, match=r"segment 1 starts 0\.002 m from the end of segment 0"):
        mv.Maneuver((a, b))
    # exactly the tolerance still joins
    mv.Maneuver((seg([(-1, 0), (0, 0)], mv.FORWARD), seg([(0.001, 0), (1, 0)], mv.FORWARD)))


def test_three_same_direction_segments_make_one_leg_through_their_corners():
    segs = (seg([(0, 0), (1, 0)], mv.FORWARD),
            seg([(1, 0), (1, 1), (2, 1)], mv.FORWARD),
            seg([(2, 1), (2, 2)], mv.FORWARD),
            seg([(2, 2), (2, 1), (3, 1)], mv.BACKWARD))
    man = mv.Maneuver(segs)
    assert [leg.sign for leg in man.legs] == [1, -1]
    assert man.legs[0].length == pytest.approx(4.0) and man.legs[1].start == pytest.approx(4.0)
    assert man.legs[1].length == pytest.approx(2.0) and man.length == pytest.approx(6.0)
    np.testing.assert_allclose(man.segment_ends, [1.0, 3.0, 4.0, 6.0])
    # The backward leg's path runs against travel: from its last sample to its first.
    back = man.legs[1].path
    assert (back.at(0.0).x, back.at(0.0).y) == pytest.approx((3, 1))
    assert (back.at(1.0).x, back.at(1.0).y) == pytest.approx((2, 1))
    assert (back.at(2.0).x, back.at(2.0).y) == pytest.approx((2, 2))
    np.testing.assert_allclose(man.polyline(), [(0, 0), (1, 0), (1, 1), (2, 1), (2, 2),
                                                (2, 1), (3, 1)])


def test_repeated_samples_are_dropped_from_a_leg():
    man = mv.Maneuver((seg([(0, 0), (1, 0), (1, 0), (2, 0)], mv.FORWARD),))
    assert man.legs[0].length == pytest.approx(2.0)
    assert man.at(1.5).phi == pytest.approx(0.0)


def test_leg_at_a_cusp_is_the_leg_after_it_and_before_zero_the_first():
    man = mv.Maneuver((seg([(0, 0), (1, 0)], mv.FORWARD), seg([(1, 0), (1, 1)], mv.BACKWARD),
                       seg([(1, 1), (2, 1)], mv.FORWARD)))
    assert [man.leg_at(s) for s in (-0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 9.0)] == \
        [0, 0, 0, 1, 1, 2, 2, 2]
    assert [man.direction_at(s) for s in (0.5, 1.0, 1.99, 2.0)] == [1, -1, -1, 1]


def test_at_returns_the_progress_and_the_chain_facing_pose():
    man = mv.Maneuver((mv.line_segment((0, 0), (2, 0), mv.FORWARD),
                       mv.arc_segment((2, 1), 1.0, -math.pi / 2, math.pi / 2, mv.BACKWARD)))
    p = man.at(1.0)
    assert (p.s, p.x, p.y, p.phi, p.kappa) == pytest.approx((1.0, 1.0, 0.0, 0.0, 0.0))
    q = man.at(2.0 + math.pi / 4)
    assert q.s == pytest.approx(2.0 + math.pi / 4)
    assert (q.x, q.y) == pytest.approx((2 + math.sqrt(0.5), 1 - math.sqrt(0.5)), abs=1e-4)
    # reversed arc: faces clockwise, curvature -1/r
    assert q.kappa == pytest.approx(-1.0, abs=1e-2)
    assert q.phi == pytest.approx(math.pi / 4 + math.pi, abs=1e-2) or \
        q.phi == pytest.approx(math.pi / 4 - math.pi, abs=1e-2)
    assert man.at(-1.0).s == 0.0 and man.at(99.0).s == pytest.approx(man.length)


# --- segment index ---------------------------------------------------------------------

def test_segment_index_at_and_around_boundaries():
    man = mv.Maneuver((seg([(0, 0), (1, 0)], mv.FORWARD), seg([(1, 0), (2, 0)], mv.FORWARD),
                       seg([(2, 0), (2, 1)], mv.BACKWARD)))
    np.testing.assert_allclose(man.segment_ends, [1.0, 2.0, 3.0])
    got = man.segment_index(np.array([0.0, 0.999, 1.0, 1.5, 2.0, 2.999, 3.0, 7.0]))
    assert got.tolist() == [0, 0, 1, 1, 2, 2, 2, 2]
    assert int(man.segment_index(0.5)) == 0


# --- closest point per leg -----------------------------------------------------------

def u_turn():
    """Forward leg: (0,0)->(4,0)->(4,0.3)->(0,0.3), length 8.3; then a backward leg."""
    return mv.Maneuver((mv.polyline_segment([(0, 0), (4, 0), (4, 0.3), (0, 0.3)], mv.FORWARD),
                        mv.polyline_segment([(0, 0.3), (0, 2.3)], mv.BACKWARD)))


def test_closest_without_a_hint_searches_the_first_leg():
    man = two_legs()
    p = man.closest(1.2, 0.1)
    assert (p.s, p.x, p.y, p.phi, p.kappa) == pytest.approx((1.2, 1.2, 0.0, 0.0, 0.0))
    short = mv.Maneuver((mv.line_segment((0, 0), (0.5, 0), mv.FORWARD),
                         mv.line_segment((0.5, 0), (0.5, 3), mv.BACKWARD)))
    p = short.closest(0.4, 1.0)
    assert p.s == pytest.approx(0.4) and (p.x, p.y) == pytest.approx((0.4, 0.0))


def test_closest_with_a_hint_searches_that_leg_near_the_hint():
    man = u_turn()
    # Globally nearest is the outbound stretch at s = 1, 0.1 away ...
    assert man.closest(1.0, 0.1).s == pytest.approx(1.0)
    assert man.closest(1.0, 0.1, hint=1.2).s == pytest.approx(1.0)
    # ... but near a hint on the way back it is the return stretch, at s = 4.3 + 3.
    p = man.closest(1.0, 0.1, hint=7.0)
    assert p.s == pytest.approx(7.3) and (p.x, p.y) == pytest.approx((1.0, 0.3))
    assert p.phi == pytest.approx(math.pi) or p.phi == pytest.approx(-math.pi)
    # on the backward leg: the progress counts along travel, from the cusp
    q = man.closest(0.1, 1.3, hint=9.0)
    assert q.s == pytest.approx(8.3 + 1.0) and (q.x, q.y) == pytest.approx((0.0, 1.3))
    assert q.phi == pytest.approx(-math.pi / 2)


# --- speed profile ---------------------------------------------------------------------

D = CuspDesign(acceleration=0.05, switch_distance=0.01)
T = 0.1
CREEP = 0.5 * D.acceleration * T


def test_a_leg_starts_at_the_creep_speed():
    assert mv.speed_limit(0.2, 0.0, 5.0, D, T) == pytest.approx(CREEP)
    assert mv.speed_limit(0.2, 0.0, 5.0, D, T, final=True) == pytest.approx(CREEP)


def test_the_last_leg_brakes_to_the_end_itself_a_cusp_leg_to_the_switch_distance():
    last, d = 0.03, 0.012  # the cusp leg has no room left: it brakes one step
    end = math.sqrt(CREEP ** 2 + 2 * D.acceleration * (d - last * T))
    assert end == pytest.approx(0.030104, abs=1e-6)
    assert mv.speed_limit(0.2, last, d, D, T) == pytest.approx(last - 0.005)
    assert mv.speed_limit(0.2, last, 0.5, D, T) == pytest.approx(last + 0.005)
    assert mv.speed_limit(0.1, 0.1, 5.0, D, T) == pytest.approx(0.1)
    assert mv.speed_limit(0.2, last, d, D, T, final=True) == pytest.approx(end)


# --- memory and dispatch -----------------------------------------------------------------

@dataclass(frozen=True)
class Inner:
    path_s: float | None = None
    side: int = 1
    dominant: int = 2


def test_start_memory_puts_the_hint_on_the_starting_leg_in_its_path_arc_length():
    man = two_legs()
    m = mv.start_memory(man, None, Inner(path_s=9.0))
    assert (m.leg, m.speed, m.u0, m.inner.path_s) == (0, 0.0, 0.0, 0.0)
    m = mv.start_memory(man, 1.5, Inner())
    assert (m.leg, m.inner.path_s) == (0, pytest.approx(1.5))
    m = mv.start_memory(man, 3.0, Inner())  # 1 m into the 3 m backward leg
    assert (m.leg, m.inner.path_s) == (1, pytest.approx(2.0))
    cfg = SimpleNamespace(path=man, start_s=3.0)
    assert mv.first_memory(cfg, Inner()).inner.path_s == pytest.approx(2.0)
    plain = SimpleNamespace(path=paths.polyline_path(np.array([(0, 0), (1, 0)])), start_s=0.3)
    first = Inner()
    assert mv.first_memory(plain, first) is first


def test_step_on_a_plain_path_lets_the_sign_of_the_speed_pick_the_law():
    path = paths.polyline_path(np.array([(0, 0), (1, 0)]))

    def law(tag):
        return lambda *args, **kw: (tag, args, kw)

    state, memory = object(), object()
    for speed, tag in ((0.1, "fwd"), (0.5, "fwd"), (0.0, "back"), (-0.1, "back")):
        cfg = SimpleNamespace(path=path, params=SimpleNamespace(path_speed=speed))
        assert mv.step(state, memory, cfg, law("back"), law("fwd")) == (tag, (state, memory, cfg),
                                                                         {})


# --- one period on a manoeuvre ----------------------------------------------------------

@dataclass(frozen=True)
class Out:
    path_s: float
    memory: object
    tractor_kinematic_ref: tuple


class Laws:
    """Fake laws whose u_0ref is gain * speed; they record each call."""

    def __init__(self, gain=1.0):
        self.gain, self.calls = gain, []

    def make(self, tag):
        def law(state, inner, cfg, path, speed):
            self.calls.append((tag, inner, speed))
            m = state.marv
            ref = mv.reference_point(m, 1 if tag == "fwd" else -1, cfg.params.geometry)
            s = path.closest(*ref, inner.path_s).s
            return Out(s, ("mem", tag), (self.gain * speed, 0.0))
        return law


def marv_at(x0, y0, heading):
    psi = np.full(3, heading)
    return SimpleNamespace(marv=SimpleNamespace(x0=x0, y0=y0, psi=psi))


def cfg_for(man, speed=0.1, design=D):
    params = replace(ControllerParams(), path_speed=speed, sample_time=T, cusp=design)
    return SimpleNamespace(path=man, params=params)


def test_drive_mid_leg_cruises_forward_with_the_forward_law():
    man = mv.Maneuver((mv.line_segment((0, 0), (6, 0), mv.FORWARD),
                       mv.line_segment((6, 0), (6, 3), mv.BACKWARD)))
    laws = Laws()
    memory = mv.ManeuverMemory(0, 0.1, Inner(path_s=2.0), u0=0.1)
    out = mv.step(marv_at(2.0, 0.05, 0.0), memory, cfg_for(man), laws.make("back"),
                  laws.make("fwd"))
    assert [c[0] for c in laws.calls] == ["fwd"] and laws.calls[0][2] == pytest.approx(0.1)
    assert out.path_s == pytest.approx(2.0)
    assert out.memory == mv.ManeuverMemory(0, pytest.approx(0.1), ("mem", "fwd"),
                                           pytest.approx(0.1))


def test_drive_switches_leg_within_the_switch_distance_and_searches_the_new_leg_whole():
    man = mv.Maneuver((seg([(0, 0), (2, 0)], mv.FORWARD), seg([(2, 0), (2, 3)], mv.BACKWARD)))
    geom = ControllerParams().geometry
    wide = CuspDesign(acceleration=D.acceleration, switch_distance=0.25)
    # tractor axle exactly the switch distance short of the cusp, chain straight behind it
    laws = Laws()
    memory = mv.ManeuverMemory(0, 0.01, Inner(path_s=1.75, side=1, dominant=2), u0=0.0)
    state = marv_at(1.75, 0.0, 0.0)
    out = mv.drive(state, memory, cfg_for(man, design=wide), laws.make("back"), laws.make("fwd"))
    tag, inner, speed = laws.calls[0]
    assert tag == "back" and inner == Inner(path_s=None, side=0, dominant=-1)
    assert speed == pytest.approx(-CREEP)  # a new leg starts at creep, in reverse
    assert out.memory.leg == 1 and out.memory.speed == pytest.approx(CREEP)
    poi = mv.reference_point(state.marv, -1, geom)
    back = man.legs[1]
    s = back.path.closest(*poi, None).s
    assert out.path_s == pytest.approx(2.0 + back.progress(s))
    # 0.26 m short: still the first leg
    laws = Laws()
    memory = mv.ManeuverMemory(0, 0.01, Inner(path_s=1.74), u0=0.01)
    out = mv.drive(marv_at(1.74, 0.0, 0.0), memory, cfg_for(man, design=wide),
                   laws.make("back"), laws.make("fwd"))
    assert laws.calls[0][0] == "fwd" and out.memory.leg == 0


def test_drive_on_the_last_leg_brakes_to_the_end_not_to_the_switch_distance():
    man = mv.Maneuver((mv.line_segment((0, 0), (6, 0), mv.FORWARD),))
    laws = Laws()
    last, d = 0.03, 0.012
    memory = mv.ManeuverMemory(0, last, Inner(path_s=6 - d), u0=last)
    out = mv.drive(marv_at(6 - d, 0.0, 0.0), memory, cfg_for(man), laws.make("back"),
                   laws.make("fwd"))
    want = math.sqrt(CREEP ** 2 + 2 * D.acceleration * (d - last * T))
    assert out.memory.speed == pytest.approx(want)
    assert out.memory.u0 == pytest.approx(want)


def test_drive_holds_the_tractor_ramp_when_u0ref_would_jump():
    man = mv.Maneuver((mv.line_segment((0, 0), (6, 0), mv.FORWARD),))
    laws = Laws(gain=3.0)  # the chain triples the path speed on the way to the tractor
    memory = mv.ManeuverMemory(0, 0.0, Inner(path_s=1.0), u0=0.0)
    out = mv.drive(marv_at(1.0, 0.0, 0.0), memory, cfg_for(man), laws.make("back"),
                   laws.make("fwd"))
    step = D.acceleration * T
    # the profile's v_c would give u0 = 3 v_c = 1.5 step: held to one step
    assert out.tractor_kinematic_ref[0] == pytest.approx(step, rel=1e-9)
    assert out.memory.speed == pytest.approx(step / 3.0, rel=1e-9)
    assert out.memory.u0 == pytest.approx(step, rel=1e-9)


# --- the tractor ramp itself --------------------------------------------------------------

def ramp(gain, v, u0_last, step, sign, cruise):
    calls = []

    def run(speed):
        calls.append(speed)
        return Out(0.0, None, (sign * gain * speed, 0.0))
    out, m = mv._ramp_tractor(run(v), v, u0_last, step, sign, cruise, run)
    return out, m, calls[1:]


def test_ramp_keeps_the_law_output_when_u0ref_is_within_one_step():
    out, m, calls = ramp(1.0, 0.03, 0.025, 0.005, 1, 0.2)
    assert m == 0.03 and calls == [] and out.tractor_kinematic_ref[0] == pytest.approx(0.03)
    out, m, calls = ramp(1.0, 0.03, -0.025, 0.005, -1, 0.2)  # reverse: u0 = -0.03 from -0.025
    assert m == 0.03 and calls == []


@pytest.mark.parametrize("sign", [1, -1])
def test_ramp_bisects_down_to_the_speed_whose_u0ref_is_one_step_on(sign):
    out, m, calls = ramp(4.0, 0.03, sign * 0.02, 0.005, sign, 0.2)
    assert sign * out.tractor_kinematic_ref[0] == pytest.approx(0.025, rel=1e-9)
    assert sign * out.tractor_kinematic_ref[0] <= 0.025
    assert m == pytest.approx(0.025 / 4.0, rel=1e-9) and len(calls) == 40
    assert all(0.0 < c < 0.03 for c in calls)


@pytest.mark.parametrize("sign", [1, -1])
def test_ramp_bisects_up_when_u0ref_lags_more_than_one_step(sign):
    # gain 0.5: the profile's 0.03 gives u0 0.015, but 0.025 is the least from 0.03
    out, m, calls = ramp(0.5, 0.03, sign * 0.03, 0.005, sign, 0.2)
    assert m == pytest.approx(0.05, rel=1e-9)
    assert sign * out.tractor_kinematic_ref[0] == pytest.approx(0.025, rel=1e-9)
    assert all(0.03 <= c <= 0.2 for c in calls)


def test_ramp_creeps_while_the_tractor_still_runs_the_old_way():
    # reverse leg, tractor still forward at 0.02 > one step 0.005: target 0.015 the old way
    out, m, calls = ramp(1.0, 0.03, 0.02, 0.005, -1, 0.2)
    assert m == pytest.approx(0.03e-9) and calls == [m]
    # exactly one step the old way: target 0 -> creep too
    out, m, calls = ramp(1.0, 0.03, 0.005, 0.005, -1, 0.2)
    assert m == pytest.approx(0.03e-9) and calls == [m]


def test_ramp_falls_back_to_creep_when_no_speed_keeps_u0ref_under_the_target():
    calls = []

    def run(speed):  # a law whose u0 never drops under 0.01
        calls.append(speed)
        return Out(0.0, None, (0.01 + speed, 0.0))
    out, m = mv._ramp_tractor(run(0.03), 0.03, 0.0, 0.005, 1, 0.2, run)
    assert m == pytest.approx(0.03e-9) and calls[-1] == m and out.tractor_kinematic_ref[0] == \
        pytest.approx(0.01 + m)


# --- direction, reference element, the end -----------------------------------------------

def test_direction_and_reference_point():
    man = two_legs()
    line = paths.polyline_path(np.array([(0, 0), (1, 0)]))
    assert mv.direction(man, 1.0, -0.3) == 1 and mv.direction(man, 2.5, 0.3) == -1
    assert [mv.direction(line, 0.0, v) for v in (0.3, 0.5, 1.5, 0.0, -0.3)] == [1, 1, 1, -1, -1]
    geom = ControllerParams().geometry
    m = marv_at(1.0, 2.0, 0.0).marv
    assert mv.reference_point(m, 1, geom) == (1.0, 2.0)
    x, y = mv.reference_point(m, -1, geom)
    assert y == pytest.approx(2.0) and x < 1.0


def test_end_progress_per_kind_of_path():
    line = paths.polyline_path(np.array([(0, 0), (2, 0)]))
    ring = paths.polyline_path(np.array([(0, 0), (1, 0), (1, 1)]), closed=True)
    assert mv.end_progress(line, 0.3) == pytest.approx(2.0)
    assert mv.end_progress(line, 0.5) == pytest.approx(2.0)
    assert mv.end_progress(line, 1.5) == pytest.approx(2.0)
    assert mv.end_progress(line, -0.3) == 0.0 and mv.end_progress(line, 0.0) == 0.0
    assert mv.end_progress(ring, 0.3) is None
    assert mv.end_progress(SimpleNamespace(closed=False, length=math.inf), 0.3) is None
    assert mv.end_progress(two_legs(), -0.3) == pytest.approx(5.0)


def test_short_of_end_counts_only_the_last_leg():
    man = two_legs()  # last leg 2..5
    tol = paths.END_TOLERANCE
    s = np.array([0.0, 1.99, 2.0, 4.0, 5.0 - 2 * tol, 5.0 - tol, 5.0, 6.0])
    assert mv.short_of_end(man, s, 0.1).tolist() == \
        [False, False, True, True, True, False, False, True]
    assert mv.short_of_end(man, 1.0, 0.1) is np.False_ or not mv.short_of_end(man, 1.0, 0.1)
    three = mv.Maneuver((*man.segments, mv.line_segment((2, 3), (4, 3), mv.FORWARD)))
    # Legs 0..2, 2..5 and 5..7: the middle leg is not the last one.
    assert mv.short_of_end(three, np.array([3.0, 5.0, 6.0]), 0.1).tolist() == [False, True, True]
    line = paths.polyline_path(np.array([(0, 0), (2, 0)]))
    assert mv.short_of_end(line, np.array([0.0, 1.0, 2.0]), 0.1).tolist() == [True, True, False]
    assert mv.short_of_end(line, np.array([0.0, 1.0, 2.0]), -0.1).tolist() == \
        [False, True, True]


def test_short_of_end_on_a_path_without_an_end_is_false_in_the_shape_of_s():
    ring = paths.polyline_path(np.array([(0, 0), (1, 0), (1, 1)]), closed=True)
    got = mv.short_of_end(ring, np.array([[0.0, 1.0, 2.0]]), 0.1)
    assert got.dtype == bool and got.shape == (1, 3) and not got.any()
    assert mv.short_of_end(ring, 0.5, 0.1) is False


def test_end_arrivals_need_the_element_to_drive_there_on_the_last_leg():
    man = two_legs()
    tol = paths.END_TOLERANCE
    # jumping onto the end from the first leg is no arrival; driving there on the last is
    got = mv.end_arrivals(man, [1.9, 5.0, 4.9, 5.0 - tol, 5.0, 4.0, 5.0 - 0.5 * tol], 0.1)
    assert got.dtype == bool
    assert got.tolist() == [False, False, False, True, False, False, True]
    assert mv.end_arrivals(man, [5.0], 0.1).tolist() == [False]
    assert mv.end_arrivals(man, [4.0, 5.0], 0.1).tolist() == [False, True]
    ring = paths.polyline_path(np.array([(0, 0), (1, 0), (1, 1)]), closed=True)
    assert mv.end_arrivals(ring, [0.0, 0.5, 0.0], 0.1).tolist() == [False] * 3


# --- boundaries the tests above leave open ------------------------------------------------

def test_a_direction_change_after_two_segments_starts_a_new_leg():
    man = mv.Maneuver((seg([(0, 0), (1, 0)], mv.FORWARD), seg([(1, 0), (2, 0)], mv.FORWARD),
                       seg([(2, 0), (2, 1)], mv.BACKWARD)))
    assert [(leg.sign, leg.start, leg.length) for leg in man.legs] == \
        [(1, 0.0, pytest.approx(2.0)), (-1, pytest.approx(2.0), pytest.approx(1.0))]


def test_samples_closer_than_a_nanometre_are_merged():
    man = mv.Maneuver((seg([(0, 0), (1e-9, 0), (1, 0)], mv.FORWARD),))
    assert len(man.legs[0].path.xy) == 2


def test_drive_measures_the_distance_left_near_the_hint():
    man = u_turn()  # the tractor is 0.1 m from the outbound stretch, 0.2 m from the return
    laws = Laws()
    memory = mv.ManeuverMemory(0, 0.06, Inner(path_s=8.25), u0=0.06)
    out = mv.drive(marv_at(0.05, 0.1, math.pi), memory, cfg_for(man), laws.make("back"),
                   laws.make("fwd"))
    # 0.05 m left on the return stretch: brakes (not 8.25 m left: it would speed up)
    want = math.sqrt(CREEP ** 2 + 2 * D.acceleration * (0.05 - D.switch_distance - 0.06 * T))
    assert out.memory.speed == pytest.approx(want, rel=1e-6) and want < 0.06


def test_at_cruise_the_law_output_is_taken_as_it_is():
    man = mv.Maneuver((mv.line_segment((0, 0), (6, 0), mv.FORWARD),))
    laws = Laws(gain=3.0)
    memory = mv.ManeuverMemory(0, 0.1, Inner(path_s=2.0), u0=0.0)
    out = mv.drive(marv_at(2.0, 0.0, 0.0), memory, cfg_for(man), laws.make("back"),
                   laws.make("fwd"))
    assert len(laws.calls) == 1 and out.tractor_kinematic_ref[0] == pytest.approx(0.3)
    assert out.memory.speed == pytest.approx(0.1)


@pytest.mark.parametrize(("level", "kept"), [(0.5, False), (2.0, True)])
def test_ramp_keeps_u0ref_within_1e_12_relative_of_the_allowed(level, kept):
    step = 0.005
    u0_last = level - step
    target = u0_last + step
    v = target + 1.5e-12  # 1.5e-12 over: relative 3e-12 at 0.5 m/s, 0.75e-12 at 2 m/s
    out, m, calls = ramp(1.0, v, u0_last, step, 1, 3.0)
    assert (m == v) is kept and (calls == []) is kept


def test_ramp_up_keeps_the_profile_speed_when_every_faster_one_overshoots():
    def run(speed):  # u0 0.01 at the profile's 0.03, 1 m/s at any faster speed
        return Out(0.0, None, (0.01 if speed <= 0.03 else 1.0, 0.0))
    out, m = mv._ramp_tractor(run(0.03), 0.03, 0.02, 0.005, 1, 0.2, run)
    assert m == 0.03 and out.tractor_kinematic_ref[0] == 0.01


def test_ramp_down_accepts_a_speed_whose_u0ref_is_exactly_the_allowed():
    u0_last, step = 0.02, 0.005

    def run(speed):  # u0 exactly one step on below the profile's 0.03, over it at 0.03
        return Out(0.0, None, (u0_last + step if speed < 0.03 else 0.05, 0.0))
    out, m = mv._ramp_tractor(run(0.03), 0.03, u0_last, step, 1, 0.2, run)
    assert m == pytest.approx(0.03, rel=1e-9) and m < 0.03


def test_the_end_tolerance_itself_counts_as_at_the_end():
    line = paths.polyline_path(np.array([(0, 0), (2, 0)]))
    tol = paths.END_TOLERANCE  # reversing: the end is 0, so |s - end| is exactly tol
    assert mv.short_of_end(line, np.array([tol, 2 * tol]), -0.1).tolist() == [False, True]
    assert mv.end_arrivals(line, [0.5, tol], -0.1).tolist() == [False, True]


def test_drive_lets_the_ramp_go_faster_than_the_profile_up_to_cruise_when_u0ref_lags():
    man = mv.Maneuver((mv.line_segment((0, 0), (6, 0), mv.FORWARD),))
    laws = Laws(gain=0.5)  # the chain halves the path speed on the way to the tractor
    memory = mv.ManeuverMemory(0, 0.03, Inner(path_s=2.0), u0=0.03)
    out = mv.drive(marv_at(2.0, 0.0, 0.0), memory, cfg_for(man), laws.make("back"),
                   laws.make("fwd"))
    # the profile's 0.035 gives u0 0.0175; u0 may only drop one step, to 0.025: |v| 0.05
    assert out.memory.speed == pytest.approx(0.05, rel=1e-9)
    assert out.memory.u0 == pytest.approx(0.025, rel=1e-9)
    assert all(0.035 <= c[2] <= 0.1 for c in laws.calls[1:])
