"""The vertical half of the conflict rule (conflict.vertical_conflict): the cylinder test against a
brute-force time sweep, eq. 10 unchanged when co-altitude, and the same rule in the conflicts
rows, the alert levels and the bands (no ROS)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from uav_fuzzy_nav import alerting as al
from uav_fuzzy_nav import bands as bd
from uav_fuzzy_nav import conflict as cf
from uav_fuzzy_nav.detection_rows import F, conflict_table, with_alerts
from uav_fuzzy_nav.perception import relative_altitude, scan_angles
from uav_fuzzy_nav.profile import load_profile

AGILE = load_profile("agile")
G = AGILE.guidance
NO_SCAN = np.full(len(scan_angles(AGILE.sensing)), np.inf)
ANGLES = scan_angles(AGILE.sensing)


def _states(rng, n):
    """Random relative states: horizontal r, v_r; vertical dz, dvz (m, m/s)."""
    r = rng.uniform(-12, 12, (n, 2))
    v_r = rng.uniform(-3, 3, (n, 2))
    dz = rng.uniform(-30, 30, n)
    dvz = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(-4, 4, n))
    return r, v_r, dz, dvz


def test_the_cylinder_rule_matches_a_brute_force_sweep_of_time():
    """eq. 10 and "horizontal < d_m and |dz| < h_m at one t in [0, T]", swept at 1 ms, agree on
    every state not within a sweep step of a boundary."""
    rng = np.random.default_rng(7)
    r, v_r, dz, dvz = _states(rng, 3000)
    d_m, h_m, T = G.d_m_m, G.h_m_m, G.lookahead_s
    m = cf.conflict_metrics(np.zeros(2), v_r, r, np.zeros_like(r), d_m, T)  # v_u = v_r, v_a = 0
    got = m.conflict & cf.vertical_conflict(m.d_c_m, m.tau_s, np.linalg.norm(v_r, axis=1), dz, dvz, d_m, h_m, T)
    t = np.arange(0.0, T, 1e-3)
    horiz = np.linalg.norm(r[:, None, :] - v_r[:, None, :] * t[None, :, None], axis=2)  # the intruder seen from us
    vert = np.abs(dz[:, None] + dvz[:, None] * t[None, :])
    # robust where thresholds shrunk and grown by 2 cm (a 1 ms step moves < 6 mm) give the same answer
    lo = ((horiz < d_m - 0.02) & (vert < h_m - 0.02)).any(axis=1)
    hi = ((horiz < d_m + 0.02) & (vert < h_m + 0.02)).any(axis=1)
    decided = (lo == hi) & (np.abs(m.d_c_m - d_m) > 0.02) & (np.abs(m.tau_s - T) > 0.02)
    want = m.conflict & lo
    assert decided.sum() > 2500 and want[decided].sum() > 100  # enough states, enough conflicts among them
    assert (got[decided] == want[decided]).all(), np.flatnonzero(got[decided] != want[decided])[:5]
    # and the vertical rule removed conflicts eq. 10 alone would have called
    assert (m.conflict & ~got).sum() > 100


def test_co_altitude_leaves_eq_10_exactly_as_it_was():
    rng = np.random.default_rng(8)
    r, v_r, _, _ = _states(rng, 5000)
    m = cf.conflict_metrics(np.zeros(2), v_r, r, np.zeros_like(r), G.d_m_m, G.lookahead_s)
    zero = np.zeros(len(r))
    v = cf.vertical_conflict(m.d_c_m, m.tau_s, np.linalg.norm(v_r, axis=1), zero, zero, G.d_m_m, G.h_m_m,
                             G.lookahead_s)
    assert m.conflict.sum() > 200 and np.array_equal(m.conflict & v, m.conflict)


@pytest.mark.parametrize("dz, dvz, window", [
    (0.0, 0.0, (-math.inf, math.inf)), (5.0, 0.0, (-math.inf, math.inf)), (50.0, 0.0, (math.inf, -math.inf)),
    (50.0, -10.0, (4.0, 6.0)), (-50.0, 10.0, (4.0, 6.0)), (0.0, 2.0, (-5.0, 5.0))])
def test_vertical_window(dz, dvz, window):
    t_in, t_out = cf.vertical_window(np.array([dz]), np.array([dvz]), 10.0)
    assert (t_in[0], t_out[0]) == pytest.approx(window)


def _table(intruder, z=0.0, vz=0.0, own_velocity=(2.0, 0.0)):
    """One cycle of the detector core against one intruder row (8 columns or the planar 6)."""
    rows = np.atleast_2d(np.asarray(intruder, dtype=float))
    meta = np.column_stack([rows[:, 5], np.zeros(len(rows)), np.arange(len(rows))])
    det, table = conflict_table(np.zeros(2), np.array(own_velocity), 0.0, NO_SCAN, ANGLES, meta, rows, AGILE, z, vz)
    table, _ = with_alerts(table, al.AlertState(), 1.0, al.AlertVolumes.of_profile(AGILE), np.array(own_velocity))
    return table[table[:, F["kind"]] == 1]


HEAD_ON = [8.0, 0.2, -1.0, 0.0, 0.5, 3.0]


def test_an_intruder_100_m_above_raises_no_conflict_and_no_alert_and_one_at_our_level_does():
    level = _table(HEAD_ON + [0.0, 0.0])
    above = _table(HEAD_ON + [100.0, 0.0])
    planar = _table(HEAD_ON)  # no altitude column: unknown, read as co-altitude
    unknown = _table(HEAD_ON + [math.nan, 0.0], z=40.0)
    assert level[0, F["conflict"]] == 1 and level[0, F["alert"]] >= al.CORRECTIVE
    assert above[0, F["conflict"]] == 0 and above[0, F["alert"]] == al.NONE and above[0, F["dz"]] == 100.0
    np.testing.assert_array_equal(planar, level)
    np.testing.assert_array_equal(unknown, level)  # the conservative reading of an unknown altitude
    # the own-ship's altitude counts the same way: we at 100 m, the intruder at 0 m
    assert _table(HEAD_ON + [0.0, 0.0], z=100.0)[0, F["conflict"]] == 0
    # near range (the preventive level's 3 m, any tau) also needs the altitude
    close = [2.0, 0.5, 2.0, 0.0, 0.5, 4.0]
    assert _table(close + [0.0, 0.0])[0, F["alert"]] >= al.PREVENTIVE
    assert _table(close + [100.0, 0.0])[0, F["alert"]] == al.NONE


def test_an_intruder_descending_through_our_level_is_a_conflict_only_if_it_arrives_in_time():
    # horizontal CPA at tau = 8 / 3 s (closing at 3 m/s), inside the 3 m disc from about 1.7 s to 3.6 s
    early = _table(HEAD_ON + [25.0, -10.0])   # within 10 m from 1.5 s to 3.5 s: overlaps
    late = _table(HEAD_ON + [60.0, -10.0])    # within 10 m from 5 s: the horizontal conflict is over
    assert early[0, F["conflict"]] == 1 and early[0, F["dvz"]] == -10.0
    assert late[0, F["conflict"]] == 0 and late[0, F["alert"]] < al.CORRECTIVE


def test_relative_altitude_reads_unknown_as_co_altitude():
    rows = np.array([[0, 0, 0, 0, 0.5, 1, 30.0, 1.0], [0, 0, 0, 0, 0.5, 2, math.nan, 3.0]])
    dz, dvz, unknown = relative_altitude(rows, 10.0, -1.0)
    assert dz.tolist() == [20.0, 0.0] and dvz.tolist() == [2.0, 0.0] and unknown.tolist() == [False, True]


def _bands(ip, iv, vertical):
    B, N = ip.shape[:2]
    args = (np.zeros((B, 2)), np.zeros(B), np.full(B, 2.0), np.zeros(B), ip, iv, np.ones((B, N), bool), AGILE)
    return bd.compute_bands(*args, vertical=vertical), bd.compute_bands_reference(*args, vertical=vertical)


def test_the_bands_count_a_loss_only_inside_the_vertical_window():
    ip, iv = np.array([[[8.0, 0.0]]]), np.array([[[-1.0, 0.0]]])
    flat, _ = _bands(ip, iv, None)
    level, _ = _bands(ip, iv, bd.vertical_windows(np.zeros((1, 1)), np.zeros((1, 1)), AGILE))
    above, _ = _bands(ip, iv, bd.vertical_windows(np.full((1, 1), 100.0), np.zeros((1, 1)), AGILE))
    assert flat.heading_conflict.any()
    for a, b in ((flat, level),):
        np.testing.assert_array_equal(a.heading_time_to_los_s, b.heading_time_to_los_s)
        np.testing.assert_array_equal(a.speed_min_separation_m, b.speed_min_separation_m)
    assert not above.heading_conflict.any() and not above.speed_conflict.any()
    assert np.isinf(above.heading_min_separation_m).all()
    # an intruder that arrives at our level at 6 s: the losses it causes start there, not earlier
    # (one ahead, slower on our heading: inside the disc from 1 s until we are past it at 7 s)
    late, _ = _bands(np.array([[[4.0, 0.0]]]), np.array([[[1.0, 0.0]]]),
                     bd.vertical_windows(np.full((1, 1), 40.0), np.full((1, 1), -5.0), AGILE))
    t = np.concatenate([late.heading_time_to_los_s.ravel(), late.speed_time_to_los_s.ravel()])
    t = t[np.isfinite(t)]
    assert len(t) and t.min() >= 6.0 - 1e-9


def test_the_compiled_and_numpy_bands_agree_with_vertical_windows():
    rng = np.random.default_rng(11)
    B, N = 24, 3
    ip, iv = rng.uniform(-9, 9, (B, N, 2)), rng.uniform(-2, 2, (B, N, 2))
    dz, dvz = rng.uniform(-20, 20, (B, N)), np.where(rng.random((B, N)) < 0.3, 0.0, rng.uniform(-5, 5, (B, N)))
    a, r = _bands(ip, iv, bd.vertical_windows(dz, dvz, AGILE))
    assert a.heading_conflict.any() and not a.heading_conflict.all()
    np.testing.assert_array_equal(a.heading_conflict, r.heading_conflict)
    np.testing.assert_allclose(a.heading_time_to_los_s, r.heading_time_to_los_s, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.heading_min_separation_m, r.heading_min_separation_m, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(a.speed_conflict, r.speed_conflict)
