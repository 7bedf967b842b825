"""The live Foxglove view (uav_fuzzy_sim.liveview), launch_testing style: processes started by a
fixture, a WebSocket client asserting with timeouts, everything torn down.

1. A plain rclpy publisher (a subprocess) publishes every topic of the contract (best-effort
   scan, latched mission/world_markers/nav_mode, /clock at 1000 s + k x 50 ms) and
   ``python -m uav_fuzzy_sim.liveview`` serves them; a client checks the advertised channels
   (ros2msg schemas, cdr), that the view subscribes only on demand, that every channel's payload
   is the published message (rclpy deserializes it; an independent ros2msg decoder, mcap_ros2,
   decodes it with the advertised schema to the same values), that /tf is the odometry's
   pose, that log times are sim time, that a second client gets the latched messages and that
   the view lost nothing.
2. ``bringup --foxglove PORT`` on a short real-time scenario: the view serves the real graph
   during the run and is gone afterwards.
3. The layout file parses and references only topics the view advertises.
"""
from __future__ import annotations

import asyncio
import json
import math
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from uav_fuzzy_sim.graph import liveview

SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk 0.30.3's server accepts (foxglove.websocket.v1: HTTP 400)
LAYOUT = Path(__file__).resolve().parents[2] / "foxglove" / "uav_fuzzy_nav.layout.json"
EXPECTED_TYPES = {
    "/odom": "nav_msgs/msg/Odometry", "/scan": "sensor_msgs/msg/LaserScan",
    "/intruders": "sensor_msgs/msg/PointCloud2", "/conflicts": "sensor_msgs/msg/PointCloud2",
    "/mission": "nav_msgs/msg/Path", "/world_markers": "visualization_msgs/msg/MarkerArray",
    "/conflict_markers": "visualization_msgs/msg/MarkerArray", "/nav_mode": "std_msgs/msg/String",
    "/bands": "sensor_msgs/msg/PointCloud2", "/bands_markers": "visualization_msgs/msg/MarkerArray",
    "/nav_status": "diagnostic_msgs/msg/DiagnosticStatus", "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/cmd_vel": "geometry_msgs/msg/TwistStamped", "/tf": "tf2_msgs/msg/TFMessage",
}
LATCHED = {"/mission", "/world_markers", "/nav_mode"}
T0 = 1000.0  # the publisher's sim time at step 0 (s), far from both 0 and the wall clock
DT = 0.05

PUBLISHER = r'''
import math, sys, time
import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry, Path
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan, PointCloud2, PointField
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray
from uav_fuzzy_nav.ros import qos

T0, DT = %(t0)r, %(dt)r
rclpy.init()
n = rclpy.create_node("fake_graph")
P = lambda t, name, q: n.create_publisher(t, name, q)
pub = dict(clock=P(Clock, "/clock", qos.CLOCK), odom=P(Odometry, "odom", qos.STREAM),
           scan=P(LaserScan, "scan", qos.SENSOR_IN), intruders=P(PointCloud2, "intruders", qos.STREAM),
           conflicts=P(PointCloud2, "conflicts", qos.STREAM), mission=P(Path, "mission", qos.LATCHED),
           world=P(MarkerArray, "world_markers", qos.LATCHED), cmarkers=P(MarkerArray, "conflict_markers", qos.DISPLAY),
           bands=P(PointCloud2, "bands", qos.STREAM), bmarkers=P(MarkerArray, "bands_markers", qos.DISPLAY),
           mode=P(String, "nav_mode", qos.LATCHED), status=P(DiagnosticStatus, "nav_status", qos.STREAM),
           diag=P(DiagnosticArray, "/diagnostics", qos.DIAGNOSTICS), cmd=P(TwistStamped, "cmd_vel", qos.STREAM))

def cloud(stamp, rows):
    names = ["x", "y", "vx", "vy", "radius", "id"]
    c = PointCloud2(height=1, width=len(rows), is_bigendian=False, point_step=8 * len(names), is_dense=True)
    c.header.stamp, c.header.frame_id = stamp, "map"
    c.fields = [PointField(name=f, offset=8 * i, datatype=PointField.FLOAT64, count=1) for i, f in enumerate(names)]
    c.row_step = c.point_step * c.width
    c.data = np.asarray(rows, dtype="<f8").tobytes()
    return c

path = Path(); path.header.frame_id = "map"
for x, y in ((30.0, 0.0), (60.0, 2.0), (90.0, 0.0)):
    p = PoseStamped(); p.header.frame_id = "map"; p.pose.position.x, p.pose.position.y = x, y; p.pose.orientation.w = 1.0
    path.poses.append(p)
pub["mission"].publish(path)
m = Marker(ns="obstacles", id=7, type=Marker.CYLINDER, action=Marker.ADD); m.header.frame_id = "map"
m.pose.position.x = 75.0; m.pose.orientation.w = 1.0; m.scale.x = m.scale.y = 4.0; m.scale.z = 1.0; m.color.r = m.color.a = 1.0
pub["world"].publish(MarkerArray(markers=[m]))
pub["mode"].publish(String(data="WAITING"))
pub["mode"].publish(String(data="CRUISE"))
print("publishing", flush=True)
k = 0
while rclpy.ok():
    t = T0 + k * DT
    c = Clock(); c.clock.sec = int(t); c.clock.nanosec = int(round((t - int(t)) * 1e9)); stamp = c.clock
    pub["clock"].publish(c)
    o = Odometry(); o.header.stamp, o.header.frame_id, o.child_frame_id = stamp, "map", "base_link"
    psi = 0.01 * k
    o.pose.pose.position.x, o.pose.pose.position.y = 0.1 * k, -0.05 * k
    o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(psi / 2), math.cos(psi / 2)
    o.twist.twist.linear.x = 2.0
    pub["odom"].publish(o)
    s = LaserScan(angle_min=-math.radians(135), angle_max=math.radians(135), angle_increment=math.radians(1),
                  range_min=0.0, range_max=10.0)
    s.header.stamp, s.header.frame_id = stamp, "base_link"
    s.ranges = [float("inf")] * 271; s.ranges[135] = 5.0 + 0.001 * (k %% 1000)
    pub["scan"].publish(s)
    pub["intruders"].publish(cloud(stamp, [[20.0 - 0.1 * k, 1.0, -2.0, 0.0, 0.5, 3.0]]))
    pub["conflicts"].publish(cloud(stamp, [[15.0, 0.5, 0.0, 0.0, 0.0, float(k)]]))
    cm = Marker(ns="field_of_regard", id=0, type=Marker.LINE_STRIP, action=Marker.ADD); cm.header.stamp, cm.header.frame_id = stamp, "map"
    cm.scale.x = 0.05; cm.color.g = cm.color.a = 1.0; cm.pose.orientation.w = 1.0
    pub["cmarkers"].publish(MarkerArray(markers=[cm]))
    pub["bands"].publish(cloud(stamp, [[1.0, 2.0, 0.0, 0.0, 0.0, float(k)]]))
    pub["bmarkers"].publish(MarkerArray(markers=[cm]))
    st = DiagnosticStatus(level=DiagnosticStatus.OK, name="fuzzy_controller", message="ok",
                          values=[KeyValue(key="stamp_ns", value=str(int(round(t * 1e9)))), KeyValue(key="mode", value="CRUISE")])
    pub["status"].publish(st)
    d = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name="/uav_sim", message="k=%%d" %% k)]); d.header.stamp = stamp
    pub["diag"].publish(d)
    cmd = TwistStamped(); cmd.header.stamp, cmd.header.frame_id = stamp, "base_link"
    cmd.twist.linear.x, cmd.twist.angular.z = 1.0 + 0.001 * (k %% 1000), -0.25
    pub["cmd"].publish(cmd)
    k += 1
    deadline = time.monotonic() + DT
    while time.monotonic() < deadline:
        rclpy.spin_once(n, timeout_sec=max(0.0, deadline - time.monotonic()))
''' % dict(t0=T0, dt=DT)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ros_env() -> dict[str, str]:
    """This pytest process's leased domain (uav_fuzzy_nav.testing), localhost only, unbuffered."""
    env = dict(os.environ)
    env.update(PYTHONUNBUFFERED="1")
    return env


def stop_all(procs: list[subprocess.Popen]) -> None:
    """SIGINT, then SIGKILL, to each process group; waits for every one."""
    for sig, wait in ((signal.SIGINT, 5.0), (signal.SIGKILL, 2.0)):
        for p in procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
        for p in procs:
            try:
                p.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                pass


def parse_frame(frame: bytes) -> tuple[int, int, bytes]:
    """messageData: opcode 0x01, uint32 subscription id, uint64 log time (ns), payload."""
    assert frame[0] == 0x01, f"unexpected binary opcode {frame[0]:#x}"
    sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
    return sub_id, log_time, frame[13:]


class Client:
    """A minimal Foxglove WebSocket client (the `websockets` library)."""

    def __init__(self, port: int):
        self.port = port
        self.server_info = None
        self.channels: dict[str, dict] = {}  # topic -> advertised channel
        self.sub_topic: dict[int, str] = {}
        self.frames: dict[str, list[tuple[int, bytes]]] = {}
        self.text: list[dict] = []
        self.ws = None
        self.closed_at = None

    async def connect(self, timeout_s: float) -> None:
        import websockets
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.ws = await websockets.connect(f"ws://127.0.0.1:{self.port}", subprotocols=[SUBPROTOCOL],
                                                   max_size=None)
                return
            except OSError:
                if time.monotonic() > deadline:
                    raise
                await asyncio.sleep(0.2)

    async def pump(self, until, timeout_s: float) -> bool:
        """Read messages until ``until(self)`` or the timeout; True if reached."""
        import websockets
        deadline = time.monotonic() + timeout_s
        while not until(self):
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                msg = await asyncio.wait_for(self.ws.recv(), timeout=min(left, 0.5))
            except asyncio.TimeoutError:
                continue
            except websockets.exceptions.ConnectionClosed:  # the server went away: what came is all
                self.closed_at = time.monotonic()
                return until(self)
            if isinstance(msg, str):
                j = json.loads(msg)
                self.text.append(j)
                if j["op"] == "serverInfo":
                    self.server_info = j
                elif j["op"] == "advertise":
                    for c in j["channels"]:
                        self.channels[c["topic"]] = c
                elif j["op"] == "unadvertise":
                    for cid in j["channelIds"]:
                        self.channels = {t: c for t, c in self.channels.items() if c["id"] != cid}
            else:
                sub_id, log_time, payload = parse_frame(msg)
                self.frames.setdefault(self.sub_topic[sub_id], []).append((log_time, payload))
        return True

    async def subscribe(self, topics) -> None:
        subs = []
        for topic in topics:
            sub_id = len(self.sub_topic) + 1
            self.sub_topic[sub_id] = topic
            subs.append({"id": sub_id, "channelId": self.channels[topic]["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def close(self) -> None:
        if self.ws is not None:
            await self.ws.close()


def view_subscribers(probe, topic: str) -> int:
    return sum(1 for i in probe.get_subscriptions_info_by_topic(topic) if i.node_name == "foxglove_liveview")


def decode_with_schema(channel: dict, payload: bytes):
    """Decode with the advertised ros2msg schema by an independent implementation (mcap_ros2,
    what Foxglove-compatible tools use), not by the message classes the view used."""
    from mcap_ros2._dynamic import generate_dynamic
    return generate_dynamic(channel["schemaName"], channel["schema"])[channel["schemaName"]](payload)


def stamp_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


@pytest.fixture
def fake_graph_and_view(tmp_path):
    script = tmp_path / "fake_graph.py"
    script.write_text(PUBLISHER)
    port = free_port()
    env = ros_env()
    procs = []
    try:
        procs.append(subprocess.Popen([sys.executable, str(script)], env=env, start_new_session=True,
                                      stdout=open(tmp_path / "fake_graph.log", "w"), stderr=subprocess.STDOUT))
        procs.append(subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.liveview", "--port", str(port)], env=env,
                                      start_new_session=True, stdout=open(tmp_path / "liveview.log", "w"),
                                      stderr=subprocess.STDOUT))
        yield port, procs, tmp_path
    finally:
        stop_all(procs)
        assert all(p.poll() is not None for p in procs), "a process was left running"


def test_liveview_serves_the_contract(fake_graph_and_view, monkeypatch):
    import rclpy
    from rclpy.serialization import deserialize_message
    port, procs, tmp = fake_graph_and_view
    ctx = rclpy.Context()
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init(context=ctx, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    probe = rclpy.create_node("liveview_probe", context=ctx)

    async def scenario():
        import websockets
        c = Client(port)
        await c.connect(timeout_s=20.0)
        with pytest.raises(websockets.exceptions.InvalidStatus):  # the SDK's server refuses the old subprotocol
            await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.websocket.v1"])
        assert await c.pump(lambda c: set(EXPECTED_TYPES) <= set(c.channels), 20.0), (
            f"advertised {sorted(c.channels)}, expected {sorted(EXPECTED_TYPES)}; log: "
            f"{(tmp / 'liveview.log').read_text()}")
        assert c.server_info is not None and c.server_info["name"] == "uav_fuzzy_nav"
        assert set(c.channels) == set(EXPECTED_TYPES), "only the contract's topics and /tf are served"
        for topic, ch in c.channels.items():
            assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg", ch
            assert ch["schemaName"] == EXPECTED_TYPES[topic], ch
            assert ch["schema"] == liveview.ros2msg_schema(EXPECTED_TYPES[topic])
        # subscriptions on demand: nothing subscribed before a client subscribes
        assert view_subscribers(probe, "/odom") == 0 and view_subscribers(probe, "/scan") == 0
        await c.subscribe(sorted(c.channels))
        want = lambda c: all(len(c.frames.get(t, [])) >= (1 if t in LATCHED else 5) for t in EXPECTED_TYPES)  # noqa: E731
        ok = await c.pump(want, 20.0)
        assert ok, {t: len(c.frames.get(t, [])) for t in EXPECTED_TYPES}
        # the frames came, so the view's subscriptions exist; the probe learns of them by discovery,
        # which may lag on a busy machine: wait for it (with a deadline) rather than look once
        deadline = time.monotonic() + 15.0
        while not (view_subscribers(probe, "/odom") == 1 and view_subscribers(probe, "/scan") == 1) \
                and time.monotonic() < deadline:
            await asyncio.sleep(0.1)
        assert view_subscribers(probe, "/odom") == 1 and view_subscribers(probe, "/scan") == 1
        # a second client, late: the latched topics reach it too (sent again by the view)
        c2 = Client(port)
        await c2.connect(timeout_s=5.0)
        assert await c2.pump(lambda c: LATCHED <= set(c.channels), 5.0)
        await c2.subscribe(sorted(LATCHED))
        assert await c2.pump(lambda c: all(c.frames.get(t) for t in LATCHED), 10.0), c2.frames.keys()
        await c2.close()
        await c.close()
        return c, c2

    try:
        c, c2 = asyncio.run(scenario())
        # every client gone: the view drops its subscriptions again
        deadline = time.monotonic() + 5.0
        while view_subscribers(probe, "/odom") and time.monotonic() < deadline:
            time.sleep(0.1)
        assert view_subscribers(probe, "/odom") == 0
    finally:
        probe.destroy_node()
        rclpy.shutdown(context=ctx)

    from uav_fuzzy_sim.graph.liveview import msg_class
    def deserialize(topic, payload):
        if topic == "/tf":  # no tf2_msgs wheel: rosbags' typestore reads it
            return liveview.typestore().deserialize_cdr(payload, liveview.TF_TYPE)
        return deserialize_message(payload, msg_class(EXPECTED_TYPES[topic]))

    decoded = {t: [(lt, deserialize(t, p)) for lt, p in c.frames[t]] for t in EXPECTED_TYPES}
    # payloads are the published messages (the publisher's deterministic content of step k)
    for lt, o in decoded["/odom"]:
        k = round((stamp_s(o.header.stamp) - T0) / DT)
        assert (o.header.frame_id, o.child_frame_id) == ("map", "base_link")
        assert o.pose.pose.position.x == pytest.approx(0.1 * k) and o.pose.pose.position.y == pytest.approx(-0.05 * k)
        # log time = sim time (the /clock of about the same step), neither 0 nor wall time
        assert abs(lt * 1e-9 - stamp_s(o.header.stamp)) <= 4 * DT, (lt, o.header.stamp)
    for lt, s in decoded["/scan"]:  # a best-effort publisher
        k = round((stamp_s(s.header.stamp) - T0) / DT)
        assert len(s.ranges) == 271 and s.ranges[135] == pytest.approx(5.0 + 0.001 * (k % 1000), abs=1e-5)
        assert math.isinf(s.ranges[0])
    for _, cl in decoded["/intruders"]:
        import numpy as np
        k = round((stamp_s(cl.header.stamp) - T0) / DT)
        row = np.frombuffer(bytes(cl.data), dtype="<f8")
        assert row.tolist() == pytest.approx([20.0 - 0.1 * k, 1.0, -2.0, 0.0, 0.5, 3.0])
    assert [(p.pose.position.x, p.pose.position.y) for p in decoded["/mission"][-1][1].poses] == [
        (30.0, 0.0), (60.0, 2.0), (90.0, 0.0)]
    assert decoded["/world_markers"][-1][1].markers[0].id == 7
    assert decoded["/nav_mode"][-1][1].data == "CRUISE"
    assert decoded["/nav_status"][0][1].values[1].value == "CRUISE"
    assert decoded["/diagnostics"][0][1].status[0].name == "/uav_sim"
    for _, cmd in decoded["/cmd_vel"]:
        assert cmd.twist.angular.z == -0.25
    # /tf: one transform map -> base_link, the odometry's pose at the same stamp
    odom_by_stamp = {stamp_s(o.header.stamp): o for _, o in decoded["/odom"]}
    matched = 0
    for _, tf in decoded["/tf"]:
        (tr,) = tf.transforms
        assert (tr.header.frame_id, tr.child_frame_id) == ("map", "base_link")
        o = odom_by_stamp.get(stamp_s(tr.header.stamp))
        if o is not None:
            matched += 1
            p, q = o.pose.pose.position, o.pose.pose.orientation
            assert (tr.transform.translation.x, tr.transform.translation.y) == (p.x, p.y)
            assert (tr.transform.rotation.z, tr.transform.rotation.w) == (q.z, q.w)
    assert matched >= 3
    # the advertised schema decodes every channel's payload (independent ros2msg decoder) to the same values
    for topic, ch in c.channels.items():
        _, payload = c.frames[topic][-1]
        d = decode_with_schema(ch, payload)
        m = decoded[topic][-1][1]
        if topic == "/odom":
            assert (d.pose.pose.position.x, d.pose.pose.orientation.w) == (m.pose.pose.position.x, m.pose.pose.orientation.w)
        elif topic == "/scan":
            assert list(d.ranges) == list(m.ranges)
        elif topic in ("/intruders", "/conflicts", "/bands"):
            assert bytes(d.data) == bytes(m.data) and [f.name for f in d.fields] == [f.name for f in m.fields]
        elif topic == "/mission":
            assert [p.pose.position.x for p in d.poses] == [p.pose.position.x for p in m.poses]
        elif topic in ("/world_markers", "/conflict_markers", "/bands_markers"):
            assert [(mk.ns, mk.id, mk.type) for mk in d.markers] == [(mk.ns, mk.id, mk.type) for mk in m.markers]
        elif topic == "/nav_mode":
            assert d.data == m.data
        elif topic == "/nav_status":
            assert [(kv.key, kv.value) for kv in d.values] == [(kv.key, kv.value) for kv in m.values]
        elif topic == "/diagnostics":
            assert [(s.name, s.message) for s in d.status] == [(s.name, s.message) for s in m.status]
        elif topic == "/cmd_vel":
            assert (d.twist.linear.x, d.twist.angular.z) == (m.twist.linear.x, m.twist.angular.z)
        elif topic == "/tf":
            assert d.transforms[0].transform.translation.x == m.transforms[0].transform.translation.x
        else:
            raise AssertionError(f"unchecked topic {topic}")
    # the second client got the latched state
    assert deserialize_message(c2.frames["/nav_mode"][-1][1], msg_class("std_msgs/msg/String")).data == "CRUISE"
    # stop the view: it reports its counters and lost nothing
    stop_all(procs[1:])
    assert procs[1].returncode == 0, (tmp / "liveview.log").read_text()
    log = (tmp / "liveview.log").read_text()
    counts = re.search(r"liveview: stopped; (\{.*\})", log)
    assert counts, log
    counts = eval(counts.group(1), {})  # noqa: S307 - our own repr of a dict of ints
    assert counts["/odom"]["forwarded"] >= 5 and all(v["dropped"] == 0 for v in counts.values()), counts
    assert "lost before forwarding" not in log


def test_bringup_foxglove_serves_the_real_graph(tmp_path):
    """bringup --foxglove PORT: the real graph (short real-time scenario) through the view."""
    from rclpy.serialization import deserialize_message

    from uav_fuzzy_nav.configio import kind_dir
    from uav_fuzzy_sim.graph.liveview import msg_class
    sc = yaml.safe_load((kind_dir("scenarios") / "s1_straight.yaml").read_text())
    sc["name"], sc["duration_s"] = "s1_live", 10.0
    (tmp_path / "s1_live.yaml").write_text(yaml.safe_dump(sc))
    port = free_port()
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", str(tmp_path / "s1_live.yaml"),
                             "--clock", "realtime", "--out", str(out), "--foxglove", str(port), "--timeout-s", "40"],
                            env=ros_env(), start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    topics = ["/odom", "/tf", "/mission", "/world_markers", "/cmd_vel", "/scan"]
    try:
        async def watch():
            c = Client(port)
            await c.connect(timeout_s=20.0)
            assert await c.pump(lambda c: set(topics) <= set(c.channels), 20.0), sorted(c.channels)
            assert c.channels["/cmd_vel"]["schemaName"] == "geometry_msgs/msg/Twist"  # real time: unstamped
            await c.subscribe(topics)
            t_sub = time.monotonic()
            assert await c.pump(lambda c: all(len(c.frames.get(t, [])) >= (1 if t in LATCHED else 3) for t in topics), 20.0), \
                ({t: len(c.frames.get(t, [])) for t in topics}, "server closed after",
                 None if c.closed_at is None else c.closed_at - t_sub, (out / "liveview.log").read_text())
            await c.close()
            return c
        c = asyncio.run(watch())
        stdout, _ = proc.communicate(timeout=45)
    finally:
        stop_all([proc])
    assert proc.returncode == 0, stdout
    o = deserialize_message(c.frames["/odom"][-1][1], msg_class("nav_msgs/msg/Odometry"))
    assert o.header.frame_id == "map" and o.pose.pose.position.x > 0.0
    assert abs(c.frames["/odom"][-1][0] * 1e-9 - stamp_s(o.header.stamp)) <= 0.5  # sim time
    assert len(deserialize_message(c.frames["/mission"][-1][1], msg_class("nav_msgs/msg/Path")).poses) == 3
    log = (out / "liveview.log").read_text()
    assert "liveview: stopped" in log, log
    # the view's process is gone with bringup: nothing listens on its port any more
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", port)) != 0


def layout_topics(layout: dict) -> set[str]:
    """Every topic a layout's panels reference (3D topics, message paths, topic fields)."""
    found = set()

    def walk(node, key=None):
        if isinstance(node, dict):
            for k, v in node.items():
                if k == "topics" and isinstance(v, dict):
                    found.update(v)
                walk(v, k)
        elif isinstance(node, list):
            for v in node:
                walk(v, key)
        elif isinstance(node, str) and key in ("value", "topicPath", "topicToRender", "diffTopicPath") and node:
            found.add(re.match(r"(/[^.{\[]*)", node).group(1))

    walk(layout["configById"])
    return found


def test_layout_is_valid_and_uses_served_topics():
    layout = json.loads(LAYOUT.read_text())
    assert {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"} <= set(layout)
    served = {liveview.full_name(t.name, "") for t in liveview.TOPICS} | {liveview.TF_TOPIC}
    used = layout_topics(layout)
    assert used and used <= served, used - served
    assert {"/scan", "/intruders", "/conflicts", "/world_markers", "/conflict_markers", "/mission",
            "/cmd_vel", "/nav_mode", "/diagnostics"} <= used

    def panels(node):
        return [node] if isinstance(node, str) else panels(node["first"]) + panels(node["second"])
    assert sorted(panels(layout["layout"])) == sorted(layout["configById"])  # every panel placed, none missing
    three_d = next(v for k, v in layout["configById"].items() if k.startswith("3D!"))
    assert three_d["followTf"] == "base_link"
    # installed with the package
    from ament_index_python.packages import get_package_share_directory
    installed = Path(get_package_share_directory("uav_fuzzy_sim")) / "foxglove" / LAYOUT.name
    assert json.loads(installed.read_text()) == layout


class _FakeChannel:
    def __init__(self):
        self.logged = []

    def log(self, data, log_time=None):
        self.logged.append((data, log_time))

    def has_sinks(self):
        return True


class _FakeNode:
    class _Clock:
        def now(self):
            class T:
                nanoseconds = 42
            return T()

    def __init__(self):
        self.warnings = []

    def get_clock(self):
        return self._Clock()

    def get_logger(self):
        node = self

        class L:
            def warning(self, text, **kw):
                node.warnings.append(text)
        return L()


class _FakeServer:
    def __init__(self):
        self.statuses = []

    def publish_status(self, text, level, id=None):
        self.statuses.append((text, level, id))


def test_sequence_gaps_are_counted_and_reported():
    """A gap in a publisher's sequence numbers (messages the view's reader queue lost) is counted,
    logged and sent to the clients as a WARNING status; with two publishers it cannot be told
    from interleaving and is not counted."""
    from foxglove import StatusLevel
    view = liveview.LiveView.__new__(liveview.LiveView)
    view.node, view.server, view.tf_channel = _FakeNode(), _FakeServer(), None
    scan = liveview._Served(liveview.TOPICS[1], "/scan", publishers=1, channel=_FakeChannel())
    odom = liveview._Served(liveview.TOPICS[0], "/odom", publishers=2, channel=_FakeChannel())
    view.served = {"scan": scan, "odom": odom}
    for seq in (1, 2, 5, 6):
        view._on_message(scan, b"s%d" % seq, {"publication_sequence_number": seq})
    for seq in (1, 7, 2, 8):
        view._on_message(odom, b"o", {"publication_sequence_number": seq})
    assert scan.dropped == 2 and odom.dropped == 0
    assert [d for d, _ in scan.channel.logged] == [b"s1", b"s2", b"s5", b"s6"] and scan.forwarded == 4
    assert all(t == 42 for _, t in scan.channel.logged)  # log time = the node's clock
    view._report_drops()
    assert view.server.statuses == [("live view: 2 message(s) on /scan lost before forwarding (reader queue full)",
                                      StatusLevel.Warning, "dropped:/scan")]
    assert len(view.node.warnings) == 1
    view._report_drops()  # reported once per new loss
    assert len(view.server.statuses) == 1
