"""Alert levels (alerting.py): thresholds, hysteresis by track, the profile's ``alerts`` section,
the ``alert`` field of the conflicts stream and the detector's /diagnostics."""
import os

import dataclasses  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from uav_fuzzy_nav import alerting as al  # noqa: E402
from uav_fuzzy_nav import wire  # noqa: E402
from uav_fuzzy_nav.configio import ConfigError  # noqa: E402
from uav_fuzzy_nav.perception import scan_angles  # noqa: E402
from uav_fuzzy_nav.profile import AlertConfig, AlertThresholds, load_profile  # noqa: E402
from uav_fuzzy_nav.detection_rows import F, conflict_table, top_alert, with_alerts  # noqa: E402

AGILE = load_profile("agile")
VOL = al.AlertVolumes.of_profile(AGILE)  # d_c < 6 / 3 / 3 m, tau < 10 / 10 / 2.9 s, near range 3 / 0 / 0 m
N, P, C, W = al.NONE, al.PREVENTIVE, al.CORRECTIVE, al.WARNING
FAR = (20.0, -5.0, 20.0)  # d_c, tau, range: no level


def test_shipped_profiles_resolve_to_the_documented_thresholds():
    assert VOL.d_c_m.tolist() == [6.0, 3.0, 3.0] and VOL.tau_s.tolist() == [10.0, 10.0, 2.9]
    assert VOL.range_m.tolist() == [3.0, 0.0, 0.0] and (VOL.hold_s, VOL.release_margin_m) == (1.0, 0.6)
    paper = al.AlertVolumes.of_profile(load_profile("paper"))
    assert paper.tau_s.tolist() == [15.0, 15.0, 6.2] and paper.d_c_m.tolist() == [6.0, 3.0, 3.0]
    assert load_profile("paper").alerts == AlertConfig()  # the dataclass defaults are paper.yaml's


@pytest.mark.parametrize("d_c,tau,rng,level", [
    (5.0, 5.0, 8.0, P),           # passes within 2 d_m inside T
    (2.0, 5.0, 8.0, C),           # eq. 10's conflict
    (2.0, 2.0, 5.0, W),           # ... with less than the 2.9 s a full-rate turn needs
    (2.0, 0.0, 2.0, W),           # tau = 0 is inside [0, T)
    (3.0, 5.0, 8.0, P),           # d_c < d_m is strict, as eq. 10
    (2.0, 10.0, 9.0, N),          # tau < T is strict
    (2.0, 12.0, 9.0, N),          # beyond the look-ahead
    (1.0, -0.5, 5.0, N),          # closest approach behind: diverging
    (1.0, -0.5, 2.5, P),          # diverging but nearer than the preventive near range
    (2.5, np.inf, 2.8, P),        # no relative motion: only the near range alerts
    (2.5, np.inf, 5.0, N),
    (np.nan, 1.0, np.nan, N),     # NaN satisfies nothing
])
def test_the_highest_satisfied_level_wins(d_c, tau, rng, level):
    assert al.raw_levels(np.array([d_c]), np.array([tau]), np.array([rng]), VOL).tolist() == [level]


def test_corrective_is_eq_10s_conflict_flag_on_random_encounters():
    """With the defaults, raw CORRECTIVE or above is exactly the conflict flag the detector
    sends (the cascade manoeuvres on it), also with the detector's d_m / T overrides and with
    SUM widening both (z 2, sigma_p 0.3 m, sigma_v 0.2 m/s)."""
    angles = scan_angles(AGILE.sensing)
    rng = np.random.default_rng(3)
    for d_m, lookahead, sum_z in ((3.0, 10.0, 0.0), (4.5, 6.0, 0.0), (3.0, 10.0, 2.0)):
        prof = dataclasses.replace(AGILE, guidance=dataclasses.replace(
            AGILE.guidance, d_m_m=d_m, lookahead_s=lookahead, sum_z=sum_z, sum_position_sigma_m=0.3,
            sum_velocity_sigma_m_s=0.2))
        vol = al.AlertVolumes.of_profile(prof)
        flags, levels = [], []
        for _ in range(100):
            n = 8
            intr = np.column_stack([rng.uniform(-10, 10, (n, 2)), rng.uniform(-2, 2, (n, 2)), np.full(n, 0.5),
                                    np.arange(n)])
            meta = np.column_stack([np.arange(n), np.zeros(n), np.arange(n)])
            _, table = conflict_table(np.zeros(2), rng.uniform(-2, 2, 2), 0.0, np.full(len(angles), np.inf), angles,
                                      meta, intr, prof)
            it = table[table[:, F["kind"]] == 1]
            flags.append(it[:, F["conflict"]] == 1)
            levels.append(al.raw_levels(it[:, F["d_c"]], it[:, F["tau"]], it[:, F["range"]], vol))
        flags, levels = np.concatenate(flags), np.concatenate(levels)
        assert flags.sum() > 20 and (~flags).sum() > 20
        assert np.array_equal(levels >= C, flags)


def test_sum_widens_every_level_by_the_intruders_own_tau():
    """SUM (z sigma_p + z sigma_v clip(tau, 0, T), conflict.protected_distance) on each level's
    d_c threshold, z sigma_p on its near range; zeros leave the volumes as they were."""
    g = dataclasses.replace(AGILE.guidance, sum_z=2.0, sum_position_sigma_m=0.25, sum_velocity_sigma_m_s=0.1)
    vol = al.AlertVolumes.of_profile(dataclasses.replace(AGILE, guidance=g))
    assert (vol.widen_p_m, vol.widen_v_m_s, vol.lookahead_s) == (0.5, 0.2, 10.0)
    # d_c 3.5 m at tau 5 s: beyond d_m = 3 m, inside 3 + 0.5 + 0.2 x 5 = 4.5 m: CORRECTIVE with SUM
    assert al.raw_levels(np.array([3.5]), np.array([5.0]), np.array([8.0]), VOL).tolist() == [P]
    assert al.raw_levels(np.array([3.5]), np.array([5.0]), np.array([8.0]), vol).tolist() == [C]
    # at tau 1 s the widening is 0.7 m: 3.8 m stays outside; WARNING's 2.9 s window at 2 s: 3 + 0.9
    assert al.raw_levels(np.array([3.8]), np.array([1.0]), np.array([8.0]), vol).tolist() == [P]
    assert al.raw_levels(np.array([3.8]), np.array([2.0]), np.array([8.0]), vol).tolist() == [W]
    # the near range: 3 + 0.5 m
    assert al.raw_levels(np.array([20.0]), np.array([-5.0]), np.array([3.4]), vol).tolist() == [P]
    assert al.raw_levels(np.array([20.0]), np.array([-5.0]), np.array([3.4]), VOL).tolist() == [N]
    assert (VOL.widen_p_m, VOL.widen_v_m_s) == (0.0, 0.0)


def test_levels_are_vectorized_over_a_batch_of_vehicles_and_intruders():
    rng = np.random.default_rng(5)
    d_c, tau, r = rng.uniform(0, 8, (4, 6, 30)), rng.uniform(-3, 12, (4, 6, 30)), rng.uniform(0, 10, (4, 6, 30))
    level, held = np.zeros((4, 6), np.int8), np.full((4, 6, 3), -np.inf)
    singles = {(b, i): (np.zeros(1, np.int8), np.full((1, 3), -np.inf)) for b in range(4) for i in range(6)}
    for k in range(30):
        level, held = al.step_levels(level, held, d_c[..., k], tau[..., k], r[..., k], 0.05 * k, VOL)
        assert np.array_equal(al.raw_levels(d_c[..., k], tau[..., k], r[..., k], VOL),
                              [[al.raw_levels(d_c[b, i, k:k + 1], tau[b, i, k:k + 1], r[b, i, k:k + 1], VOL)[0]
                                for i in range(6)] for b in range(4)])
        for (b, i), (lv, h) in singles.items():
            singles[(b, i)] = al.step_levels(lv, h, d_c[b, i, k:k + 1], tau[b, i, k:k + 1], r[b, i, k:k + 1],
                                             0.05 * k, VOL)
            assert singles[(b, i)][0][0] == level[b, i]


def run(seq, tracks=(7,), dt=0.05, state=None, volumes=VOL):
    """Shown levels of ``tracks`` for a sequence of (d_c, tau, range) per step (one per track)."""
    state = state or al.AlertState()
    out = []
    for k, metrics in enumerate(seq):
        m = np.array(metrics, dtype=float).reshape(len(tracks), 3)
        levels, state = al.update(state, np.array(tracks), m[:, 0], m[:, 1], m[:, 2], k * dt, volumes)
        out.append(levels.tolist())
    return out, state


def test_raising_is_immediate_and_lowering_waits_for_the_hold_time():
    seq = [FAR] * 3 + [(1.0, 2.0, 5.0)] + [FAR] * 30
    out, state = run(seq)
    levels = [x[0] for x in out]
    assert levels[:3] == [N] * 3 and levels[3] == W  # NONE -> WARNING in one step
    # hold_s = 1.0 s = 20 steps of 0.05 s after the last step inside: still WARNING, then NONE
    assert levels[4:23] == [W] * 19 and levels[24:] == [N] * 10, levels
    assert state.raised == (1, 1, 1)  # rising to WARNING from NONE passes PREVENTIVE and CORRECTIVE


def test_each_level_is_lowered_on_its_own_clock():
    # WARNING for one step, then only PREVENTIVE (d_c 5 m) for a while, then nothing
    seq = [(1.0, 2.0, 8.0)] + [(5.0, 5.0, 8.0)] * 40 + [FAR] * 30
    levels = [x[0] for x in run(seq)[0]]
    assert levels[0] == W and levels[1:20] == [W] * 19   # held 1 s
    assert levels[21:41] == [P] * 20                     # then the level still satisfied
    assert levels[41:60] == [P] * 19 and levels[61:] == [N] * 10


def test_a_level_stays_while_inside_its_volume_widened_by_the_margins():
    """d_c hovering just above d_m (what a resolution aimed at d_m does) keeps CORRECTIVE for as
    long as it stays within d_m + 0.6 m, however long; beyond it, CORRECTIVE goes after the hold."""
    seq = [(2.9, 5.0, 8.0)] + [(3.4, 5.0, 8.0)] * 100 + [(3.7, 5.0, 8.0)] * 30
    levels = [x[0] for x in run(seq)[0]]
    assert levels[:101] == [C] * 101                     # 5 s at raw PREVENTIVE, shown CORRECTIVE
    assert levels[101:120] == [C] * 19 and levels[121:] == [P] * 10
    raw = al.raw_levels(np.array([3.4]), np.array([5.0]), np.array([8.0]), VOL)
    assert raw.tolist() == [P]
    # not shown before: the widened volume does not raise a level
    assert [x[0] for x in run([(3.4, 5.0, 8.0)] * 5)[0]] == [P] * 5


def test_tracks_are_independent_and_keyed_by_track_not_by_row():
    state = al.AlertState()
    seq = [((1.0, 2.0, 5.0), FAR)] + [(FAR, FAR)] * 5
    out, state = run(seq, tracks=(3, 9))
    assert [x for x in out[0]] == [W, N] and all(x == [W, N] for x in out[1:])
    # the same two tracks in the other row order: each keeps its own state
    levels, state = al.update(state, np.array([9, 3]), np.array([20.0, 20.0]), np.array([-5.0, -5.0]),
                              np.array([20.0, 20.0]), 6 * 0.05, VOL)
    assert levels.tolist() == [N, W]


def test_a_track_that_disappears_is_dropped_with_its_state():
    out, state = run([(1.0, 2.0, 5.0)], tracks=(3,))
    assert out == [[W]] and state.track.tolist() == [3]
    levels, state = al.update(state, np.array([4]), np.array([20.0]), np.array([-1.0]), np.array([20.0]), 0.05, VOL)
    assert levels.tolist() == [N] and state.track.tolist() == [4]  # track 3 gone
    levels, state = al.update(state, np.array([3]), np.array([20.0]), np.array([-1.0]), np.array([20.0]), 0.10, VOL)
    assert levels.tolist() == [N]  # back, but as a new track: no held WARNING
    levels, state = al.update(state, np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), 0.15, VOL)
    assert levels.tolist() == [] and len(state.track) == 0 and state.raised == (1, 1, 1)


def test_time_going_backwards_clears_the_tracks_but_keeps_the_counts():
    out, state = run([(1.0, 2.0, 5.0)] * 3)
    levels, state = al.update(state, np.array([7]), np.array([20.0]), np.array([-1.0]), np.array([20.0]), 0.0, VOL)
    assert levels.tolist() == [N] and state.raised == (1, 1, 1)  # t 0.1 -> 0.0: not held


def test_most_severe_is_the_highest_level_then_the_nearest():
    assert al.most_severe(np.array([1, 2, 2, 0]), np.array([5, 6, 7, 8]), np.array([3.0, 6.0, 4.0, 1.0])) == (2, 7)
    assert al.most_severe(np.array([0, 0]), np.array([5, 6]), np.array([1.0, 2.0])) == (N, -1)
    assert al.most_severe(np.zeros(0), np.zeros(0), np.zeros(0)) == (N, -1)


@pytest.mark.parametrize("alerts,message", [
    ("alerts:\n  warning: {tau_s: 20.0}\n",
     r"child.yaml \(base agile.yaml \(base paper.yaml\)\): alerts.warning.tau_s \(20\) must be <= "
     r"alerts.corrective.tau_s \(10 = eq. 10's T\)"),
    ("alerts:\n  preventive: {d_c_m: 2.0}\n",
     r"alerts.corrective.d_c_m \(3 = eq. 10's d_m\) must be <= alerts.preventive.d_c_m \(2\)"),
    ("alerts:\n  warning: {range_m: 1.0}\n",
     r"alerts.warning.range_m \(1\) must be <= alerts.corrective.range_m \(0\)"),
    ("alerts:\n  hold_s: -1\n", r"child.yaml .*\.alerts\.hold_s: must be >= 0.0, got -1"),
    ("alerts:\n  warning: {tau: 2.0}\n", r"\.alerts\.warning: unknown key 'tau'"),
    ("alerts:\n  corrective: 3\n", r"\.alerts\.corrective: must be a mapping"),
    ("guidance:\n  d_m_m: 7.0\n", r"alerts.corrective.d_c_m \(7 = eq. 10's d_m\) must be <= alerts.preventive"),
])
def test_alert_settings_are_validated_with_file_and_key_named(tmp_path, alerts, message):
    child = tmp_path / "child.yaml"
    child.write_text("base: agile\nname: child\n" + alerts)
    with pytest.raises(ConfigError, match=message):
        load_profile(str(child))


def test_a_profile_may_leave_the_alerts_section_out_or_state_only_part_of_it(tmp_path):
    child = tmp_path / "child.yaml"
    child.write_text("name: child\n")  # no base, no alerts: the defaults
    assert load_profile(str(child)).alerts == AlertConfig()
    child.write_text("base: agile\nname: child\nalerts:\n  preventive: {d_c_m: 5.0}\n")
    alerts = load_profile(str(child)).alerts
    assert alerts.preventive == AlertThresholds(d_c_m=5.0, range_m=3.0) and alerts.warning.tau_s == 2.9


def test_the_detectors_overrides_of_d_m_and_t_move_the_levels_or_are_refused():
    from uav_fuzzy_nav.detector_node import PARAMS, make_config
    values = {p.name: p.default for p in PARAMS}
    cfg = make_config({**values, "d_m_m": 4.0, "lookahead_s": 6.0})
    assert al.AlertVolumes.of_profile(cfg.profile).d_c_m.tolist() == [6.0, 4.0, 4.0]
    assert al.AlertVolumes.of_profile(cfg.profile).tau_s.tolist() == [6.0, 6.0, 2.9]
    with pytest.raises(ValueError, match=r"alerts.warning.tau_s \(2.9\) must be <= alerts.corrective.tau_s"):
        make_config({**values, "lookahead_s": 2.0})


# --- the wire -----------------------------------------------------------------------------------
def test_the_alert_and_vertical_fields_are_last_and_optional_on_input():
    assert wire.CONFLICT_FIELDS[-3:] == ("alert", "dz", "dvz")
    assert wire.CONFLICT_BOUNDS["alert"] == wire.Bound(0, 3, integer=True)
    rows = np.zeros((2, len(wire.CONFLICT_FIELDS)))
    rows[:, F["kind"]], rows[:, F["alert"]], rows[:, F["dz"]], rows[:, F["dvz"]] = 1, [2, 3], [5.0, -7.5], [0.5, 0.0]
    fields, step, data = wire.encode(rows, wire.CONFLICT_FIELDS)
    layout = wire.Layout(fields, step, step * 2, 2, 1, False, len(data))
    assert np.array_equal(wire.decode(layout, data, wire.CONFLICT_FIELDS), rows)
    # a producer of a contract before the fields (or a foreign one): read as 0, the other fields unchanged
    for cut in (2, 3):  # before the vertical geometry; before the alert too
        old = wire.CONFLICT_FIELDS[:-cut]
        fields, step, data = wire.encode(rows[:, :-cut], old)
        layout = wire.Layout(fields, step, step * 2, 2, 1, False, len(data))
        got = wire.decode(layout, data, wire.CONFLICT_FIELDS)
        assert (got[:, -cut:] == 0).all() and np.array_equal(got[:, :-cut], rows[:, :-cut])
    with pytest.raises(wire.WireError, match="field 'kind' is missing"):  # required fields stay required
        wire.decode(wire.Layout(fields[4:], step, step * 2, 2, 1, False, len(data)), data, wire.CONFLICT_FIELDS)
    rows[0, F["alert"]], rows[1, F["alert"]] = 4, 1.5  # out of bounds: the row is dropped, not the message
    assert wire.valid_rows(rows, wire.CONFLICT_BOUNDS)[1] == 2


def test_with_alerts_fills_intruder_rows_and_leaves_static_rows_at_zero():
    angles = scan_angles(AGILE.sensing)
    ranges = np.full(len(angles), np.inf)
    ranges[130:141] = 2.0  # a wall ahead: static rows in conflict
    intr = np.array([[6.0, 0.5, -1.0, 0.0, 0.5, 42.0], [0.0, 8.0, 0.0, 0.0, 0.5, 43.0]])
    meta = np.array([[42.0, 0.0, 11.0], [43.0, 0.0, 12.0]])
    _, table = conflict_table(np.zeros(2), np.array([2.0, 0.0]), 0.0, ranges, angles, meta, intr, AGILE)
    assert (table[:, F["alert"]] == 0).all()
    out, state = with_alerts(table, al.AlertState(), 1.0, VOL, np.array([2.0, 0.0]))
    static, it = out[out[:, F["kind"]] == 0], out[out[:, F["kind"]] == 1]
    assert len(static) and (static[:, F["alert"]] == 0).all() and (static[:, F["conflict"]] == 1).any()
    assert it[:, F["track"]].tolist() == [11.0, 12.0] and it[:, F["alert"]].tolist() == [W, N]
    assert top_alert(out) == (W, 11) and state.track.tolist() == [11, 12]
    assert wire.row_ok(out, wire.CONFLICT_BOUNDS).all()


# --- the detector node, in-process ------------------------------------------------------------
@pytest.fixture(scope="module")
def ros():
    import rclpy
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_the_detector_sends_alerts_and_reports_them_on_diagnostics(ros):
    """Head-on intruder: rows carry CORRECTIVE then WARNING; /diagnostics goes WARN with the
    level and track; once the intruder has passed into the blind sector its track is dropped:
    NONE and OK again, the counts kept."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from uav_fuzzy_nav.detector_node import ConflictDetector
    from uav_fuzzy_nav.ros import convert
    node = ConflictDetector().started()
    out, diags = [], []
    node.pub.publish = lambda m: out.append(convert.conflicts_from_cloud(m)[0])
    node.diagnostics.pub.publish = lambda a: diags.append(a.status[0])
    angles = scan_angles(node.config.profile.sensing)
    try:
        for k in range(70):  # range 9 m closing at 3 m/s, d_c 0.3 m: tau 3 s at k = 0, the CPA at k = 60
            stamp = convert.ns_to_stamp(5_000_000_000 + k * 50_000_000)
            t = k * 0.05
            node._on_intruders(convert.intruder_cloud(stamp, np.array([[9.0 - t, 0.3]]), np.array([[-1.0, 0.0]]),
                                                      np.array([0.5]), np.array([42.0])))
            node._on_scan(convert.laser_scan(stamp, angles, np.full(len(angles), np.inf), 10.0))
            node._on_odom(convert.odometry(stamp, 2.0 * t, 0.0, 0.0, 2.0, 0.0))
            if k == 20:
                kv = {x.key: x.value for x in diags[-1].values}
                assert diags[-1].level == DiagnosticStatus.WARN and diags[-1].message == \
                    "detecting; alert WARNING on track 0"
                assert (kv["alert"], kv["alert_level"], kv["alert_track"]) == ("WARNING", "3", "0")
                assert (kv["alerts_preventive"], kv["alerts_corrective"], kv["alerts_warning"]) == ("1", "1", "1")
        assert len(out) == 70
        levels = [rows[rows[:, F["kind"]] == 1][:, F["alert"]].tolist() for rows in out]
        seen = [x[0] for x in levels if x]
        assert seen[:3] == [C, C, C] and seen[3] == W and seen == sorted(seen) and len(seen) >= 62
        assert levels[-1] == []  # behind, in the blind sector: no row
        kv = {x.key: x.value for x in diags[-1].values}
        assert diags[-1].level == DiagnosticStatus.OK and diags[-1].message == "detecting"
        assert (kv["alert"], kv["alert_level"], kv["alert_track"], kv["alerts_warning"]) == ("NONE", "0", "-1", "1")
    finally:
        node.destroy_node()


def test_the_controller_reports_the_alert_and_takes_conflicts_without_the_field(ros):
    """nav_status carries the most severe alert of the conflicts a step flew on; a foreign
    producer's cloud without ``alert`` is accepted (read as NONE), not rejected."""
    from sensor_msgs.msg import PointCloud2, PointField
    from uav_fuzzy_nav.controller_node import FuzzyController
    from uav_fuzzy_nav.detector_node import ConflictDetector
    from uav_fuzzy_nav.ros import convert
    det, ctl = ConflictDetector().started(), FuzzyController().started()
    status = []
    ctl._publish_cmd = lambda stamp, v, w, vz=0.0: None
    ctl.pub_status.publish = lambda m: status.append({kv.key: kv.value for kv in m.values})
    det.pub.publish = lambda m: ctl._on_conflicts(m)
    angles = scan_angles(ctl.core.profile.sensing)
    try:
        stamp = convert.ns_to_stamp(5_000_000_000)
        ctl._on_mission(convert.path(stamp, np.array([[30.0, 0.0]])))
        scan = convert.laser_scan(stamp, angles, np.full(len(angles), np.inf), 10.0)
        det._on_intruders(convert.intruder_cloud(stamp, np.array([[6.0, 0.3]]), np.array([[-1.0, 0.0]]),
                                                 np.array([0.5]), np.array([42.0])))
        det._on_scan(scan)
        ctl._on_scan(scan)
        odom = convert.odometry(stamp, 0.0, 0.0, 0.0, 2.0, 0.0)
        ctl._on_odom(odom)
        det._on_odom(odom)
        assert status[-1]["alert"] == "WARNING" and status[-1]["alert_track"] == "0"  # tau 2 s, d_c 0.3 m
        # a foreign detector of the contract without ``alert``: one intruder row in conflict
        stamp = convert.ns_to_stamp(5_050_000_000)
        names = wire.CONFLICT_FIELDS[:-1]
        row = np.zeros(len(names))
        for k, v in dict(kind=1, id=7, track=70, x=5.9, y=0.3, vx=-1.0, range=5.9, d_c=0.3, d_p=5.9, tau=1.97,
                         conflict=1, direction=-1, heading=-0.5, intercept_distance=4.0).items():
            row[names.index(k)] = v
        fields, step, data = wire.encode(row[None], names)
        msg = PointCloud2(height=1, width=1, point_step=step, row_step=step, is_dense=True, data=data,
                          fields=[PointField(name=n, offset=o, datatype=d, count=c) for n, o, d, c in fields])
        msg.header.stamp, msg.header.frame_id = stamp, "map"
        ctl._on_conflicts(msg)
        ctl._on_scan(convert.laser_scan(stamp, angles, np.full(len(angles), np.inf), 10.0))
        ctl._on_odom(convert.odometry(stamp, 0.1, 0.0, 0.0, 2.0, 0.0))
        assert ctl.sync.counts()["conflicts"][1] == 0 and len(status) == 2
        assert status[-1]["critical"] == "intruder:7" and status[-1]["alert"] == "NONE"
        assert status[-1]["alert_track"] == "-1"
    finally:
        det.destroy_node()
        ctl.destroy_node()


def test_a_run_time_d_m_or_t_that_breaks_the_nesting_is_refused(ros):
    from rclpy.parameter import Parameter
    from uav_fuzzy_nav.detector_node import ConflictDetector
    node = ConflictDetector().started()
    try:
        bad = node.set_parameters([Parameter("lookahead_s", value=2.0)])[0]
        assert not bad.successful and "alerts.warning.tau_s (2.9) must be <=" in bad.reason
        ok = node.set_parameters([Parameter("d_m_m", value=4.0)])[0]
        assert ok.successful and node.alert_volumes.d_c_m.tolist() == [6.0, 4.0, 4.0]
    finally:
        node.destroy_node()
