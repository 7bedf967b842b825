"""Property-based bad input into the traffic node's handlers (hypothesis, in process): wild
odometry, fixes, geodetic clouds (extreme values, truncated data, missing fields) and
ADSB_VEHICLE messages with any value their MAVLink field types allow. Every handler returns
(the node stays up), and every intruders cloud it publishes decodes with every row within the
wire's bounds (nothing the detector would have to drop)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
import rclpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter
from sensor_msgs.msg import NavSatFix, PointCloud2, PointField

from uav_fuzzy_nav.ros import convert
from uav_fuzzy_nav.wire import INTRUDER_BOUNDS, TRAFFIC_FIELDS, row_ok

wild = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(
    [0.0, -0.0, 90.0, -90.0, 180.0, -180.0, 1e300, -1e300, math.nan, math.inf, -math.inf, 2.0**32, -1.0]))
near_lat, near_lon = st.floats(46.9, 47.1), st.floats(7.9, 8.1)
value = st.one_of(wild, st.floats(-1e4, 1e4))


def cloud(rows, n_fields=8, cut=None) -> PointCloud2:
    data = np.asarray(rows, dtype="<f8").reshape(-1, 8)
    msg = PointCloud2()
    msg.height, msg.width = 1, len(data)
    msg.fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
                  for i, n in enumerate(TRAFFIC_FIELDS[:n_fields])]
    msg.point_step, msg.row_step = 64, 64 * len(data)
    msg.data = data.tobytes()[:cut] if cut is not None else data.tobytes()
    return msg


@st.composite
def traffic(draw):
    n = draw(st.integers(0, 6))
    rows = [[draw(st.one_of(st.integers(0, 2**24), value)), draw(st.one_of(near_lat, value)),
             draw(st.one_of(near_lon, value))] + [draw(value) for _ in range(5)] for _ in range(n)]
    return ("traffic", cloud(rows, n_fields=draw(st.sampled_from([8, 8, 8, 5])),
                             cut=draw(st.sampled_from([None, None, None, 0, 13]))))


@st.composite
def adsb(draw):
    ints = {"ICAO_address": st.integers(0, 2**32 - 1), "lat": st.integers(-2**31, 2**31 - 1),
            "lon": st.integers(-2**31, 2**31 - 1), "altitude": st.integers(-2**31, 2**31 - 1),
            "heading": st.integers(0, 2**16 - 1), "hor_velocity": st.integers(0, 2**16 - 1),
            "ver_velocity": st.integers(-2**15, 2**15 - 1), "tslc": st.integers(0, 255), "flags": st.integers(0, 2**16 - 1)}
    near = {"lat": st.integers(469_000_000, 471_000_000), "lon": st.integers(79_000_000, 81_000_000)}
    fields = {k: draw(st.one_of(near[k], v) if k in near else v) for k, v in ints.items()}
    return ("adsb", (draw(st.floats(-5.0, 5.0)), SimpleNamespace(**fields)))


@st.composite
def odom(draw):
    msg = convert.odometry(convert.ns_to_stamp(draw(st.integers(0, 10**12))), draw(value), draw(value), 0.0, 1.0, 0.0,
                           frame=draw(st.sampled_from(["map", "", "odom"])))
    msg.pose.pose.position.z = draw(value)
    return ("odom", msg)


@st.composite
def fix(draw):
    f = NavSatFix()
    f.status.status = draw(st.sampled_from([-1, 0, 1, 2]))
    f.latitude, f.longitude, f.altitude = draw(value), draw(value), draw(value)
    return ("fix", f)


messages = st.lists(st.one_of(traffic(), adsb(), odom(), fix()), min_size=1, max_size=12)


class FakeLink:
    url, received, overflowed, errors = "fake", 0, 0, []

    def __init__(self):
        self.pending = []

    def drain(self):
        out, self.pending = self.pending, []
        return out

    def close(self):
        pass


@pytest.fixture(scope="module", params=["parameters", "first_fix", "topic"])
def node(request):
    rclpy.init()
    from uav_fuzzy_nav.traffic_node import TrafficNode
    overrides = [Parameter("origin_source", value=request.param), Parameter("origin_lat_deg", value=47.0),
                 Parameter("origin_lon_deg", value=8.0), Parameter("origin_alt_m", value=400.0)]
    n = TrafficNode(parameter_overrides=overrides).started()
    n.sent = []
    n.pub.publish = n.sent.append
    n.link = FakeLink()
    yield n
    n.link = None
    n.destroy_node()
    rclpy.try_shutdown()


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(messages)
def test_the_traffic_node_survives_any_input_and_publishes_only_valid_rows(node, msgs):
    node.sent.clear()
    handlers = {"traffic": node.guard("traffic", node._on_traffic), "odom": node.guard("odom", node._on_odom),
                "fix": node.guard("fix", node._on_fix)}
    for kind, msg in msgs:
        if kind == "adsb":
            dt, m = msg
            node.link.pending.append((node._now_s() + dt, m))
        else:
            handlers[kind](msg)  # must not raise
    node._on_timer()
    for m in node.sent:
        rows, dropped = convert.intruders_from_cloud(m, world=m.header.frame_id)
        assert dropped == 0 and row_ok(rows, INTRUDER_BOUNDS).all()
