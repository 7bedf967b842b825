"""Recording the node graph into a rosbag2 MCAP bag (``BagRecorder``) and reading it back.

``BagRecorder`` takes an rclpy node and subscribes with ``raw=True`` to every topic of the
graph's contract (docs/ros-interface.md "Topics"): ``/clock`` (``/<ns>/clock`` in a namespace, as bringup
remaps it), ``odom``, ``scan``,
``intruders``, ``mission``, ``world_markers``, ``conflicts``, ``conflict_markers``,
``cmd_vel``, ``nav_mode``, ``nav_status`` and ``/diagnostics``. A topic is subscribed once a
publisher of it is seen (its type is the publisher's, so ``cmd_vel`` is TwistStamped in
lockstep and Twist in real time), with a QoS matching the publishers: transient-local
publishers (the latched topics) get a reliable transient-local reader, reliable ones a
reliable reader, and a topic with any best-effort publisher a best-effort reader; every reader
keeps 10,000 messages, so a recorder that falls behind loses nothing (its owner must drain the
queue: one ``spin_once`` takes one message). Bytes are written as received, with the
``rosbags`` writer (rosbag2 version 9, MCAP storage).

**Readers before writers.** A reliable volatile writer sends nothing to a reader it has not yet
matched, and a reader created once its writer is seen is matched by the writer's process only
when that process has taken the reader's discovery data: on a loaded machine, seconds later
(the first 4 s of ``cmd_vel`` were lost so). The topics named in ``expect`` (topic -> type, what
the caller knows the graph will publish: ``expected_types``) therefore get their readers at
once, before the graph's nodes start, and every writer created later matches them when it is
created. A publisher seen with another type or a QoS such a reader cannot match gets a new
reader as above.

**Timestamps.** The log time of every message is **sim time**, not receive time (rosbag2's
convention): in lockstep, the wall clock says nothing about the run. It is the message's own
sim-time stamp where it carries one (``header.stamp`` of odom, scan, intruders, conflicts and
a stamped ``cmd_vel``; ``/clock``'s value; ``nav_status``'s ``stamp_ns``), otherwise (mission,
world_markers, conflict_markers, nav_mode, ``/diagnostics``, an unstamped command, a status
answering no step) the newest ``/clock`` the recorder had taken when it took the message.

**/tf** (tf2_msgs/msg/TFMessage, from the rosbags Jazzy typestore; there are no tf2 wheels):
one transform per odometry message, ``header.frame_id -> child_frame_id`` (``map ->
base_link``) with the odometry's pose and stamp, so that a viewer can place the vehicle.

**Run info.** The bag's ``custom_data`` (metadata.yaml, and the MCAP's own ``rosbag2``
metadata record) holds ``RUN_INFO_KEY``: JSON with the scenario, the effective profile (YAML),
the clock mode, the namespace and each node's params file, which is what ``replay`` starts the
nodes with.

**Layout.** A bag is a directory (as ``ros2 bag record -o DIR``): ``DIR/metadata.yaml`` and
``DIR/<DIR name>.mcap``; the MCAP file alone is a complete bag for Foxglove, the ``mcap``
readers and ``ros2 bag``. Reading a bag back and checking it against the truth: ``bagread``
(its names are importable from here too).
"""
from __future__ import annotations

import json
import shutil
from collections import Counter
from pathlib import Path

# reading: bagread (importable from here too, as before)
from .bagread import RUN_INFO_KEY, BagContents, BagError, BagMessage, check_against_truth, mcap_file, read_bag  # noqa: F401
from .messages import GRAPH_TOPICS, TF_TOPIC, TF_TYPE, cdr_stamp_ns, msg_class, tf_from_odometry_cdr, typestore  # noqa: F401

#: (topic, where its stamp is) of every graph topic (messages.GRAPH_TOPICS)
TOPICS = tuple((t.name, t.stamp) for t in GRAPH_TOPICS)
#: The topics without which a run is not worth recording: the recorder waits this long for the rest.
CORE = ("/clock", "odom", "scan", "intruders", "mission", "conflicts", "cmd_vel", "nav_status")
ALL_TOPICS_WAIT_S = 10.0
HEADER_TYPES = {"nav_msgs/msg/Odometry", "sensor_msgs/msg/LaserScan", "sensor_msgs/msg/PointCloud2",
                "geometry_msgs/msg/TwistStamped", "rosgraph_msgs/msg/Clock"}


def bag_path(arg: str | Path, scenario: str, several: bool) -> Path:
    """The bag directory of ``scenario`` for ``--record ARG``: ARG with ``{scenario}`` filled
    in; without ``{scenario}``, ARG itself for one scenario, ``ARG/<scenario>`` for several.
    A ``.mcap`` suffix names the file: the directory is ARG without it."""
    text = str(arg)
    strip = lambda p: p.with_suffix("") if p.suffix == ".mcap" else p  # noqa: E731
    if "{scenario}" in text:
        return strip(Path(text.format(scenario=scenario)))
    return strip(Path(text)) / scenario if several else strip(Path(text))


def prepare_path(path: Path) -> None:
    """Remove an earlier bag at ``path`` (a directory holding only metadata.yaml and .mcap files);
    refuse anything else that exists there."""
    if not path.exists():
        return
    if path.is_dir() and all(p.is_file() and (p.name == "metadata.yaml" or p.suffix == ".mcap")
                             for p in path.iterdir()):
        shutil.rmtree(path)
        return
    raise BagError(f"{path}: exists and is not a bag directory (only metadata.yaml and .mcap files); not overwriting")


def params_files(graph) -> dict[str, Path]:
    """The params file each node of a ``supervisor.Graph`` was started with (from its command line)."""
    out = {}
    for name, cmd in graph.node_args.items():
        for flag, value in zip(cmd, cmd[1:]):
            if flag == "--params-file":
                out[name] = Path(value)
    return out


def expected_types(lockstep: bool) -> dict[str, str]:
    """Contract topic -> the type our graph publishes it with (``cmd_vel`` is stamped in lockstep)."""
    out = {t.name: t.types[0] for t in GRAPH_TOPICS}
    out["cmd_vel"] = "geometry_msgs/msg/TwistStamped" if lockstep else "geometry_msgs/msg/Twist"
    return out


class BagRecorder:
    """Records the graph around ``node`` (which someone else spins) into the bag directory
    ``path``; create it before the graph's nodes, with ``expect`` (``expected_types``)."""

    def __init__(self, node, path: str | Path, run_info: dict | None = None, on_message=None,
                 expect: dict[str, str] | None = None):
        from rosbags.rosbag2 import StoragePlugin, Writer
        self.node = node
        self.path = Path(path)
        self.on_message = on_message
        self.ts = typestore()
        prepare_path(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if run_info is not None:
            self.set_run_info(run_info)
        self.writer.open()
        self.topics = {self._resolve(name): kind for name, kind in TOPICS}
        self.core = {self._resolve(name) for name in CORE}
        self.odom_topic = node.resolve_topic_name("odom")
        self.subs: dict[str, object] = {}
        self.counts: Counter = Counter()
        self.clock_ns = 0
        self.closed = False
        self.warnings: list[str] = []
        self._tf_conn = self.writer.add_connection(TF_TOPIC, TF_TYPE, typestore=self.ts)
        self._odom_cls = None
        self._since = None
        #: readers made before their publishers were seen: topic -> (type, QoS), until confirmed
        self._early: dict[str, tuple[str, object]] = {}
        latched = {self._resolve(t.name) for t in GRAPH_TOPICS if t.latched}
        for name, type_name in (expect or {}).items():
            topic = self._resolve(name)
            if topic in self.topics:
                from uav_fuzzy_nav.ros import qos
                profile = qos.RECORD_LATCHED if topic in latched else qos.RECORD
                self._subscribe(topic, type_name, profile, infos=None)
                self._early[topic] = (type_name, profile)

    def set_run_info(self, run_info: dict) -> None:
        """The run info written with the bag (may be set until ``close``)."""
        self.writer.set_custom_data(RUN_INFO_KEY, json.dumps(run_info, sort_keys=True))

    def _resolve(self, name: str) -> str:
        """A contract topic's name in this graph: relative names in the node's namespace, and
        /clock as bringup remaps it for a namespaced graph (/<ns>/clock)."""
        ns = self.node.get_namespace().rstrip("/")
        if name == "/clock" and ns:
            return f"{ns}/clock"
        return self.node.resolve_topic_name(name)

    @property
    def mcap(self) -> Path:
        return self.path / f"{self.path.name}.mcap"

    # --- subscriptions -------------------------------------------------------------------------
    def poll(self) -> None:
        """Subscribe to every contract topic that has a publisher now (call it while waiting);
        an early reader whose publishers need another type or QoS is made again."""
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

        from uav_fuzzy_nav.ros import qos
        for topic in self.topics:
            if (topic in self.subs and topic not in self._early) or self.closed:
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            types = {i.topic_type for i in infos}
            if len(types) != 1:
                self._warn(f"{topic}: publishers of several types {sorted(types)}: not recorded")
                self._drop_early(topic)
                self.subs[topic] = None
                continue
            type_name = types.pop()
            if any(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos):
                profile = qos.RECORD_LATCHED
            elif all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos):
                profile = qos.RECORD
            else:
                profile = qos.RECORD_BEST_EFFORT
            if topic in self._early:
                early_type, early_profile = self._early[topic]
                # a reliable volatile reader takes every reliable writer (latched ones too)
                if early_type == type_name and (early_profile is profile or (
                        early_profile is qos.RECORD and profile is qos.RECORD_LATCHED)):
                    del self._early[topic]  # the reader made before the graph fits its publishers
                    continue
                self._drop_early(topic)
            self._subscribe(topic, type_name, profile, infos)

    def _subscribe(self, topic: str, type_name: str, profile, infos) -> None:
        """A raw reader of ``topic``; its bag connection is added with its first message (an
        early reader of a topic nobody publishes leaves nothing in the bag)."""
        kind = self.topics[topic]
        stamp = kind if kind != "header" or type_name in HEADER_TYPES else "recv"
        if kind == "clock" and type_name != "rosgraph_msgs/msg/Clock":
            stamp = "recv"
        offered = self._qos(infos) if infos is not None else None
        conn: list = []

        def on(raw):
            if not conn:
                conn.append(self.writer.add_connection(
                    topic, type_name, typestore=self.ts,
                    offered_qos_profiles=offered if offered is not None else
                    self._qos(self.node.get_publishers_info_by_topic(topic))))
            self._on(conn[0], stamp, topic, raw)

        self.subs[topic] = self.node.create_subscription(msg_class(type_name), topic, on, profile, raw=True)

    def _drop_early(self, topic: str) -> None:
        if self._early.pop(topic, None) is not None and self.subs.get(topic) is not None:
            self.node.destroy_subscription(self.subs.pop(topic))

    @staticmethod
    def _qos(infos) -> list:
        """The publishers' offered QoS, as rosbag2 stores it with a topic (informative only)."""
        from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
        out = []
        for i in infos:
            q = i.qos_profile
            try:
                zero = QosTime(0, 0)
                out.append(Qos(QosHistory(int(q.history)), int(q.depth), QosReliability(int(q.reliability)),
                               QosDurability(int(q.durability)), zero, zero, QosLiveliness(int(q.liveliness)), zero,
                               False))
            except (ValueError, TypeError):
                pass
        return out

    def ready(self, now_s: float) -> bool:
        """Every contract topic is subscribed and matched to every publisher of it (or, after
        ``ALL_TOPICS_WAIT_S``, at least the core ones, with a warning naming the rest)."""
        self.poll()

        def matched(topic):
            sub = self.subs.get(topic)
            return sub is not None and sub.get_publisher_count() >= max(1, self.node.count_publishers(topic))

        if all(matched(t) for t in self.topics):
            return True
        if not all(matched(t) for t in self.core):
            self._since = None
            return False
        if self._since is None:
            self._since = now_s
        if now_s - self._since < ALL_TOPICS_WAIT_S:
            return False
        missing = sorted(t for t in self.topics if not matched(t))
        self._warn(f"recording without {', '.join(missing)}: no publisher matched within {ALL_TOPICS_WAIT_S:.0f} s")
        return True

    def _warn(self, text: str) -> None:
        if text not in self.warnings:
            self.warnings.append(text)
            self.node.get_logger().warn(text)

    # --- messages ------------------------------------------------------------------------------
    def _on(self, conn, stamp: str, topic: str, raw: bytes) -> None:
        if self.closed:
            return
        if stamp in ("header", "clock"):
            t = cdr_stamp_ns(raw)
            if stamp == "clock":
                self.clock_ns = t
        elif stamp == "status":
            t = self._status_stamp(raw)
        else:
            t = self.clock_ns
        self.writer.write(conn, t, raw)
        self.counts[topic] += 1
        if topic == self.odom_topic:
            self._write_tf(raw)
        if self.on_message is not None:
            self.on_message()

    def _status_stamp(self, raw: bytes) -> int:
        from uav_fuzzy_nav.ros.diagnostics import answered_stamp, status_values
        stamp = answered_stamp(status_values(raw))
        return self.clock_ns if stamp is None else stamp

    def _write_tf(self, raw: bytes) -> None:
        from rclpy.serialization import deserialize_message
        if self._odom_cls is None:
            from nav_msgs.msg import Odometry
            self._odom_cls = Odometry
        odom = deserialize_message(raw, self._odom_cls)
        s = odom.header.stamp
        self.writer.write(self._tf_conn, s.sec * 1_000_000_000 + s.nanosec, tf_from_odometry_cdr(odom))
        self.counts[TF_TOPIC] += 1

    def close(self) -> dict[str, int]:
        """Stop recording and write the bag's index and metadata; returns messages per topic."""
        if not self.closed:
            self.closed = True
            for sub in self.subs.values():
                if sub is not None:
                    self.node.destroy_subscription(sub)
            self.writer.close()
        return dict(self.counts)
