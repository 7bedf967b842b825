"""A live Foxglove view of the graph: ``python -m uav_fuzzy_sim.liveview`` (or ``bringup --foxglove``).

``LiveView`` starts foxglove-sdk's WebSocket server (protocol ``foxglove.websocket.v1``) and
serves the graph's topics (docs/ros-interface.md "Topics") as they are: each ROS message is taken serialized
(``raw=True``) and forwarded unchanged on a channel with ``message_encoding="cdr"`` and a
``ros2msg`` schema (the concatenated message definition, as ``ros2 bag`` writes it into MCAP),
so Foxglove decodes it as it would from foxglove_bridge. ``/tf`` (tf2_msgs/msg/TFMessage, map ->
base_link) is synthesized from the odometry, since the graph publishes no tf.

- **Discovery.** A topic is advertised once the graph knows it (a publisher or a subscriber),
  with the type the graph uses (``cmd_vel`` is Twist in real time, TwistStamped in lockstep);
  a topic whose type changes is advertised again under the new type.
- **Subscriptions on demand.** A ROS subscription exists only while a Foxglove client is
  subscribed to its channel (``/tf`` needs ``odom``): with no client the view takes no message
  and costs the graph nothing but discovery. Streams are subscribed best effort (``qos.VIEW_IN``:
  reliable and best-effort publishers are both received), latched topics reliable and transient
  local (``qos.VIEW_LATCHED_IN``: the last mission, world markers and mode reach a view that
  subscribes late). A client that subscribes to a latched channel that another client already
  receives is sent the last message again (everyone gets it once more; it is state).
- **Log time** = the node's clock when the message is taken: sim time (``/clock``) when the
  node uses sim time, as ``main`` sets it (foxglove_bridge's ``use_sim_time`` behaviour), so the
  Foxglove timeline, the plots and the message stamps share one time base; wall time otherwise.
  Before the first ``/clock`` the sim time is 0.
- **Cheap, non-blocking forward path.** A callback timestamps the bytes and hands them to the
  SDK (``Channel.log``), which queues them per client and never blocks; no deserialization
  except the odometry for ``/tf`` (only while ``/tf`` is subscribed).
- **Nothing dropped silently.** Each subscription checks the publisher's sequence numbers
  (while its topic has exactly one publisher: sequence numbers are per publisher and rclpy does
  not say which one sent a message); a gap (messages the view's reader queue lost) is counted
  per topic (``dropped``), logged and sent to the clients as a Foxglove status (WARNING). The
  SDK drops the oldest queued messages of a client that reads too slowly (its
  ``message_backlog_size``) and logs that itself (``main`` enables the SDK's log).

Message info (the sequence numbers) needs an executor that passes it: SingleThreadedExecutor or
MultiThreadedExecutor. rclpy 7.1.6's EventsExecutor fails on such a callback ("SystemError: null
argument to internal routine"); ``main`` uses the SingleThreadedExecutor.
"""
from __future__ import annotations

import argparse
import collections
import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from .supervisor import die_with_parent
from .messages import GRAPH_TOPICS, TF_TOPIC, TF_TYPE, GraphTopic, full_name, msg_class, tf_from_odometry_cdr, typestore  # noqa: F401

DEFAULT_PORT = 8765
#: how often the view looks at the graph for new topics (s)
DISCOVERY_PERIOD_S = 0.5
#: how often subscriptions follow the clients' subscriptions (s)
RECONCILE_PERIOD_S = 0.05


#: The graph's topics the view serves (docs/ros-interface.md "Topics"): all but /clock.
TOPICS = tuple(t for t in GRAPH_TOPICS if t.name != "/clock")


def ros2msg_schema(type_name: str) -> str:
    """The ros2msg text of a type (its definition, then each dependency after a line of '='
    and ``MSG: pkg/Type``), from rosbags' Jazzy typestore."""
    return typestore().generate_msgdef(type_name, ros_version=2)[0]


@dataclass
class _Served:
    topic: GraphTopic
    ros_name: str
    type_name: str | None = None
    channel: object | None = None
    sub: object | None = None
    last: tuple[bytes, int] | None = None  # latched: the last message and its log time
    last_seq: int | None = None
    publishers: int = 0
    forwarded: int = 0
    dropped: int = 0
    reported_drops: int = 0


class LiveView:
    """Serve the graph of ``namespace`` to Foxglove on ws://host:port, from ``node``.

    The node's executor must pass message info (module docstring). ``stop()`` stops the server
    and removes the view's subscriptions and timers.
    """

    def __init__(self, node, namespace: str = "", port: int = DEFAULT_PORT, host: str = "127.0.0.1",
                 name: str = "uav_fuzzy_nav"):
        import foxglove
        from foxglove.websocket import ServerListener

        self.node = node
        self.namespace = namespace
        self.context = foxglove.Context()
        self.served = {t.name: _Served(t, full_name(t.name, namespace)) for t in TOPICS}
        self.tf_channel = None
        self.tf_forwarded = 0
        self._pending: collections.deque = collections.deque()  # (event, channel id) from the SDK's thread
        self._odom_class = None
        view = self

        class Listener(ServerListener):
            def on_subscribe(self, client, channel):
                view._pending.append(("subscribe", channel.id))

            def on_unsubscribe(self, client, channel):
                view._pending.append(("unsubscribe", channel.id))

        self._listener = Listener()  # the SDK keeps a reference only
        self.server = foxglove.start_server(name=name, host=host, port=port, server_listener=self._listener,
                                            context=self.context)
        self.port = self.server.port
        self._discover()
        self._discovery_timer = node.create_timer(DISCOVERY_PERIOD_S, self._discover)
        self._reconcile_timer = node.create_timer(RECONCILE_PERIOD_S, self._reconcile)

    # --- graph side -------------------------------------------------------------------------

    def _discover(self) -> None:
        known = dict(self.node.get_topic_names_and_types())
        for s in self.served.values():
            types = known.get(s.ros_name, [])
            chosen = next((t for t in s.topic.types if t in types), None)
            if chosen is not None and len(types) > 1:
                self.node.get_logger().warning(f"{s.ros_name} has several types {types}: serving {chosen}",
                                               throttle_duration_sec=30.0)
            if chosen is not None and chosen != s.type_name:
                self._advertise(s, chosen)
            s.publishers = self.node.count_publishers(s.ros_name) if s.channel is not None else 0
        if self.tf_channel is None and self.served["odom"].channel is not None:
            self.tf_channel = self._channel(TF_TOPIC, TF_TYPE)
        self._report_drops()

    def _channel(self, topic: str, type_name: str):
        import foxglove
        schema = foxglove.Schema(name=type_name, encoding="ros2msg", data=ros2msg_schema(type_name).encode())
        return foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self.context)

    def _advertise(self, s: _Served, type_name: str) -> None:
        if s.channel is not None:  # the type changed: a new channel
            self.node.get_logger().info(f"{s.ros_name}: type {s.type_name} -> {type_name}")
            self._unsubscribe(s)
            s.channel.close()
        s.type_name, s.last = type_name, None
        s.channel = self._channel(s.ros_name, type_name)

    def _subscribe(self, s: _Served) -> None:
        from uav_fuzzy_nav.ros import qos
        s.last_seq = None
        s.sub = self.node.create_subscription(msg_class(s.type_name), s.ros_name,
                                              lambda data, info, s=s: self._on_message(s, data, info),
                                              qos.VIEW_LATCHED_IN if s.topic.latched else qos.VIEW_IN, raw=True)

    def _unsubscribe(self, s: _Served) -> None:
        if s.sub is not None:
            self.node.destroy_subscription(s.sub)
            s.sub = None

    def _reconcile(self) -> None:
        """Subscriptions follow the clients' subscriptions; a new client of a latched channel
        gets its last message."""
        resend = set()
        while self._pending:
            event, channel_id = self._pending.popleft()
            if event == "subscribe":
                resend.add(channel_id)
        odom = self.served["odom"]
        for s in self.served.values():
            if s.channel is None:
                continue
            wanted = s.channel.has_sinks() or (s is odom and self.tf_channel is not None and self.tf_channel.has_sinks())
            if wanted and s.sub is None:
                self._subscribe(s)
            elif not wanted and s.sub is not None:
                self._unsubscribe(s)
            elif s.topic.latched and s.last is not None and s.channel.id() in resend:
                s.channel.log(s.last[0], log_time=s.last[1])

    # --- forward path ---------------------------------------------------------------------

    def _on_message(self, s: _Served, data: bytes, info) -> None:
        t = self.node.get_clock().now().nanoseconds
        seq = info.get("publication_sequence_number") if info else None
        if seq is not None:
            if s.last_seq is not None and seq > s.last_seq + 1 and s.publishers == 1:
                s.dropped += seq - s.last_seq - 1
            s.last_seq = seq
        s.channel.log(data, log_time=t)
        s.forwarded += 1
        if s.topic.latched:
            s.last = (data, t)
        if s.topic.name == "odom" and self.tf_channel is not None and self.tf_channel.has_sinks():
            from rclpy.serialization import deserialize_message
            if self._odom_class is None:
                self._odom_class = msg_class("nav_msgs/msg/Odometry")
            self.tf_channel.log(tf_from_odometry_cdr(deserialize_message(data, self._odom_class)), log_time=t)
            self.tf_forwarded += 1

    def _report_drops(self) -> None:
        from foxglove import StatusLevel
        for s in self.served.values():
            if s.dropped != s.reported_drops:
                text = f"live view: {s.dropped} message(s) on {s.ros_name} lost before forwarding (reader queue full)"
                self.node.get_logger().warning(text)
                self.server.publish_status(text, StatusLevel.Warning, id=f"dropped:{s.ros_name}")
                s.reported_drops = s.dropped

    def counts(self) -> dict[str, dict[str, int]]:
        """Per ROS topic: messages forwarded and lost (the view's own counters)."""
        out = {s.ros_name: {"forwarded": s.forwarded, "dropped": s.dropped} for s in self.served.values()}
        out[TF_TOPIC] = {"forwarded": self.tf_forwarded, "dropped": 0}
        return out

    def stop(self) -> None:
        self.server.stop()
        for timer in (self._discovery_timer, self._reconcile_timer):
            self.node.destroy_timer(timer)
        for s in self.served.values():
            self._unsubscribe(s)
            if s.channel is not None:
                s.channel.close()
        if self.tf_channel is not None:
            self.tf_channel.close()


# --- process ------------------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.liveview", description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"WebSocket port (default {DEFAULT_PORT}; 0: any free)")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--namespace", default="", help="the graph's namespace (its /clock is /<ns>/clock)")
    parser.add_argument("--wall-clock", action="store_true", help="log time = wall time instead of sim time")
    args = parser.parse_args(argv)
    import foxglove
    from rclpy.node import Node

    from uav_fuzzy_nav.ros import spin
    foxglove.set_log_level("INFO")  # the SDK's own log: clients connecting, a slow client's dropped messages
    ns = args.namespace.strip("/")
    ros_args = ["--ros-args", "-p", f"use_sim_time:={'false' if args.wall_clock else 'true'}"]
    if ns:
        ros_args += ["-r", f"__ns:=/{ns}", "-r", f"/clock:=/{ns}/clock"]

    class LiveViewNode(Node):
        def __init__(self):
            super().__init__("foxglove_liveview")
            self.declare_parameter("executor", "single_threaded")  # message info (module docstring)
            self.view = LiveView(self, ns, args.port, args.host)
            print(f"liveview: ws://{args.host}:{self.view.port} (namespace '{ns}', log time = "
                  f"{'wall' if args.wall_clock else 'sim'} time)", flush=True)

        def destroy_node(self):
            self.view.stop()
            print(f"liveview: stopped; {self.view.counts()}", flush=True)
            return super().destroy_node()

    return spin.run(LiveViewNode, args=["liveview"] + ros_args)


def spawn(port: int, namespace: str, log_path: Path) -> subprocess.Popen:
    """Start the view as its own process (bringup ``--foxglove``); its output goes to ``log_path``."""
    log = open(log_path, "w")  # noqa: SIM115 - the child holds it; closed with our copy below
    try:
        return subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.liveview", "--port", str(port),
                                 "--namespace", namespace], stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True, preexec_fn=die_with_parent)
    finally:
        log.close()


def stop(proc: subprocess.Popen | None, grace_s: float = 3.0) -> int | None:
    """SIGINT, then SIGTERM, then SIGKILL to the view's process group; its exit code."""
    if proc is None:
        return None
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            pass
    return proc.wait()


if __name__ == "__main__":
    sys.exit(main())
