"""The detector publishes ``bands`` (sensor_msgs/PointCloud2) and ``bands_markers`` that a plain
rclpy subscriber reads over DDS, decoding the cloud with numpy from its own field list (nothing
of ours imported for the decoding): the detector node is built in-process and fed a head-on
encounter through its handlers."""
import os

import time  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import PointCloud2, PointField  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from uav_fuzzy_nav.bands import continuous_margin  # noqa: E402  (the expected figure, not decoding)
from uav_fuzzy_nav.perception import scan_angles  # noqa: E402  (feeding the node, not decoding)
from uav_fuzzy_nav.profile import SensingConfig  # noqa: E402
from uav_fuzzy_nav.ros import convert  # noqa: E402

ANGLES = scan_angles(SensingConfig())
NUMPY_TYPES = {PointField.FLOAT32: "<f4", PointField.FLOAT64: "<f8"}


def decode(msg: PointCloud2) -> np.ndarray:
    """What a foreign stack does: a numpy structured dtype from the message's own fields."""
    assert not msg.is_bigendian and msg.height == 1
    dtype = np.dtype({"names": [f.name for f in msg.fields], "formats": [NUMPY_TYPES[f.datatype] for f in msg.fields],
                      "offsets": [f.offset for f in msg.fields], "itemsize": msg.point_step})
    return np.frombuffer(bytes(msg.data), dtype=dtype, count=msg.width)


@pytest.fixture
def graph():
    rclpy.init()
    from uav_fuzzy_nav.detector_node import ConflictDetector
    det = ConflictDetector().started()
    probe = rclpy.create_node(f"bands_probe_{os.getpid()}")
    got = {"bands": [], "bands_markers": []}
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    probe.create_subscription(PointCloud2, "bands", got["bands"].append, qos)
    probe.create_subscription(MarkerArray, "bands_markers", got["bands_markers"].append, qos)
    yield det, probe, got
    probe.destroy_node()
    det.destroy_node()
    rclpy.try_shutdown()


def _spin_until(nodes, done, timeout_s=15.0):
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        for n in nodes:
            rclpy.spin_once(n, timeout_sec=0.02)
    return done()


def _step(det, ns: int, intruder_x: float) -> None:
    stamp = convert.ns_to_stamp(ns)
    det._on_intruders(convert.intruder_cloud(stamp, np.array([[intruder_x, 0.0]]), np.array([[-1.0, 0.0]]),
                                             np.array([0.5]), np.array([7.0])))
    det._on_scan(convert.laser_scan(stamp, ANGLES, np.full(len(ANGLES), np.inf), 10.0))
    det._on_odom(convert.odometry(stamp, 0.0, 0.0, 0.0, 2.0, 0.0))


def test_a_plain_subscriber_reads_the_bands_of_a_head_on_encounter(graph):
    det, probe, got = graph
    assert _spin_until([det, probe], lambda: det.pub_bands.get_subscription_count() > 0
                       and det.pub_bands_markers.get_subscription_count() > 0), "the probe never matched"
    _step(det, 5_000_000_000, 10.0)  # head-on at the sensing range, closing at 3 m/s
    assert _spin_until([det, probe], lambda: got["bands"] and got["bands_markers"]), got
    msg = got["bands"][0]
    assert msg.header.frame_id == "map" and convert.stamp_to_ns(msg.header.stamp) == 5_000_000_000
    names = [f.name for f in msg.fields]
    assert names == ["x", "y", "z", "kind", "x_f64", "y_f64", "heading", "speed", "conflict", "time_to_los",
                     "min_separation"]
    assert [(f.offset, f.datatype) for f in msg.fields[:3]] == [(0, PointField.FLOAT32), (4, PointField.FLOAT32),
                                                                (8, PointField.FLOAT32)]
    assert [f.offset for f in msg.fields[3:]] == list(range(16, 80, 8)) and msg.point_step == 80  # docs/ros-interface.md table
    assert all(f.datatype == PointField.FLOAT64 for f in msg.fields[3:]) and msg.height == 1 and msg.is_dense
    rows = decode(msg)
    head, speed = rows[rows["kind"] == 0], rows[rows["kind"] == 1]
    assert len(head) == 72 and len(speed) == 11
    assert np.isfinite(rows["x"]).all() and np.isfinite(rows["heading"]).all()
    deg = np.degrees(head["heading"])
    ahead, beam = head[np.argmin(np.abs(deg))], head[np.abs(np.abs(deg) - 90.0) < 1e-6]
    margin = continuous_margin(0.05, 0.3, np.radians(30.0), 2.0)  # agile's Table 3 lag, dt and limits: 5.9 mm
    assert ahead["conflict"] == 1.0 and ahead["time_to_los"] == pytest.approx((10.0 - 3.0 - margin) / 3.0, abs=1e-6)
    assert len(beam) == 2 and (beam["conflict"] == 0.0).all() and np.isinf(beam["time_to_los"]).all()
    assert ahead["min_separation"] == pytest.approx(0.0, abs=1e-6) and (beam["min_separation"] >= 3.0).all()
    red = np.abs(deg[head["conflict"] == 1.0])
    assert red.max() < 90.0  # the conflicting headings are those toward the intruder
    # the fan: straight on, 2 m/s for the 10 s look-ahead; the float64 twin is the exact value
    assert (ahead["x"], ahead["y"]) == pytest.approx((20.0, 0.0), abs=1e-4)
    assert ahead["x_f64"] == pytest.approx(20.0, abs=1e-9)
    assert (speed["conflict"] == 1.0).all()  # no speed on the present heading gets past a head-on intruder
    assert np.allclose(speed["heading"], 0.0) and np.allclose(head["speed"], 2.0)
    arcs = got["bands_markers"][0].markers[0]
    assert arcs.header.frame_id == "map" and len(arcs.points) == len(arcs.colors) == 4 * 72
    reds = sum(c.r == 1.0 for c in arcs.colors) // 4
    assert reds == int(head["conflict"].sum())
    # publish_bands false: conflicts go on, bands stop
    assert det.set_parameters([Parameter("publish_bands", value=False)])[0].successful
    n, published = len(got["bands"]), det.published
    _step(det, 5_050_000_000, 9.85)
    _spin_until([det, probe], lambda: False, timeout_s=0.5)
    assert det.published == published + 1 and len(got["bands"]) == n


def test_bands_rows_out_of_the_wire_bounds_are_not_sent(graph):
    det, _, _ = graph
    sent = []
    det.pub_bands.publish = sent.append
    det.pub_bands.get_subscription_count = lambda: 1  # a stand-in reader (bands are computed for readers only)
    stamp = convert.ns_to_stamp(5_000_000_000)
    det._on_intruders(convert.intruder_cloud(stamp, np.array([[5.0, 0.0]]), np.array([[-1.0, 0.0]]), np.array([0.5]),
                                             np.array([1.0])))
    det._on_scan(convert.laser_scan(stamp, ANGLES, np.full(len(ANGLES), np.inf), 10.0))
    # at the position bound: the fan end points east of the UAV lie beyond it; those rows are dropped and counted
    det._on_odom(convert.odometry(stamp, convert.MAX_POSITION_M, 0.0, 0.0, 2.0, 0.0))
    assert len(sent) == 1 and convert.bands_from_cloud(sent[0])[0].shape[0] < 83
    assert det.rows_dropped["bands_out"] > 0


def test_a_failure_in_the_bands_never_withholds_the_conflicts(graph):
    det, _, _ = graph
    conflicts, bands = [], []
    det.pub.publish, det.pub_bands.publish = conflicts.append, bands.append
    det.pub_bands.get_subscription_count = lambda: 1

    def broken(*_):
        raise RuntimeError("boom")
    det._bands = broken
    _step(det, 5_000_000_000, 10.0)
    assert len(conflicts) == 1 and not bands and det.withheld == 0


def test_the_bands_are_computed_only_while_a_reader_subscribes(graph):
    """No reader of ``bands`` or ``bands_markers``: no bands computed (the conflicts still go out);
    a reader of either: computed and sent."""
    det, _, _ = graph
    conflicts, bands, calls = [], [], []
    det.pub.publish, det.pub_bands.publish = conflicts.append, bands.append
    real = det._bands
    det._bands = lambda *a, **k: (calls.append(1), real(*a, **k))[1]
    readers = {"bands": 0, "markers": 0}
    det.pub_bands.get_subscription_count = lambda: readers["bands"]
    det.pub_bands_markers.get_subscription_count = lambda: readers["markers"]
    _step(det, 5_000_000_000, 10.0)
    assert len(conflicts) == 1 and not calls and not bands
    readers["markers"] = 1
    _step(det, 5_050_000_000, 10.0)
    assert len(conflicts) == 2 and len(calls) == 1 and len(bands) == 1
    readers["markers"], readers["bands"] = 0, 1
    _step(det, 5_100_000_000, 10.0)
    assert len(conflicts) == 3 and len(calls) == 2 and len(bands) == 2
