"""Property-based bad input (hypothesis): random sequences of malformed, extreme and well-formed
messages into the detector -> controller pair and into the sim's command handler. Every handler
must return normally (the node stays up), every bad message must be counted, and every command
published must be finite and within the Table 3 limits."""
import math
import os

import time  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import rclpy  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402

from uav_fuzzy_nav.fuzzy import FuzzySystem  # noqa: E402
from uav_fuzzy_nav.perception import scan_angles  # noqa: E402
from uav_fuzzy_nav.profile import SensingConfig, load_profile  # noqa: E402
from uav_fuzzy_nav.ros import convert  # noqa: E402

ANGLES = scan_angles(SensingConfig())
LIM = load_profile("agile").vehicle
EXAMPLES = int(os.environ.get("BAD_INPUT_EXAMPLES", "2000"))

wild = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(
    [0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf, 3.0, 12.0]))
sane = st.floats(-20.0, 20.0)
value = st.one_of(sane, sane, wild)
frames = st.sampled_from(["map", "map", "map", "", "odom", "base_link", "earth", "x" * 300])
# mostly a few shared stamps (so that whole steps happen), sometimes anything: time may go backwards
stamps = st.one_of(st.integers(0, 5), st.integers(0, 5), st.integers(0, 10**6)).map(lambda k: k * 50_000_000)
STATS = {"commands": 0, "normal_steps": 0, "examples": 0, "bands": 0}
#: the guard test reads what the property test counted in this process: make test runs each
#: file on one xdist worker, in file order (--dist loadfile)


@st.composite
def table(draw, n: int, width: int):
    """An n x width float table: sane values from a seeded generator, then up to 12 drawn cells
    (wild ones among them) at drawn places, or, now and then, one wild value everywhere. Drawing
    every cell was most of this test's time (like the scan's ranges)."""
    rows = np.random.default_rng(draw(st.integers(0, 2**32 - 1))).uniform(-20.0, 20.0, (n, width))
    if n and draw(st.integers(0, 7)) == 0:
        return np.full((n, width), draw(wild))
    for cell in draw(st.lists(value, max_size=12)) if n else ():
        rows[draw(st.integers(0, n - 1)), draw(st.integers(0, width - 1))] = cell
    return rows


@st.composite
def odometry(draw):
    yaw = draw(st.one_of(st.floats(-4, 4), wild))
    msg = convert.odometry(convert.ns_to_stamp(draw(stamps)), draw(value), draw(value), 0.0, draw(value),
                           draw(value), frame=draw(frames), child=draw(st.sampled_from(["base_link", "", "laser"])))
    q = msg.pose.pose.orientation
    if draw(st.booleans()):
        q.z, q.w = math.sin(yaw / 2) if math.isfinite(yaw) else yaw, math.cos(yaw / 2) if math.isfinite(yaw) else 1.0
    else:
        q.x, q.y, q.z, q.w = (draw(value) for _ in range(4))
    return ("odom", msg)


@st.composite
def scan(draw):
    n = draw(st.sampled_from([len(ANGLES), len(ANGLES), 0, 1, len(ANGLES) - 1, len(ANGLES) + 1, 2000]))
    # plain ranges from a seeded generator, and a few drawn values (wild ones among them) at drawn
    # beams: hypothesis drawing every one of up to 2,000 floats was most of this test's time
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    ranges = list(rng.uniform(0.0, 12.0, n))
    for value_ in draw(st.lists(st.one_of(st.floats(0.0, 12.0), wild), max_size=8)) if n else ():
        ranges[draw(st.integers(0, n - 1))] = value_
    msg = convert.laser_scan(convert.ns_to_stamp(draw(stamps)), ANGLES, np.full(len(ANGLES), np.inf), 10.0,
                             frame=draw(st.sampled_from(["base_link", "base_link", "", "map"])))
    with np.errstate(over="ignore"):
        msg.ranges = [float(np.float32(r)) if math.isfinite(r) or math.isnan(r) else r for r in ranges]
    if draw(st.booleans()):
        msg.angle_min, msg.angle_max = float(draw(st.floats(-4, 4))), float(draw(st.floats(-4, 4)))
    if draw(st.booleans()):
        msg.range_min, msg.range_max = float(draw(st.floats(0, 20))), float(draw(st.floats(0, 20)))
    return ("scan", msg)


@st.composite
def intruders(draw):
    n = draw(st.integers(0, 12))
    rows = draw(table(n, 5))
    ids = np.array(draw(st.lists(st.integers(0, 3), min_size=n, max_size=n)), dtype=float)  # duplicates too
    msg = convert.intruder_cloud(convert.ns_to_stamp(draw(stamps)), rows[:, 0:2], rows[:, 2:4], rows[:, 4], ids,
                                 frame=draw(frames))
    cut = draw(st.sampled_from([None, None, 0, 7, 48]))
    if cut is not None:
        msg.data = bytes(msg.data)[:cut]  # truncated payload
    if draw(st.integers(0, 9)) == 0:
        msg.fields = msg.fields[:3]  # missing fields
    return ("intruders", msg)


@st.composite
def conflicts(draw):
    rows = draw(table(draw(st.integers(0, 8)), len(convert.CONFLICT_FIELDS)))
    return ("conflicts", convert.conflict_cloud(convert.ns_to_stamp(draw(stamps)), rows, frame=draw(frames)))


@st.composite
def mission(draw):
    n = draw(st.integers(0, 4))
    wps = np.array(draw(st.lists(st.lists(value, min_size=2, max_size=2), min_size=n, max_size=n))).reshape(n, 2)
    return ("mission", convert.path(convert.ns_to_stamp(0), wps, frame=draw(frames)))


@st.composite
def tick(draw):
    return ("tick", draw(st.floats(0.0, 3.0)))


@st.composite
def good_step(draw):
    """A well-formed step (mission, intruders, scan, odometry of one stamp) between the bad ones."""
    st_ = convert.ns_to_stamp(draw(stamps))
    ranges = np.where(np.arange(len(ANGLES)) % draw(st.integers(2, 40)) == 0, draw(st.floats(0.5, 9.0)), np.inf)
    n = draw(st.integers(0, 3))
    p = np.array(draw(st.lists(st.lists(sane, min_size=2, max_size=2), min_size=n, max_size=n))).reshape(n, 2)
    v = np.array(draw(st.lists(st.lists(st.floats(-2, 2), min_size=2, max_size=2), min_size=n, max_size=n)))
    x, y, yaw = draw(sane), draw(sane), draw(st.floats(-3.1, 3.1))
    return [("mission", convert.path(st_, np.array([[x + 30.0, y]]))),
            ("intruders", convert.intruder_cloud(st_, p, v.reshape(n, 2), np.full(n, 0.5), np.arange(n, dtype=float))),
            ("scan", convert.laser_scan(st_, ANGLES, ranges, 10.0)),
            ("odom", convert.odometry(st_, x, y, yaw, draw(st.floats(1.0, 2.0)), 0.0))]


single = st.one_of(odometry(), scan(), intruders(), conflicts(), mission(), tick()).map(lambda m: [m])
messages = st.lists(st.one_of(single, single, good_step()), min_size=1, max_size=10).map(
    lambda chunks: [m for chunk in chunks for m in chunk])


@pytest.fixture(scope="module")
def pair():
    rclpy.init()
    from uav_fuzzy_nav.controller_node import FuzzyController
    from uav_fuzzy_nav.detector_node import ConflictDetector
    det, ctl = ConflictDetector().started(), FuzzyController().started()
    sent = []
    ctl.pub_cmd.publish = lambda m: sent.append(m)
    real = det.pub.publish
    det.pub.publish = lambda m: (ctl._on_conflicts(m), real(m))
    det.bands_sent = []
    det.pub_bands.publish = det.bands_sent.append
    det.pub_bands.get_subscription_count = lambda: 1  # the stand-in reader: bands are computed for readers only
    yield det, ctl, sent
    det.destroy_node()
    ctl.destroy_node()
    rclpy.try_shutdown()


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                      HealthCheck.too_slow])
@given(messages)
def test_detector_and_controller_survive_any_input_and_command_within_limits(pair, msgs):
    det, ctl, sent = pair
    sent.clear()
    det.bands_sent.clear()
    for kind, msg in msgs:
        if kind == "tick":
            det._on_timer(time.monotonic() + msg)
            ctl._on_timer(time.monotonic() + msg)
            continue
        targets = {"odom": (det._on_odom, ctl._on_odom), "scan": (det._on_scan, ctl._on_scan),
                   "intruders": (det._on_intruders,), "conflicts": (ctl._on_conflicts,),
                   "mission": (ctl._on_mission,)}[kind]
        for handler in targets:
            handler(msg)  # must not raise
    STATS["examples"] += 1
    STATS["commands"] += len(sent)
    STATS["normal_steps"] += ctl.mode in ("CRUISE", "AVOID", "TRACK")
    for m in sent:
        assert isinstance(m, Twist)
        v, w = m.linear.x, m.angular.z
        assert math.isfinite(v) and math.isfinite(w)
        assert LIM.v_min_m_s <= v <= LIM.v_max_m_s and abs(w) <= LIM.omega_max_rad_s + 1e-12
    STATS["bands"] += len(det.bands_sent)
    for m in det.bands_sent:  # the bands the detector sent are within the wire bounds, every row
        raw = convert._uncloud(m, convert.BANDS_FIELDS)
        assert convert.valid_rows(raw, convert.BANDS_BOUNDS)[1] == 0


def test_the_random_sequences_reached_the_control_step():
    """Guard against a vacuous property: many examples must have produced commands."""
    assert STATS["examples"] >= EXAMPLES // 2
    assert STATS["commands"] >= EXAMPLES // 4 and STATS["normal_steps"] >= 10 \
        and STATS["bands"] >= max(1, EXAMPLES // 400), STATS


def test_each_kind_of_bad_message_is_counted(pair):
    det, ctl, _ = pair
    stamp = convert.ns_to_stamp(1)
    # a mission and an odometry in map first, so that this test does not depend on which test ran
    # before it on this worker: the positions frame is then map (the odom-frame odometry below is
    # refused, the conflicts below are read in map)
    ctl._on_mission(convert.path(stamp, np.array([[50.0, 0.0]])))
    ctl._on_odom(convert.odometry(stamp, 0.0, 0.0, 0.0, 1.0, 0.0))
    d0, c0, dr0, cr0 = det.rejected, ctl.rejected, det.rows_dropped["intruders"], ctl.rows_dropped
    bad_odom = convert.odometry(stamp, math.nan, 0.0, 0.0, 1.0, 0.0)
    det._on_odom(bad_odom)
    ctl._on_odom(convert.odometry(stamp, 0.0, 0.0, 0.0, 1.0, 0.0, frame="odom"))
    ctl._on_odom(convert.odometry(stamp, 1e12, 0.0, 0.0, 1.0, 0.0))
    short = convert.laser_scan(stamp, ANGLES, np.full(len(ANGLES), 5.0), 10.0)
    short.ranges = short.ranges[:5]
    det._on_scan(short)
    cloud = convert.intruder_cloud(stamp, np.array([[1.0, 1.0]]), np.array([[0.0, 0.0]]), np.array([0.5]), np.zeros(1))
    cloud.data = bytes(cloud.data)[:10]
    det._on_intruders(cloud)
    det._on_intruders(convert.intruder_cloud(stamp, np.array([[1e300, 1.0]]), np.zeros((1, 2)), np.array([0.5]),
                                             np.zeros(1)))
    ctl._on_conflicts(convert.conflict_cloud(stamp, np.full((1, len(convert.CONFLICT_FIELDS)), math.nan)))
    ctl._on_conflicts(PointCloud2())
    ctl._on_mission(convert.path(stamp, np.zeros((0, 2))))
    # whole messages: bad odometry, short scan, truncated cloud / two odometries, empty cloud, empty mission
    assert det.rejected - d0 == 3 and ctl.rejected - c0 == 4
    # rows out of bounds are dropped and counted, the message kept
    assert det.rows_dropped["intruders"] - dr0 == 1 and ctl.rows_dropped - cr0 == 1


def test_sim_command_handler_and_fuzzy_entry_points(pair):
    from uav_fuzzy_sim.graph.sim_node import UavSim
    sim = UavSim().started()
    try:
        rng = np.random.default_rng(0)
        specials = [math.nan, math.inf, -math.inf, 1e300, -1e300, -5.0, 0.0]
        for i in range(300):
            t = Twist()
            t.linear.x = float(rng.choice(specials)) if i % 3 else float(rng.normal(0, 10))
            t.angular.z = float(rng.choice(specials)) if i % 5 else float(rng.normal(0, 10))
            sim._on_cmd(t)
            sim._advance()
            u = sim.uav
            assert all(np.isfinite(a).all() for a in (u.x_m, u.y_m, u.psi_rad, u.v_m_s, u.omega_rad_s))
            assert LIM.v_min_m_s <= u.v_m_s[0] <= LIM.v_max_m_s
        assert sim.rejected > 0
    finally:
        sim.destroy_node()
    # the fuzzy core refuses non-finite inputs by name and clips finite extremes to its universes
    fis = FuzzySystem.load("oaflc")
    with pytest.raises(ValueError, match="input d_o is not finite"):
        fis(d_o=math.nan, theta_o1=0.0)
    out = fis(d_o=np.array([-1e300, 1e300]), theta_o1=np.array([1e300, -1e300]))
    assert all(np.isfinite(v).all() for v in out.values())
