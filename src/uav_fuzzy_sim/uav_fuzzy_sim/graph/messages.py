"""The graph's topics and the message helpers the recorder, the live view and the replay share.

``GRAPH_TOPICS`` is the one list of what the graph publishes (docs/ros-interface.md "Topics"):
relative names resolve in the reader's namespace; ``stamp`` says where a message's sim-time
stamp is (``header``: the CDR header stamp, ``clock``: the value, ``status``: nav_status's
``stamp_ns``, ``recv``: the newest /clock when taken). ``/tf`` is not published by the graph:
the bag and the view synthesize it from the odometry (there are no tf2 wheels), through rosbags'
Jazzy typestore.
"""
from __future__ import annotations

import importlib
import struct
from dataclasses import dataclass

TF_TOPIC = "/tf"
TF_TYPE = "tf2_msgs/msg/TFMessage"


@dataclass(frozen=True)
class GraphTopic:
    name: str                  # relative names are resolved in the reader's namespace
    types: tuple[str, ...]     # accepted types, first match wins
    stamp: str                 # header | clock | status | recv (see the module docstring)
    latched: bool = False      # transient local (QoS LATCHED)


GRAPH_TOPICS: tuple[GraphTopic, ...] = (
    GraphTopic("/clock", ("rosgraph_msgs/msg/Clock",), "clock"),
    GraphTopic("odom", ("nav_msgs/msg/Odometry",), "header"),
    GraphTopic("scan", ("sensor_msgs/msg/LaserScan",), "header"),
    GraphTopic("intruders", ("sensor_msgs/msg/PointCloud2",), "header"),
    GraphTopic("mission", ("nav_msgs/msg/Path",), "recv", latched=True),
    GraphTopic("world_markers", ("visualization_msgs/msg/MarkerArray",), "recv", latched=True),
    GraphTopic("conflicts", ("sensor_msgs/msg/PointCloud2",), "header"),
    GraphTopic("conflict_markers", ("visualization_msgs/msg/MarkerArray",), "recv"),
    GraphTopic("bands", ("sensor_msgs/msg/PointCloud2",), "header"),
    GraphTopic("bands_markers", ("visualization_msgs/msg/MarkerArray",), "recv"),
    GraphTopic("cmd_vel", ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped"), "header"),
    GraphTopic("nav_mode", ("std_msgs/msg/String",), "recv", latched=True),
    GraphTopic("nav_status", ("diagnostic_msgs/msg/DiagnosticStatus",), "status"),
    GraphTopic("/diagnostics", ("diagnostic_msgs/msg/DiagnosticArray",), "recv"),
)


def full_name(name: str, namespace: str) -> str:
    """A topic name resolved in ``namespace`` (absolute names stay as they are)."""
    if name.startswith("/"):
        return name
    ns = namespace.strip("/")
    return f"/{ns}/{name}" if ns else f"/{name}"


_TYPESTORE = None


def typestore():
    """rosbags' ROS 2 Jazzy typestore (built once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def msg_class(type_name: str):
    """The rclpy message class of ``pkg/msg/Type``."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def cdr_stamp_ns(raw: bytes) -> int:
    """The builtin_interfaces/Time at the start of a CDR message (a header's stamp, Clock.clock)."""
    fmt = "<iI" if raw[1] == 1 else ">iI"  # encapsulation: CDR_LE (0x0001) or CDR_BE (0x0000)
    sec, nsec = struct.unpack_from(fmt, raw, 4)
    return sec * 1_000_000_000 + nsec


def tf_from_odometry_cdr(odom) -> bytes:
    """tf2_msgs/msg/TFMessage (CDR) with one transform: odom's frame -> its child frame, odom's stamp."""
    ts = typestore()
    T = ts.types
    h = odom.header
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    msg = T[TF_TYPE](transforms=[T["geometry_msgs/msg/TransformStamped"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=h.stamp.sec, nanosec=h.stamp.nanosec),
                                        frame_id=h.frame_id),
        child_frame_id=odom.child_frame_id,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=p.x, y=p.y, z=p.z),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q.x, y=q.y, z=q.z, w=q.w)))])
    return bytes(ts.serialize_cdr(msg, TF_TYPE))
