"""Field of regard, critical point rule, free side, and waypoint sequencing with abort."""
import numpy as np
import pytest

from uav_fuzzy_nav import conflict as cf
from uav_fuzzy_nav import mission as ms
from uav_fuzzy_nav.perception import (critical_static_point, free_side, in_field_of_regard, scan_angles,
                                      scan_points, static_objects)
from uav_fuzzy_nav.profile import SensingConfig

SENS = SensingConfig()


def test_field_of_regard_is_270_deg_and_range_limited():
    rel = np.radians([0.0, 134.0, -134.0, 136.0, -150.0, 180.0])
    rng = np.array([9.9, 5.0, 5.0, 5.0, 5.0, 5.0])
    assert in_field_of_regard(rel, rng, SENS).tolist() == [True, True, True, False, False, False]
    assert not in_field_of_regard(np.array(0.0), np.array(10.1), SENS)
    a = scan_angles(SENS)
    assert len(a) == 271 and a[0] == pytest.approx(-np.radians(135)) and a[-1] == pytest.approx(np.radians(135))


def test_critical_point_prefers_the_nearest_return_ahead_of_the_beam():
    angles = np.radians(np.array([-120.0, -30.0, 0.0, 30.0, 120.0]))
    ranges = np.array([[1.0, 6.0, np.inf, 4.0, np.inf],     # behind-beam return nearer, but one is ahead
                       [2.0, np.inf, np.inf, np.inf, 3.0],  # nothing ahead: nearest behind
                       [np.inf] * 5])
    rng, brg, _ = critical_static_point(ranges, angles, np.radians(90.0))
    assert rng[0] == 4.0 and brg[0] == pytest.approx(np.radians(30))
    assert rng[1] == 2.0 and brg[1] == pytest.approx(np.radians(-120))
    assert np.isinf(rng[2])


def test_free_side_is_the_shorter_way_around():
    angles = np.radians(np.arange(-40.0, 41.0, 5.0))
    ranges = np.full((2, len(angles)), np.inf)
    ranges[0, 4:15] = 5.0   # obstacle from -20 to +30 deg: right edge is nearer -> pass right (cw)
    ranges[1, 2:13] = 5.0   # from -30 to +20 deg: pass left (acw)
    k = np.array([8, 8])
    side = free_side(ranges, angles, k)
    assert side.tolist() == [cf.CW, cf.ACW]
    sym = np.full((1, len(angles)), np.inf)
    sym[0, 4:13] = 5.0  # symmetric: a tie (0), which the guidance breaks toward the waypoint
    assert free_side(sym, angles, np.array([8]))[0] == 0


def test_static_objects_are_the_nearest_beam_of_each_run():
    angles = np.radians(np.arange(-40.0, 41.0, 5.0))
    ranges = np.full((1, len(angles)), np.inf)
    ranges[0, 1:4] = [5.0, 4.0, 5.0]
    ranges[0, 10:13] = [3.0, 3.1, 8.0]  # a range jump splits the second run
    assert static_objects(ranges, angles)[0].tolist() == [2, 10, 12]


def test_scan_points_are_world_frame():
    pts = scan_points(np.array([[1.0, 2.0]]), np.array([np.pi / 2]), np.array([0.0, -np.pi / 2]),
                      np.array([[3.0, np.inf]]))
    assert pts[0, 0] == pytest.approx([1.0, 5.0])
    assert np.isnan(pts[0, 1]).all()


def test_mission_reaches_and_aborts_in_order():
    m = ms.MissionState.start(np.array([[10.0, 0.0], [20.0, 0.0], [30.0, 0.0]]), batch=2)
    no_obstacles = np.full((2, 3, 2), np.nan)
    m, reached, aborted = ms.advance(m, np.array([[9.5, 0.0], [0.0, 0.0]]), no_obstacles, 1.0, 2.5)
    assert reached.tolist() == [True, False] and m.active.tolist() == [1, 0]
    # an obstacle point 1 m from WP2 aborts it for vehicle 0
    pts = no_obstacles.copy()
    pts[0, 0] = [20.0, 1.0]
    m, reached, aborted = ms.advance(m, np.array([[12.0, 0.0], [0.0, 0.0]]), pts, 1.0, 2.5)
    assert aborted.tolist() == [True, False] and m.status[0].tolist() == [ms.REACHED, ms.ABORTED, ms.PENDING]
    m, _, _ = ms.advance(m, np.array([[30.0, 0.5], [0.0, 0.0]]), no_obstacles, 1.0, 2.5)
    assert m.done.tolist() == [True, False]
    with pytest.raises(ValueError):
        ms.MissionState.start(np.zeros((0, 2)))


def test_remember_coasts_an_intruder_out_of_view_on_its_last_state_for_the_memory_time():
    from uav_fuzzy_nav.perception import IntruderMemory, remember
    mem = IntruderMemory.start(1, 3)
    p = np.array([[[5.0, 0.0], [0.0, 5.0], [9.0, 9.0]]])
    v = np.array([[[-1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]])
    mem, pe, ve, coast = remember(mem, 1.0, np.array([[True, True, False]]), p, v, 2.0)
    assert coast.tolist() == [[False, False, False]]  # in view, or never seen
    np.testing.assert_array_equal(pe, p)
    assert mem.t_s.tolist() == [[1.0, 1.0, -np.inf]]
    later = p + 10.0  # the truth moved on; the sensor no longer sees the first
    mem2, pe, ve, coast = remember(mem, 2.5, np.array([[False, True, False]]), later, v * 3, 2.0)
    assert coast.tolist() == [[True, False, False]]
    np.testing.assert_allclose(pe[0, 0], [5.0 - 1.5, 0.0])  # last seen at 1.0 s, coasted 1.5 s
    np.testing.assert_array_equal(ve[0, 0], v[0, 0])
    np.testing.assert_array_equal(pe[0, 1:], later[0, 1:])  # the others as given
    _, pe, _, coast = remember(mem2, 3.5, np.array([[False, True, False]]), later, v, 2.0)
    assert coast.tolist() == [[False, False, False]]  # 2.5 s > the 2 s memory
    np.testing.assert_array_equal(pe, later)


def test_stationary_points_sample_each_outline_its_ends_and_keep_the_nearest():
    from uav_fuzzy_nav.perception import stationary_points
    angles = np.radians(np.linspace(-135, 135, 271))
    with np.errstate(divide="ignore"):
        wall = np.where((np.abs(angles) < np.pi / 2) & (np.abs(5 * np.tan(angles)) <= 3), 5 / np.cos(angles), np.inf)
    p, valid = stationary_points(wall[None], angles, np.zeros((1, 2)), np.zeros(1), 1.0, 24)
    on = p[0][valid[0]]
    assert np.allclose(on[:, 0], 5.0)  # every point is on the wall
    ys = np.sort(on[:, 1])
    seen = 5 * np.tan(angles[np.isfinite(wall)])
    assert ys[0] == pytest.approx(seen.min()) and ys[-1] == pytest.approx(seen.max())  # both ends
    assert np.diff(ys).max() <= 1.0 + 0.1  # one per metre of outline (plus at most a beam's chord)
    assert 6 <= len(ys) <= 8
    # three slots: the wall's nearest return, then its two ends
    p3, v3 = stationary_points(wall[None], angles, np.zeros((1, 2)), np.zeros(1), 1.0, 3)
    assert v3.all() and sorted(np.round(p3[0, :, 1], 6)) == pytest.approx([seen.min(), 0.0, seen.max()], abs=0.1)
    # no return: no point, the slots at the vehicle
    p0, v0 = stationary_points(np.full((1, 271), np.inf), angles, np.array([[1.0, 2.0]]), np.zeros(1), 1.0, 4)
    assert not v0.any() and np.all(p0 == [1.0, 2.0])


def test_stationary_points_leave_no_obstacle_out_while_there_are_slots():
    """A corridor's walls fill the nearest slots by range; a post ahead still gets its nearest
    return and its ends (each obstacle's nearest first, then ends and corners, then the rest)."""
    from uav_fuzzy_nav.perception import stationary_points
    angles = np.radians(np.linspace(-135, 135, 271))
    d = np.stack([np.cos(angles), np.sin(angles)], -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        k_wall = np.where(np.abs(d[:, 1]) > 1e-9, 4.0 / np.abs(d[:, 1]), np.inf)  # walls y = +-4, x 0..12
        wall = np.where((k_wall * d[:, 0] >= 0) & (k_wall * d[:, 0] <= 12), k_wall, np.inf)
        k_post = np.where(d[:, 0] > 1e-9, 8.5 / d[:, 0], np.inf)  # the post's face x = 8.5, |y| <= 0.5
        post = np.where(np.abs(k_post * d[:, 1]) <= 0.5, k_post, np.inf)
    ranges = np.minimum(wall, post)
    ranges = np.where(ranges <= 10.0, ranges, np.inf)[None]
    p, valid = stationary_points(ranges, angles, np.zeros((1, 2)), np.zeros(1), 1.0, 24)
    on_post = (np.abs(p[0, :, 0] - 8.5) < 1e-6) & (np.abs(p[0, :, 1]) <= 0.5) & valid[0]
    assert on_post.sum() >= 3  # its nearest return and both ends
    # a corner that is neither the nearest return nor an end, between samples 5 m apart: an L of
    # walls y = 3 and x = 5 seen from inside; the corner (5, 3) is kept
    with np.errstate(divide="ignore", invalid="ignore"):
        k_top = np.where(d[:, 1] > 1e-9, 3.0 / d[:, 1], np.inf)
        top = np.where(k_top * d[:, 0] <= 5.0, k_top, np.inf)
        k_side = np.where(d[:, 0] > 1e-9, 5.0 / d[:, 0], np.inf)
        side = np.where((k_side * d[:, 1] <= 3.0) & (k_side * d[:, 1] >= -5.0), k_side, np.inf)
    el = np.minimum(top, side)
    el = np.where(el <= 10.0, el, np.inf)[None]
    p, valid = stationary_points(el, angles, np.zeros((1, 2)), np.zeros(1), 5.0, 24)
    kept = p[0][valid[0]]
    assert np.min(np.hypot(kept[:, 0] - 5.0, kept[:, 1] - 3.0)) < 0.1
    p, valid = stationary_points(el, angles, np.zeros((1, 2)), np.zeros(1), 5.0, 24, corner_deg=180.0)  # no corners
    kept = p[0][valid[0]]
    assert np.min(np.hypot(kept[:, 0] - 5.0, kept[:, 1] - 3.0)) > 0.5  # (so the check above can fail)
