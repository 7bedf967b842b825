"""Stale data in the controller and detector nodes, driven in-process through their handlers
(the timers are called with a chosen wall time, so no test waits on the clock). The same
behaviour in real time, as separate processes, is tested in test/test_realtime_faults.py."""
import os

import time  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import rclpy  # noqa: E402

from uav_fuzzy_nav.perception import scan_angles  # noqa: E402
from uav_fuzzy_nav.profile import SensingConfig  # noqa: E402
from uav_fuzzy_nav.ros import convert  # noqa: E402
from uav_fuzzy_nav.detection_rows import F  # noqa: E402

ANGLES = scan_angles(SensingConfig())


def stamp(k):
    return convert.ns_to_stamp(k * 50_000_000)


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.fixture
def pair(ros):
    """A detector feeding a controller directly; the controller's commands are recorded."""
    from uav_fuzzy_nav.controller_node import FuzzyController
    from uav_fuzzy_nav.detector_node import ConflictDetector
    det, ctl = ConflictDetector().started(), FuzzyController().started()
    cmds = []
    ctl._publish_cmd = lambda st, v, w, vz=0.0: (cmds.append((convert.stamp_to_ns(st), v, w)),
                                         setattr(ctl, "_last_cmd_wall", time.monotonic()))
    det.pub.publish = lambda m: ctl._on_conflicts(m)
    ctl._on_mission(convert.path(stamp(0), np.array([[40.0, 0.0]])))
    yield det, ctl, cmds
    det.destroy_node()
    ctl.destroy_node()


def feed(det, ctl, k, ranges, detector=True):
    scan = convert.laser_scan(stamp(k), ANGLES, ranges, 10.0)
    odom = convert.odometry(stamp(k), 0.1 * k, 0.0, 0.0, 2.0, 0.0)
    ctl._on_scan(scan)
    ctl._on_odom(odom)
    if detector:
        det._on_intruders(convert.intruder_cloud(stamp(k), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0),
                                                 np.zeros(0)))
        det._on_scan(scan)
        det._on_odom(odom)


def test_lost_odometry_loiters_within_three_periods_and_recovers(pair):
    det, ctl, cmds = pair
    lim = ctl.core.profile.vehicle
    open_air = np.full(len(ANGLES), np.inf)
    feed(det, ctl, 1, open_air)
    assert ctl.mode == "CRUISE" and len(cmds) == 1
    t_last = ctl.sync.trigger.last_accepted_s
    ctl._last_cmd_wall = t_last
    ctl._on_timer(t_last + 0.06)  # one period without odometry: the last command held
    assert ctl.mode == "CRUISE" and len(cmds) == 1
    ctl._on_timer(t_last + 0.07)
    assert len(cmds) == 2 and cmds[-1][1:] == cmds[0][1:] and ctl.counts["hold"] == 1
    ctl._last_cmd_wall = t_last + 0.07
    ctl._on_timer(t_last + 0.13)  # 2.5 periods: stale
    assert ctl.mode == "FAILSAFE" and len(cmds) == 3
    _, v, w = cmds[-1]
    assert v == lim.v_min_m_s and w == pytest.approx(0.5 * lim.omega_max_rad_s)
    feed(det, ctl, 2, open_air)  # odometry returns
    assert ctl.mode == "CRUISE" and cmds[-1][0] == 2 * 50_000_000


def test_conflicts_that_stop_while_odometry_streams_fail_safe_within_three_periods(pair):
    det, ctl, cmds = pair
    lim = ctl.core.profile.vehicle
    wall = np.full(len(ANGLES), np.inf)
    wall[125:146] = 6.0
    for k in (1, 2, 3):
        feed(det, ctl, k, wall)
    assert ctl.mode in ("CRUISE", "AVOID") and len(cmds) == 3
    modes = []
    for k in (4, 5, 6):  # the detector is gone; odometry and scan keep coming
        feed(det, ctl, k, wall, detector=False)
        ctl._on_timer(time.monotonic() + 0.03)  # past the half-period wait
        modes.append((ctl.mode, ctl._outcome.level))
    assert modes[0][1] == "WARN" and modes[1][1] == "WARN"  # steps 3's conflicts, 1 and 2 periods old
    assert modes[2] == ("FAILSAFE", "ERROR") and len(cmds) == 6
    assert cmds[-1][1] == lim.v_min_m_s  # own-scan avoidance at v_min
    feed(det, ctl, 7, wall)
    assert ctl.mode != "FAILSAFE" and ctl._outcome.level == "OK"


def test_every_conflicts_message_rejected_fails_safe_like_a_dead_detector(pair):
    det, ctl, cmds = pair
    open_air = np.full(len(ANGLES), np.inf)
    feed(det, ctl, 1, open_air)
    det.pub.publish = lambda m: (setattr(next(f for f in m.fields if f.name == "vx"), "datatype", 2),
                                 ctl._on_conflicts(m))  # uint8 over float64
    for k in (2, 3, 4):
        feed(det, ctl, k, open_air)
        ctl._on_timer(time.monotonic() + 0.03)
    assert ctl.mode == "FAILSAFE" and ctl.sync.counts()["conflicts"][1] == 3
    assert "rejected" in ctl._outcome.reason


def test_dead_detector_near_an_obstacle_does_not_cruise_blindly(pair):
    det, ctl, cmds = pair
    lim = ctl.core.profile.vehicle
    wall = np.full(len(ANGLES), np.inf)
    wall[125:146] = 3.0  # a wall 3 m dead ahead
    feed(det, ctl, 1, wall, detector=False)
    assert cmds == []  # waiting for conflicts
    ctl._on_timer(time.monotonic() + 0.03)
    assert ctl.mode == "FAILSAFE" and len(cmds) == 1
    k, v, w = cmds[0]
    assert k == 50_000_000 and v == lim.v_min_m_s and abs(w) > 0.3  # slows and turns away from the wall
    # no scan either (the last one is 3 periods old): loiter
    ctl._on_odom(convert.odometry(stamp(4), 0.2, 0.0, 0.0, 1.0, 0.0))
    ctl._on_timer(time.monotonic() + 0.03)
    assert cmds[-1][1:] == (lim.v_min_m_s, pytest.approx(0.5 * lim.omega_max_rad_s))
    # the detector comes back
    feed(det, ctl, 5, np.full(len(ANGLES), np.inf))
    assert ctl.mode == "CRUISE" and cmds[-1][0] == 5 * 50_000_000


def test_odd_stamps_are_rejected_without_resetting_and_a_real_jump_resets(pair):
    det, ctl, cmds = pair
    open_air = np.full(len(ANGLES), np.inf)
    for k in (100, 101):
        feed(det, ctl, k, open_air)
    state = ctl.gstate
    for k in (0, 5):  # a zero stamp, an old one: rejected, nothing commanded, state kept
        feed(det, ctl, k, open_air)
    assert [c[0] for c in cmds] == [k * 50_000_000 for k in (100, 101)] and ctl.gstate is state
    assert ctl.odom_check.rejected_counts()["zero"] >= 1 and ctl.odom_check.rejected_counts()["backward"] >= 1
    for k in (6, 7, 8):  # a publisher restarted on its own time base: the third resets
        feed(det, ctl, k, open_air)
    feed(det, ctl, 9, open_air)
    assert [c[0] for c in cmds][-2:] == [8 * 50_000_000, 9 * 50_000_000]


def test_a_second_odometry_source_far_away_is_rejected(pair):
    """A ghost with the same stamps, arriving first: rejected by both nodes, and the real
    message of that stamp is still taken (not mistaken for a duplicate)."""
    det, ctl, cmds = pair
    open_air = np.full(len(ANGLES), np.inf)
    feed(det, ctl, 1, open_air)
    published = []
    real = det.pub.publish
    det.pub.publish = lambda m: (published.append(convert.conflicts_from_cloud(m)[0]), real(m))
    ghost = convert.odometry(stamp(2), 25.0, 25.0, 0.0, 2.0, 0.0)
    ctl._on_odom(ghost)
    det._on_odom(ghost)
    assert ctl.sync.counts()["trigger"][1] == 1 and det.sync.counts()["trigger"][1] == 1
    feed(det, ctl, 2, open_air)
    assert cmds[-1][0] == 2 * 50_000_000 and len(published) == 1
    assert ctl.odom_check.rejected_counts()["jump"] == 1 and det.odom_check.rejected_counts()["jump"] == 1


def test_detector_withholds_conflicts_when_a_required_input_is_stale(ros):
    from uav_fuzzy_nav.detector_node import ConflictDetector
    node = ConflictDetector().started()
    out = []
    node.pub.publish = lambda m: out.append(convert.conflicts_from_cloud(m)[0])
    try:
        empty = convert.intruder_cloud(stamp(1), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0))
        node._on_intruders(empty)
        node._on_odom(convert.odometry(stamp(1), 0.0, 0.0, 0.0, 2.0, 0.0))  # no scan ever
        node._on_timer(time.monotonic() + 0.03)
        assert out == [] and node.withheld == 1
    finally:
        node.destroy_node()


def test_detector_drops_intruder_tracks_after_the_timeout(ros):
    from uav_fuzzy_nav.detector_node import ConflictDetector
    node = ConflictDetector().started()
    out = []
    node.pub.publish = lambda m: out.append(convert.conflicts_from_cloud(m)[0])
    try:
        node._on_intruders(convert.intruder_cloud(stamp(1), np.array([[6.0, 0.0]]), np.array([[-1.0, 0.0]]),
                                                  np.array([0.5]), np.array([7.0])))
        node._on_scan(convert.laser_scan(stamp(1), ANGLES, np.full(len(ANGLES), np.inf), 10.0))
        node._on_odom(convert.odometry(stamp(1), 0.0, 0.0, 0.0, 2.0, 0.0))
        assert (out[-1][:, F["kind"]] == 1).sum() == 1
        node.tracks.heard_ns -= int(1.5e9)  # last heard 1.5 s ago (timeout 1 s)
        node._on_intruders(convert.intruder_cloud(stamp(2), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0),
                                                  np.zeros(0)))
        node._on_scan(convert.laser_scan(stamp(2), ANGLES, np.full(len(ANGLES), np.inf), 10.0))
        node._on_odom(convert.odometry(stamp(2), 0.1, 0.0, 0.0, 2.0, 0.0))
        assert len(out) == 2 and (out[-1][:, F["kind"]] == 1).sum() == 0 and len(node.tracks) == 0
    finally:
        node.destroy_node()


def test_without_conflicts_an_intruder_known_from_the_own_tracks_is_still_resolved(pair):
    """Degraded mode runs the detection core on the controller's own intruder tracks: an
    intruder head-on is resolved even though no conflicts message arrives."""
    det, ctl, cmds = pair
    open_air = np.full(len(ANGLES), np.inf)
    feed(det, ctl, 1, open_air)
    k = 4  # the conflicts of step 1 are 3 periods old: stale
    ctl._on_intruders(convert.intruder_cloud(stamp(k), np.array([[0.2 + 6.0, 0.3]]), np.array([[-1.5, 0.0]]),
                                             np.array([0.5]), np.array([4.0])))
    feed(det, ctl, k, open_air, detector=False)
    ctl._on_timer(time.monotonic() + 0.03)
    assert ctl.mode == "FAILSAFE" and ctl._outcome.critical == "intruder:4", ctl._outcome
    assert "resolving intruder 4" in ctl._outcome.reason and abs(cmds[-1][2]) > 0.1


def test_a_frozen_odometry_sent_again_goes_stale_and_loiters(pair):
    """Real time: the same odometry message again and again is no new state; FAILSAFE comes
    as if it had stopped (a re-sent stamp is answered again only in lockstep)."""
    det, ctl, cmds = pair
    open_air = np.full(len(ANGLES), np.inf)
    feed(det, ctl, 1, open_air)
    frozen = convert.odometry(stamp(1), 0.1, 0.0, 0.0, 2.0, 0.0)
    t0 = ctl.sync.trigger.last_accepted_s
    n = len(cmds)
    for _ in range(5):
        ctl._on_odom(frozen)
    assert len(cmds) == n  # nothing re-published for a repeated stamp
    ctl._last_cmd_wall = t0
    ctl._on_timer(t0 + 0.13)
    assert ctl.mode == "FAILSAFE" and cmds[-1][1:] == (ctl.lim.v_min_m_s, pytest.approx(0.5 * ctl.lim.omega_max_rad_s))


def test_one_odometry_stamp_slightly_ahead_does_not_reset_the_guidance_state(pair):
    det, ctl, cmds = pair
    open_air = np.full(len(ANGLES), np.inf)
    for k in (1, 2):
        feed(det, ctl, k, open_air)
    ctl._on_odom(convert.odometry(convert.ns_to_stamp(2 * 50_000_000 + 150_000_000), 0.2, 0.0, 0.0, 2.0, 0.0))
    resets = ctl.odom_check.guard.counts["RESET"]
    for k in (3, 4, 5, 6):  # the real stream goes on
        feed(det, ctl, k, open_air)
    assert ctl.odom_check.guard.counts["RESET"] == resets


def test_a_flood_of_triggers_beyond_the_buffer_never_crashes_the_step(pair):
    det, ctl, cmds = pair
    for k in range(1, 200):  # more odometry than the 64 kept, none of them answered yet
        ctl._on_odom(convert.odometry(stamp(k), 0.1 * k, 0.0, 0.0, 2.0, 0.0))
    ctl._on_timer(time.monotonic() + 0.03)
    assert all(s in ctl.sync.trigger.messages for s in ctl.sync.pending())
