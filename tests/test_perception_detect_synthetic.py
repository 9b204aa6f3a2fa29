"""The detector on synthetic frames: discs of the obstacles' colour painted at known pixels.

A level camera looking straight down maps pixels to the plane of the tops by
an affine map, so a disc painted in pixels is a disc there: its centre, radius
and pixel count are known exactly, with no rendering. These tests pin the
thresholds at their edges and the back-projection of what is found.
"""

import math

import numpy as np
import pytest

from marv_mujoco.controllers import chain
from marv_mujoco.controllers.params import MarvGeometry
from marv_mujoco.models import robots
from marv_mujoco.perception.camera import CameraPose, Intrinsics, footprint, project, to_plane
from marv_mujoco.perception.detect import Reason, SelfMask, body_parts, colour_mask, detect
from marv_mujoco.scenario.perception import PerceptionSpec

W, H = 160, 120
INTR = Intrinsics(W, H, math.radians(60.0))
SPEC = PerceptionSpec(enabled=True, smoothing=1)
# 1.35 m above the tops (0.35 m): one pixel is 1.35 / f m there.
POSE = CameraPose((0.4, -0.3, 1.7), 0.0)
FP = footprint(INTR, POSE, SPEC.obstacle_height)
RED = (217, 64, 51)  # the obstacles' colour, 0.85 0.25 0.2
GREY = (120, 118, 112)  # the floor: saturation below 0.1


def _frame():
    img = np.empty((H, W, 3), np.uint8)
    img[:] = GREY
    return img


def _disc_mask(col, row, radius):
    """Pixels whose centres lie within `radius` px of (col, row)."""
    rr, cc = np.mgrid[0:H, 0:W]
    return (cc + 0.5 - col) ** 2 + (rr + 0.5 - row) ** 2 <= radius**2


def _world(col, row):
    return to_plane(INTR, POSE, np.array([col]), np.array([row]), SPEC.obstacle_height)[0]


def _paint(mask, img=None):
    img = _frame() if img is None else img
    img[mask] = RED
    return img


def test_a_disc_is_found_at_its_centre_with_its_radius_size_and_scale():
    mask = _disc_mask(60.0, 50.0, 9.0)
    res = detect(_paint(mask), INTR, POSE, SPEC)
    (d,) = res.detections
    assert res.rejections == ()
    x, y = _world(60.0, 50.0)
    assert math.hypot(d.x - x, d.y - y) < 0.05 * FP
    # The rim pixels' centres lie about half a pixel inside the edge; the fit adds it back.
    assert abs(d.radius - 9.0 * FP) < 0.2 * FP
    assert d.pixels == np.count_nonzero(mask)
    assert d.sigma == FP


def test_a_disc_beneath_the_camera_is_found_too():
    # At the nadir there is no wall in view and no direction away from it.
    mask = _disc_mask(W / 2, H / 2, 8.0)
    (d,) = detect(_paint(mask), INTR, POSE, SPEC).detections
    assert math.hypot(d.x - POSE.position[0], d.y - POSE.position[1]) < 0.15 * FP
    assert abs(d.radius - 8.0 * FP) < 0.2 * FP


@pytest.mark.parametrize("direction", [(1, 0), (0, 1), (-1, -1)])
def test_the_wall_towards_the_nadir_does_not_move_the_fitted_top(direction):
    # An obstacle off nadir shows its wall on the nadir side of its top: a band from
    # the top disc towards the image centre. The fit uses the far rim only.
    u = np.array(direction, float) / math.hypot(*direction)
    top = np.array([W / 2, H / 2]) + 38.0 * u
    mask = _disc_mask(*top, 10.0)
    for t in np.linspace(0.0, 6.0, 13):
        mask |= _disc_mask(*(top - t * u), 10.0)
    (d,) = detect(_paint(mask), INTR, POSE, SPEC).detections
    x, y = _world(*top)
    assert math.hypot(d.x - x, d.y - y) < 0.3 * FP
    assert abs(d.radius - 10.0 * FP) < 0.4 * FP


def test_blobs_come_in_the_order_of_their_first_pixel_with_the_rejections_apart():
    small = _disc_mask(120.0, 20.0, 1.2)  # 4 px: too small
    img = _paint(_disc_mask(40.0, 80.0, 8.0) | _disc_mask(100.0, 40.0, 6.0) | small)
    res = detect(img, INTR, POSE, SPEC)
    got = [(round((d.x - POSE.position[0]) / FP), round((POSE.position[1] - d.y) / FP))
           for d in res.detections]
    assert got == [(100 - W // 2, 40 - H // 2), (40 - W // 2, 80 - H // 2)]
    (j,) = res.rejections
    assert j.reason == Reason.SIZE and j.pixels == np.count_nonzero(small) == 4
    # A rejection is placed at its pixels' mean on the plane of the tops.
    rr, cc = np.nonzero(small)
    want = to_plane(INTR, POSE, cc + 0.5, rr + 0.5, SPEC.obstacle_height).mean(axis=0)
    assert (j.x, j.y) == pytest.approx(tuple(want), abs=1e-12)


def _square(top, left, size=12):
    mask = np.zeros((H, W), bool)
    mask[top:top + size, left:left + size] = True
    return mask


@pytest.mark.parametrize("side", ["top", "left", "bottom", "right"])
def test_a_blob_at_the_border_is_rejected_and_one_pixel_further_in_is_kept(side):
    b, s = SPEC.border, 12
    at = {"top": (b - 1, 70), "left": (50, b - 1), "bottom": (H - b - s + 1, 70),
          "right": (50, W - b - s + 1)}[side]
    inside = {"top": (b, 70), "left": (50, b), "bottom": (H - b - s, 70),
              "right": (50, W - b - s)}[side]
    loose = PerceptionSpec(enabled=True, smoothing=1, roundness=1.0)  # the square is not round
    cut = detect(_paint(_square(*at, s)), INTR, POSE, loose)
    assert [j.reason for j in cut.rejections] == [Reason.BORDER] and cut.detections == ()
    kept = detect(_paint(_square(*inside, s)), INTR, POSE, loose)
    assert kept.rejections == () and len(kept.detections) == 1


def test_a_square_patch_is_rejected_as_not_round():
    res = detect(_paint(_square(40, 60, 16)), INTR, POSE, SPEC)
    assert [j.reason for j in res.rejections] == [Reason.SHAPE] and res.detections == ()


def test_the_radius_limits_hold_at_their_edges():
    img = _paint(_disc_mask(60.0, 50.0, 9.0))
    (d,) = detect(img, INTR, POSE, SPEC).detections
    for lo, hi, found in ((d.radius, 1.0, True), (0.01, d.radius, True),
                          (math.nextafter(d.radius, 1.0), 1.0, False),
                          (0.01, math.nextafter(d.radius, 0.0), False)):
        spec = PerceptionSpec(enabled=True, smoothing=1, min_radius=lo, max_radius=hi)
        res = detect(img, INTR, POSE, spec)
        assert len(res.detections) == found
        assert [j.reason for j in res.rejections] == ([] if found else [Reason.SIZE])


def test_a_blob_needs_a_quarter_of_the_smallest_discs_area():
    # A thin ring is as wide as a disc but has few pixels: the pixel count alone decides.
    ring = _disc_mask(60.0, 50.0, 10.5) & ~_disc_mask(60.0, 50.0, 9.5)
    n = np.count_nonzero(ring)
    assert n == 56
    for least, found in ((n, True), (n + 1, False)):
        # min_radius such that int(pi / 4 * (min_radius / FP)^2) is `least`; the ring's
        # fitted radius (10.4 px) is above it either way.
        spec = PerceptionSpec(enabled=True, smoothing=1, roundness=1.0,
                              min_radius=math.sqrt(4 * least / math.pi) * FP * (1 + 1e-6))
        res = detect(_paint(ring), INTR, POSE, spec)
        assert len(res.detections) == found
        assert [j.reason for j in res.rejections] == ([] if found else [Reason.SIZE])


def test_six_pixels_are_enough_to_fit_however_small_the_least_radius():
    tiny = PerceptionSpec(enabled=True, smoothing=1, min_radius=1e-6, roundness=1.0)
    six = np.zeros((H, W), bool)
    six[20:22, 80:83] = True  # 2 x 3 px above the nadir: all six on the far rim
    (d,) = detect(_paint(six), INTR, POSE, tiny).detections
    assert d.pixels == 6
    five = np.zeros((H, W), bool)
    five[20:21, 78:83] = True
    assert [j.reason for j in detect(_paint(five), INTR, POSE, tiny).rejections] == [Reason.SIZE]


def _colour(*pixels, **kw):
    spec = PerceptionSpec(enabled=True, **kw)
    return colour_mask(np.array([pixels], np.uint8), spec)[0].tolist()


def test_the_colour_thresholds_hold_at_their_edges():
    # Value: the largest channel at least 255 * min_value (0.2: 51 levels).
    assert _colour((51, 0, 0), (50, 0, 0), hue=0.0, min_value=0.2) == [True, False]
    # Saturation: (max - min) at least min_saturation * max.
    assert _colour((200, 100, 100), (200, 101, 101), hue=0.0, min_saturation=0.5) == [True, False]
    # Black passes a zero value and saturation threshold, but has no colour.
    assert _colour((0, 0, 0), (1, 0, 0), hue=0.0, min_value=0.0, min_saturation=0.0) \
        == [False, True]


def test_the_hue_is_an_angle_compared_across_its_wrap():
    # Pure red has hue 0, (255, 0, 64) hue -0.264 rad, (255, 64, 0) +0.264 rad, (255, 255, 0) 1.047.
    px = ((255, 0, 0), (255, 0, 64), (255, 64, 0), (255, 255, 0))
    assert _colour(*px, hue=0.0, hue_tolerance=0.3) == [True, True, True, False]
    assert _colour(*px, hue=0.0, hue_tolerance=0.25) == [True, False, False, False]
    assert _colour(*px, hue=2 * math.pi, hue_tolerance=0.3) == [True, True, True, False]
    assert _colour(*px, hue=1.047, hue_tolerance=0.05) == [False, False, False, True]
    # Every channel counts: green (hue 2 pi / 3) and blue (4 pi / 3).
    assert _colour((0, 200, 0), (0, 0, 200), hue=2 * math.pi / 3) == [True, False]
    assert _colour((0, 200, 0), (0, 0, 200), hue=4 * math.pi / 3) == [False, True]
    # A hue exactly at the tolerance is kept (red's hue is 0, its distance 0.25 exactly).
    assert _colour((255, 0, 0), hue=0.25, hue_tolerance=0.25) == [True]


def test_smoothing_averages_an_isolated_pixel_away_and_keeps_a_disc():
    img = _paint(_disc_mask(60.0, 50.0, 9.0))
    img[20, 120] = RED  # one pixel of sensor noise
    bare = detect(img, INTR, POSE, SPEC)
    assert len(bare.detections) == 1 and [j.pixels for j in bare.rejections] == [1]
    for width in (2, 3):
        res = detect(img, INTR, POSE, PerceptionSpec(enabled=True, smoothing=width))
        assert res.rejections == () and len(res.detections) == 1
        x, y = _world(60.0, 50.0)  # an even width shifts the image by half a pixel
        assert math.hypot(res.detections[0].x - x, res.detections[0].y - y) < 0.75 * FP


def test_a_blob_next_to_the_masked_bodies_is_rejected_and_the_mask_reads_pixel_centres():
    mask = _disc_mask(60.0, 50.0, 8.0)
    img = _paint(mask)
    asked = []

    def body(cols, rows, edge):
        asked.append((np.asarray(cols), np.asarray(rows)))
        return cols < edge  # the bodies: every pixel left of column `edge`

    left = int(np.nonzero(mask.any(axis=0))[0][0])  # the disc's first column
    # Bodies ending two columns short of the disc: their dilation does not reach it.
    res = detect(img, INTR, POSE, SPEC, lambda c, r: body(c, r, left - 1.0))
    assert len(res.detections) == 1 and res.rejections == ()
    # Asked about the colour pixels and their 8 neighbours, at their centres.
    cols, rows = asked[-1]
    ring = np.zeros((H, W), bool)
    ring[(rows - 0.5).astype(int), (cols - 0.5).astype(int)] = True
    grown = mask.copy()
    grown[1:, :] |= mask[:-1, :]
    grown[:-1, :] |= mask[1:, :]
    grown[:, 1:] |= grown[:, :-1].copy()
    grown[:, :-1] |= grown[:, 1:].copy()
    assert (ring == grown).all() and np.all(cols % 1 == 0.5) and np.all(rows % 1 == 0.5)
    # Bodies ending one column short (at the centre of the column before the disc's).
    res = detect(img, INTR, POSE, SPEC, lambda c, r: body(c, r, left))
    assert res.detections == () and [j.reason for j in res.rejections] == [Reason.SELF]
    # Masked pixels are not the obstacle's: the rest of the disc is rejected, smaller.
    res = detect(img, INTR, POSE, SPEC, lambda c, r: body(c, r, 60.0))
    (j,) = res.rejections
    assert j.reason == Reason.SELF and j.pixels == np.count_nonzero(mask[:, 60:])


def test_an_empty_frame_never_asks_the_mask():
    def body(cols, rows):
        raise AssertionError("asked")

    assert detect(_frame(), INTR, POSE, SPEC, body) == detect(_frame(), INTR, POSE, SPEC)


def test_smoothing_repeats_the_edge_pixels_beyond_the_image():
    # A one-pixel stripe on the left edge: with the edge repeated (3 of 5 columns of
    # the stripe's colour) it keeps the obstacles' colour and is seen, cut off; were
    # the image mirrored beyond its edge (2 of 5) it would not be.
    img = _frame()
    img[40:60, 0] = RED
    res = detect(img, INTR, POSE, PerceptionSpec(enabled=True, smoothing=5))
    assert [j.reason for j in res.rejections] == [Reason.BORDER] and res.detections == ()


def test_beneath_the_camera_the_fit_takes_the_rim_on_the_plus_x_side():
    # No wall is in view at the nadir, and no direction away from it: the rim beyond
    # the middle along image +x is fitted, so a bump on the -x side does not move it.
    mask = _disc_mask(W / 2, H / 2, 9.0)
    mask[H // 2 - 2:H // 2 + 2, W // 2 - 13:W // 2] = True
    (d,) = detect(_paint(mask), INTR, POSE, PerceptionSpec(enabled=True, smoothing=1,
                                                           roundness=1.0)).detections
    assert math.hypot(d.x - POSE.position[0], d.y - POSE.position[1]) < 0.15 * FP
    assert abs(d.radius - 9.0 * FP) < 0.2 * FP
    # A disc of 3 px half a pixel off the nadir: its +x half holds enough rim to fit.
    small = _disc_mask(W / 2 + 0.5, H / 2 + 0.5, 3.0)
    (d,) = detect(_paint(small), INTR, POSE, PerceptionSpec(enabled=True, smoothing=1,
                                                            roundness=1.0)).detections
    assert d.pixels == np.count_nonzero(small) == 29


def test_a_blob_touching_the_masked_bodies_only_at_a_corner_is_rejected():
    # The bodies: the quadrant up and left of pixel (40, 60); the square starts at that
    # pixel, diagonal to the quadrant's corner pixel (39, 59).
    img = _paint(_square(40, 60))
    loose = PerceptionSpec(enabled=True, smoothing=1, roundness=1.0)
    res = detect(img, INTR, POSE, loose, lambda c, r: (c < 60) & (r < 40))
    assert res.detections == () and [j.reason for j in res.rejections] == [Reason.SELF]
    res = detect(img, INTR, POSE, loose, lambda c, r: (c < 59) & (r < 40))
    assert len(res.detections) == 1


def test_every_blob_of_a_frame_is_judged_whatever_came_before():
    # In the order of their first pixels: cut off, on the bodies (the columns from
    # 147), too few far rim pixels to fit, too large, not round, an obstacle.
    spec = PerceptionSpec(enabled=True, smoothing=1, min_radius=0.01, max_radius=0.15)
    mask = _square(0, 10, 6) | _square(10, 140, 8)
    mask[50:52, 60:63] = True  # 2 x 3 px up and left of the nadir
    mask |= _disc_mask(30.0, 75.0, 18.0) | _square(62, 100, 14) | _disc_mask(120.0, 100.0, 6.0)
    res = detect(_paint(mask), INTR, POSE, spec, lambda c, r: c > 147)
    assert [j.reason for j in res.rejections] == [Reason.BORDER, Reason.SELF, Reason.SIZE,
                                                  Reason.SIZE, Reason.SHAPE]
    assert [j.pixels for j in res.rejections][2] == 6
    (d,) = res.detections
    x, y = _world(120.0, 100.0)
    assert math.hypot(d.x - x, d.y - y) < 0.2 * FP


GEOM = MarvGeometry()
PSI = np.array([0.4, 0.25, 0.1])  # a bent chain: each element has its own frame
MARGIN = 0.03


def _body():
    mask = SelfMask(INTR, body_parts(GEOM), MARGIN)
    return mask, mask.pose(1.0, -0.5, PSI, GEOM)


def _in_frame(element, along, across):
    """World x, y of a point in an element's frame (about its axle midpoint)."""
    a = chain.axle_positions(1.0, -0.5, PSI, GEOM)[element]
    c, s = math.cos(PSI[element]), math.sin(PSI[element])
    return a[0] + along * c - across * s, a[1] + along * s + across * c


def _masked_from(camera_xy, point, mask, body, z=2.0):
    pose = CameraPose((*camera_xy, z), 0.7)
    col, row, _ = project(INTR, pose, np.array([[*point, 0.0]]))
    return bool(mask.masked(pose, body, col, row)[0])


def test_the_mask_is_each_part_inflated_by_the_margin_seen_straight_down():
    mask, body = _body()
    e = 1e-4
    cases = [  # (element, along, across, masked): just inside and just outside an edge
        (0, 0.0, 0.2625 + MARGIN - e, True), (0, 0.0, 0.2625 + MARGIN + e, False),
        (0, 0.0, -0.2625 - MARGIN - e, False),  # the wheels' sides
        (0, 0.1825 + MARGIN - e, 0.1, True), (0, 0.1825 + MARGIN + e, 0.1, False),  # the front
        (0, -0.2725 - MARGIN + e, 0.1, True), (0, -0.2725 - MARGIN - e, 0.1, False),  # rear
        (1, 0.0, 0.225 + MARGIN - e, True), (1, 0.0, 0.225 + MARGIN + e, False),
        (2, 0.0, -0.225 - MARGIN + e, True), (2, 0.0, -0.225 - MARGIN - e, False),
        (2, 0.3, 0.01 + MARGIN - e, True), (2, 0.3, 0.01 + MARGIN + e, False),  # the bar
        (2, 0.455 + MARGIN - e, 0.3, False),  # beside the front hitch, off the bar
    ]
    assert body_parts(GEOM)[:2] == ((0, -0.2725, 0.1825, 0.13, 0.243),
                                    (0, -0.0975, 0.0975, 0.2625, 0.243))
    got = [_masked_from(p, p, mask, body)
           for p in (_in_frame(k, a, c) for k, a, c, _ in cases)]  # the camera right above
    assert got == [m for *_, m in cases]


def test_a_slanted_ray_is_masked_where_it_crosses_a_part_at_its_floor_middle_or_top():
    # The tractor is 0.243 m high (+ margin); the camera 2 m up, beside it. A floor
    # point beyond its far side is hidden when the ray to the camera crosses the
    # wheels' box (|across| <= 0.2925) at the floor, half the top, or the top.
    mask, body = _body()
    edge, top = 0.2625 + MARGIN, 0.243 + MARGIN
    for cam, gap, masked in ((6.0, 0.1, True),  # through the middle, over the box at its top
                             (0.5, 0.118, True),  # only at the top (inflated too)
                             (0.5, 0.2, False)):  # passes beyond the top
        point = -(edge + gap)
        across = [point + f * top / 2.0 * (cam - point) for f in (0.0, 0.5, 1.0)]
        assert [abs(a) <= edge for a in across] == {
            (6.0, 0.1): [False, True, False], (0.5, 0.118): [False, False, True],
            (0.5, 0.2): [False, False, False]}[(cam, gap)]
        got = _masked_from(_in_frame(0, 0.0, cam), _in_frame(0, 0.0, point), mask, body)
        assert got == masked, (cam, gap)
    # A floor point just inside the near side, the camera far beyond it: the ray leaves
    # the box before half its height, so only the floor catches it.
    point = edge - 0.01
    assert [abs(point + f * top / 2.0 * (6.0 - point)) <= edge for f in (0.0, 0.5, 1.0)] \
        == [True, False, False]
    assert _masked_from(_in_frame(0, 0.0, 6.0), _in_frame(0, 0.0, point), mask, body)


def test_the_mask_answers_each_pixel_of_a_call_on_its_own():
    mask, body = _body()
    pose = CameraPose((*_in_frame(1, 0.0, 0.0), 2.0), 0.7)
    points = [_in_frame(1, 0.0, 0.0), _in_frame(1, 0.0, 1.0), _in_frame(0, 0.0, 0.1),
              _in_frame(2, 0.0, -0.8)]
    col, row, _ = project(INTR, pose, np.array([[*p, 0.0] for p in points]))
    assert mask.masked(pose, body, col, row).tolist() == [True, False, True, False]


def test_the_parts_are_the_hull_and_each_trailers_bars_as_high_as_their_element():
    pio, tr = robots.pioneer(), robots.trailer()
    parts = body_parts(GEOM)
    hull = robots.chain_hull(2)
    assert parts[:len(hull)] == tuple((*h, pio.top if h[0] == 0 else tr.top) for h in hull)
    assert parts[len(hull):] == (
        (0, -GEOM.hitch_offsets[0], 0.0, tr.bar_radius, pio.top),
        (1, -GEOM.hitch_offsets[1], GEOM.trailer_lengths[0], tr.bar_radius, tr.top),
        (2, -GEOM.poi_offset, GEOM.trailer_lengths[1], tr.bar_radius, tr.top))
