"""The pure input-freshness, stamp and wire cores, with a fake clock (no rclpy)."""
import math

import numpy as np
import pytest

from uav_fuzzy_nav import stamps, wire
from uav_fuzzy_nav.freshness import DEGRADED, IMPOSSIBLE, READY, WAIT, InputSpec, StepSync
from uav_fuzzy_nav.tracks import TrackTable

P = 0.05  # control period (s)
NS = 50_000_000


def sync(lockstep=False, scan_required=True):
    return StepSync([InputSpec("conflicts", 2.0), InputSpec("scan", 2.0, scan_required)], P, 0.5 * P, lockstep)


def test_a_step_is_ready_when_its_inputs_of_the_same_stamp_arrive():
    s = sync()
    s.accept_trigger(NS, 10.0, "odom1")
    assert s.decide(NS, 10.0).verdict == WAIT
    s.accept("conflicts", NS, 10.001, "c1")
    assert s.decide(NS, 10.001).verdict == WAIT  # scan still missing, within the wait
    s.accept("scan", NS, 10.002, "s1")
    d = s.next_step(10.002)
    assert d.verdict == READY and d.use == {"conflicts": NS, "scan": NS} and d.late == ()
    s.mark_done(NS)
    assert s.next_step(10.003) is None and s.pending() == []


def test_an_input_that_stops_while_the_trigger_streams_goes_stale_in_periods():
    s = sync()
    t = 0.0
    for k in range(1, 4):  # three good steps
        t = k * P
        s.accept_trigger(k * NS, t, k)
        s.accept("conflicts", k * NS, t, k)
        s.accept("scan", k * NS, t, k)
        s.mark_done(s.next_step(t).stamp_ns)
    verdicts = []
    for k in range(4, 8):  # conflicts stop; odometry and scan keep streaming
        t = k * P
        s.accept_trigger(k * NS, t, k)
        s.accept("scan", k * NS, t, k)
        assert s.next_step(t) is None  # waits half a period for the conflicts of its stamp
        d = s.next_step(t + 0.6 * P)
        s.mark_done(d.stamp_ns)
        verdicts.append((d.verdict, d.use["conflicts"], d.missing))
    # k=4, 5: the conflicts of step 3 are 1 and 2 periods old: usable (late); k=6: stale
    assert verdicts[0] == (READY, 3 * NS, ()) and verdicts[1] == (READY, 3 * NS, ())
    assert verdicts[2] == (DEGRADED, None, ("conflicts",)) and verdicts[3][0] == DEGRADED
    assert s.stale_inputs(7 * NS) == ("conflicts",)


def test_an_input_whose_every_message_is_rejected_is_stale_like_a_silent_one():
    s = sync()
    for k in range(1, 5):
        s.accept_trigger(k * NS, k * P, k)
        s.reject("conflicts")  # malformed: never accepted
        s.accept("scan", k * NS, k * P, k)
    d = s.next_step(5 * P)
    assert d.verdict == DEGRADED and d.missing == ("conflicts",)
    assert s.counts()["conflicts"] == (0, 4)


def test_nothing_usable_is_impossible_and_the_trigger_has_its_own_wall_deadline():
    s = StepSync([InputSpec("conflicts", 2.0), InputSpec("scan", 2.0)], P, 0.5 * P, trigger_deadline_periods=2.5)
    assert s.trigger_stale(0.0)  # nothing ever accepted
    s.accept_trigger(NS, 1.0, 1)
    assert s.decide(NS, 1.0 + P).verdict == IMPOSSIBLE
    assert not s.trigger_stale(1.0 + 2.4 * P) and s.trigger_stale(1.0 + 2.6 * P)


def test_lockstep_waits_for_the_inputs_of_the_stamp_whatever_the_wall_clock_says():
    s = sync(lockstep=True)
    s.accept_trigger(NS, 0.0, 1)
    s.accept("conflicts", 0, 0.0, 0)  # an older one would do in real time, not here
    s.accept("scan", NS, 0.0, 1)
    assert s.decide(NS, 3600.0).verdict == WAIT and not s.trigger_stale(3600.0)
    assert s.waiting_since(10.0) == (NS, 10.0)
    s.accept("conflicts", NS, 3600.0, 1)
    assert s.next_step(3600.0).verdict == READY


def test_a_newer_ready_step_supersedes_older_waiting_ones_and_they_are_counted():
    s = sync()
    for k in (1, 2):
        s.accept_trigger(k * NS, 0.0, k)
    s.accept("conflicts", 2 * NS, 0.0, 2)
    s.accept("scan", 2 * NS, 0.0, 2)
    d = s.next_step(0.001)
    assert d.stamp_ns == 2 * NS
    s.mark_done(d.stamp_ns)
    assert s.skipped == 1 and s.pending() == []


def test_stamp_guard_rejects_odd_stamps_and_resets_only_on_a_real_jump():
    g = stamps.StampGuard(future_tolerance_ns=500_000_000, reset_after=3)

    def take(ns, clock=None):
        v = g.check(ns, clock)
        if v in (stamps.NEW, stamps.RESET):
            g.commit(ns)
        return v
    S = 1_000_000_000
    assert take(0) == stamps.NEW and take(10 * S) == stamps.NEW
    assert take(10 * S) == stamps.DUPLICATE
    assert take(0) == stamps.ZERO and g.last_ns == 10 * S  # an unset stamp mid-run: state kept
    assert take(10**12 * S, clock=11 * S) == stamps.FUTURE
    assert take(5 * S, clock=11 * S) == stamps.BACKWARD  # one odd old message
    assert take(11 * S, clock=11 * S) == stamps.NEW and g.last_ns == 11 * S
    # a restarted sim: the receiver's clock went back with the stamps
    assert take(S // 10, clock=S // 10) == stamps.RESET and g.last_ns == S // 10
    # a publisher restarted on its own time base, no clock known: three increasing older stamps
    take(100 * S)
    assert [take(k * S) for k in (1, 2, 3)] == [stamps.BACKWARD, stamps.BACKWARD, stamps.RESET]


def test_motion_gate_rejects_a_second_source_and_reacquires_after_a_real_jump():
    gate = stamps.MotionGate(max_speed_m_s=3.0, margin_m=1.0, reacquire_after=3)
    assert gate.check(0, 0.0, 0.0) and gate.check(NS, 0.1, 0.0)
    assert not gate.check(2 * NS, 20.0, 0.0)  # 20 m in 50 ms
    assert gate.check(2 * NS, 0.2, 0.0)
    for k in range(3, 6):
        assert not gate.check(k * NS, 50.0, 0.0)
    assert gate.check(6 * NS, 50.0, 0.0)  # after 3 rejections in a row: the new reference


def test_wire_layout_mismatch_rejects_the_cloud_and_bad_rows_are_dropped():
    rows = np.array([[1.0, 2.0, 0.5, 0.0, 0.5, 7.0], [math.nan, 0.0, 0.0, 0.0, 0.5, 8.0],
                     [0.0, 0.0, 0.0, 0.0, 0.5, 1e8], [0.0, 0.0, 0.0, 0.0, 0.5, 2.5]])
    rows = wire.pad_intruder_rows(rows)  # z unknown (NaN: allowed), vz 0
    fields, step, data = wire.encode(rows, wire.INTRUDER_FIELDS)
    layout = wire.Layout(fields, step, step * 4, 4, 1, False, len(data))
    good, bad = wire.valid_rows(wire.decode(layout, data, wire.INTRUDER_FIELDS), wire.INTRUDER_BOUNDS)
    assert good[:, 5].tolist() == [7.0, 1e8] and bad == 2  # NaN and a fractional id dropped; 1e8 is an id
    assert [f[0] for f in fields[:3]] == ["x", "y", "z"] and {f[2] for f in fields[:3]} == {wire.FLOAT32}
    assert ("x_f64", 16, wire.FLOAT64, 1) in fields  # the position a viewer draws, and at full precision
    i8 = tuple((n, o, 1 if n == "radius" else d, c) for n, o, d, c in fields)  # an INT8 radius
    with pytest.raises(wire.WireError, match="'radius' must be one FLOAT64 .datatype 8. or FLOAT32"):
        wire.decode(wire.Layout(i8, step, step * 4, 4, 1, False, len(data)), data, wire.INTRUDER_FIELDS)
    # a foreign float32 x, y, z cloud (a radar driver's) is read: without x_f64 / y_f64, x and y come
    # from the float32 fields
    plain = tuple(f for f in fields if f[0] not in ("x_f64", "y_f64"))
    got = wire.decode(wire.Layout(plain, step, step * 4, 4, 1, False, len(data)), data, wire.INTRUDER_FIELDS)
    assert got[0, :2].tolist() == [1.0, 2.0]
    # integer fields (id) in any PointField integer type; a float32 id beyond 2^24 was rounded: row dropped
    u32 = tuple((n, o, 6 if n == "id" else d, c) for n, o, d, c in plain)
    ids = np.frombuffer(data, dtype=np.uint8).reshape(4, step).copy()
    off = dict((f[0], f[1]) for f in fields)["id"]
    ids[:, off:off + 4] = np.array([7, 8, 2**31 - 1, 3], "<u4").view(np.uint8).reshape(4, 4)
    got = wire.decode(wire.Layout(u32, step, step * 4, 4, 1, False, len(data)), ids.tobytes(), wire.INTRUDER_FIELDS)
    assert got[:, 5].tolist() == [7, 8, 2**31 - 1, 3]
    f32 = tuple((n, o, 7 if n == "id" else d, c) for n, o, d, c in plain)
    ids[:, off:off + 4] = np.array([7, 2**24 + 2, 1, 2], "<f4").view(np.uint8).reshape(4, 4)
    got = wire.decode(wire.Layout(f32, step, step * 4, 4, 1, False, len(data)), ids.tobytes(), wire.INTRUDER_FIELDS)
    assert got[0, 5] == 7 and np.isnan(got[1, 5])
    for broken, what in (
            (wire.Layout(fields, step, step * 4, 4, 1, False, len(data) - 1), "bytes"),
            (wire.Layout(fields, step - 8, (step - 8) * 4, 4, 1, False, (step - 8) * 4), "outside point_step"),
            (wire.Layout(fields, step, step * 3, 4, 1, False, len(data)), "row_step"),
            (wire.Layout(tuple(f for f in fields if f[0] != "id"), step, step * 4, 4, 1, False, len(data)),
             "'id' is missing"),
            (wire.Layout(fields + (("w", 4, 8, 1),), step, step * 4, 4, 1, False, len(data)), "overlap"),
            (wire.Layout(fields, step, step * 4, 4, 1, True, len(data)), "big-endian")):
        with pytest.raises(wire.WireError, match=what):
            wire.check_layout(broken, wire.INTRUDER_FIELDS)


def test_every_row_the_detector_can_send_is_within_the_controllers_bounds():
    """One set of bounds: an intruder row within INTRUDER_BOUNDS at the sanity limits gives
    conflict rows within CONFLICT_BOUNDS (the id 1e8 case of the issue)."""
    from uav_fuzzy_nav.perception import scan_angles
    from uav_fuzzy_nav.profile import load_profile
    from uav_fuzzy_nav.detection_rows import conflict_table
    prof = load_profile("agile")
    angles = scan_angles(prof.sensing)
    rng = np.random.default_rng(1)
    for _ in range(200):
        n = 3
        intr = np.column_stack([rng.uniform(-12, 12, (n, 2)), rng.uniform(-5, 5, (n, 2)), np.full(n, 0.5),
                                rng.choice([0.0, 1e8, wire.MAX_ID], n), rng.uniform(-30, 30, n),
                                rng.uniform(-5, 5, n)])
        intr[0, 6] = np.nan  # an unknown altitude among them
        assert wire.row_ok(intr, wire.INTRUDER_BOUNDS).all()
        meta = np.column_stack([intr[:, 5], np.zeros(n), np.arange(n)])
        ranges = np.where(rng.random(len(angles)) < 0.1, rng.uniform(0.3, 9.9, len(angles)), np.inf)
        _, table = conflict_table(rng.uniform(-5, 5, 2), rng.uniform(-2, 2, 2), rng.uniform(-3, 3), ranges, angles,
                                  meta, intr, prof)
        assert wire.row_ok(table, wire.CONFLICT_BOUNDS).all()


def test_tracks_are_per_source_and_an_inconsistent_reuse_of_an_id_is_a_second_track():
    t = TrackTable(timeout_s=1.0, gate_m=2.0)
    sim = np.array([[10.0, 0.0, -1.0, 0.0, 0.5, 0.0]])
    t.update(0, 0, 0, sim)
    t.update(1, 0, 0, np.array([[-30.0, 5.0, 0.0, 0.0, 0.5, 0.0]]))  # another topic, same id
    assert len(t) == 2 and t.id_conflicts == 0
    # the same topic, the same id, far from the prediction: kept apart, counted
    assert t.update(0, NS, NS, np.array([[40.0, 40.0, 0.0, 0.0, 0.5, 0.0]])) == 1
    # the real intruder moves on as predicted and stays its own track (the slow path: 2 tracks of id 0)
    t.update(0, 2 * NS, 2 * NS, np.array([[9.9, 0.0, -1.0, 0.0, 0.5, 0.0]]))
    meta, rows = t.current()
    assert len(meta) == 3 and t.id_conflicts == 1
    real = (meta[:, 1] == 0) & (rows[:, 0] < 20)
    assert real.sum() == 1 and meta[real, 2][0] == 0 and rows[real, 0][0] == 9.9
    t.expire(2 * NS + int(1.5e9))
    assert len(t) == 0


def test_the_vectorized_track_update_equals_the_row_by_row_rule():
    rng = np.random.default_rng(3)
    fast, slow = TrackTable(1.0), TrackTable(1.0)
    rows = np.column_stack([rng.uniform(-50, 50, (200, 2)), rng.uniform(-2, 2, (200, 2)), np.full(200, 0.5),
                            rng.permutation(1000)[:200]])
    for k in range(10):
        step = rows.copy()
        step[:, 0:2] += step[:, 2:4] * 0.05 * k
        jump = rng.random(200) < 0.05  # a few reports far off their track
        step[jump, 0] += 30.0
        fast.update(0, k * NS, k * NS, step)
        for row in step:
            slow.update(0, k * NS, k * NS, row[None])  # one row at a time (the general rule)
    fm, fr = fast.current()
    sm, sr = slow.current()
    assert fast.id_conflicts == slow.id_conflicts > 0
    assert np.array_equal(fm[:, [0, 1]], sm[:, [0, 1]]) and np.array_equal(fr, sr, equal_nan=True)
