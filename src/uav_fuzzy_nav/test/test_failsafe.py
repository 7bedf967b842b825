"""Stale data in the controller and detector nodes, driven in-process through their handlers
(the watchdog is called with a chosen wall time, so no test waits on the clock)."""
import os

os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import time  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import rclpy  # noqa: E402

from uav_fuzzy_nav.perception import scan_angles  # noqa: E402
from uav_fuzzy_nav.profile import SensingConfig  # noqa: E402
from uav_fuzzy_nav.ros import convert  # noqa: E402
from uav_fuzzy_nav.ros.detection_wire import F  # noqa: E402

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
    det, ctl = ConflictDetector(), FuzzyController()
    cmds = []
    ctl._publish_cmd = lambda st, v, w: cmds.append((convert.stamp_to_ns(st), v, w))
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
    t_last = ctl._last_odom_wall
    # the watchdog runs every 20 ms: at the first tick past odom_timeout_s (0.1 s) it loiters
    ctl._watchdog(t_last + 0.09)
    assert ctl.mode == "CRUISE" and len(cmds) == 1
    ctl._watchdog(t_last + 0.12)
    assert ctl.mode == "FAILSAFE" and len(cmds) == 2
    assert 0.12 <= 3 * lim.dt_s
    _, v, w = cmds[-1]
    assert v == lim.v_min_m_s and w == pytest.approx(0.5 * lim.omega_max_rad_s)
    # once per period, not once per tick
    ctl._last_cmd_wall = time.monotonic()
    ctl._watchdog(time.monotonic() + 0.12)
    assert len(cmds) == 3
    feed(det, ctl, 2, open_air)  # odometry returns
    assert ctl.mode == "CRUISE" and cmds[-1][0] == 2 * 50_000_000


def test_dead_detector_near_an_obstacle_does_not_cruise_blindly(pair):
    det, ctl, cmds = pair
    lim = ctl.core.profile.vehicle
    wall = np.full(len(ANGLES), np.inf)
    wall[125:146] = 3.0  # a wall 3 m dead ahead
    feed(det, ctl, 1, wall, detector=False)
    assert cmds == []  # waiting for conflicts
    ctl._watchdog(ctl._odom_wall[max(ctl._odom)] + 0.11)
    assert ctl.mode == "FAILSAFE" and len(cmds) == 1
    k, v, w = cmds[0]
    assert k == 50_000_000 and v == lim.v_min_m_s and abs(w) > 0.3  # slows and turns away from the wall
    assert ctl.failsafe_steps == 1
    # no scan either: loiter
    ctl._on_odom(convert.odometry(stamp(2), 0.2, 0.0, 0.0, 1.0, 0.0))
    ctl._scan = {}
    ctl._watchdog(ctl._odom_wall[max(ctl._odom)] + 0.11)
    assert cmds[-1][1:] == (lim.v_min_m_s, pytest.approx(0.5 * lim.omega_max_rad_s))
    # the detector comes back
    feed(det, ctl, 3, np.full(len(ANGLES), np.inf))
    assert ctl.mode == "CRUISE" and cmds[-1][0] == 3 * 50_000_000


def test_time_going_backwards_resets_and_control_continues(pair):
    det, ctl, cmds = pair
    open_air = np.full(len(ANGLES), np.inf)
    for k in (10, 11):
        feed(det, ctl, k, open_air)
    feed(det, ctl, 2, open_air)
    assert [c[0] for c in cmds] == [k * 50_000_000 for k in (10, 11, 2)]


def test_detector_drops_intruder_tracks_after_the_timeout(ros):
    from uav_fuzzy_nav.detector_node import ConflictDetector
    node = ConflictDetector()
    out = []
    node.pub.publish = lambda m: out.append(convert.conflicts_from_cloud(m))
    try:
        node._on_intruders(convert.intruder_cloud(stamp(1), np.array([[6.0, 0.0]]), np.array([[-1.0, 0.0]]),
                                                  np.array([0.5]), np.array([7.0])))
        node._on_scan(convert.laser_scan(stamp(1), ANGLES, np.full(len(ANGLES), np.inf), 10.0))
        node._on_odom(convert.odometry(stamp(1), 0.0, 0.0, 0.0, 2.0, 0.0))
        assert (out[-1][:, F["kind"]] == 1).sum() == 1
        row, heard = node._tracks[7]
        node._tracks[7] = (row, heard - int(1.5e9))  # last heard 1.5 s ago (timeout 1 s)
        node.config = node.config.__class__(**{**node.config.__dict__, "sync_inputs": ("scan",)})
        node._on_scan(convert.laser_scan(stamp(2), ANGLES, np.full(len(ANGLES), np.inf), 10.0))
        node._on_odom(convert.odometry(stamp(2), 0.1, 0.0, 0.0, 2.0, 0.0))
        assert len(out) == 2 and (out[-1][:, F["kind"]] == 1).sum() == 0 and 7 not in node._tracks
    finally:
        node.destroy_node()
