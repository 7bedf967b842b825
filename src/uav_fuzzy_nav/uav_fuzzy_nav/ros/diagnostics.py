"""``/diagnostics`` (diagnostic_msgs/DiagnosticArray, the ROS convention) for our nodes.

Levels mean: OK in normal operation, WARN degraded (an input late or missing, the node still
doing its job), ERROR in FAILSAFE or stalled. Published once per second and on every change
of level or message, off the critical path of the control step.
"""
from __future__ import annotations

import time
from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from . import qos

LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR}
#: nav_status's key for the step a command answers: the odometry stamp in ns, empty for a
#: command from the timer (waiting, hold, loiter), which answers no step.
STAMP_KEY = "stamp_ns"


def status_values(msg: DiagnosticStatus | bytes) -> dict[str, str]:
    """A status's key/value pairs as a dict (from the message or its serialized CDR bytes)."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        from rclpy.serialization import deserialize_message
        msg = deserialize_message(bytes(msg), DiagnosticStatus)
    return {kv.key: kv.value for kv in msg.values}


def answered_stamp(values: dict[str, str]) -> int | None:
    """The step (odometry stamp, ns) a nav_status answers, or None for a timer command."""
    value = values.get(STAMP_KEY)
    return int(value) if value else None


def status(name: str, level: str, message: str, values: dict[str, object], hardware_id: str = "uav") -> DiagnosticStatus:
    return DiagnosticStatus(level=LEVELS[level], name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])


class Diagnostics:
    """One node's entry on /diagnostics: ``update`` as often as the state changes; the message
    goes out at once on a change of level or message, else at most once per ``period_s``."""

    def __init__(self, node, period_s: float = 1.0):
        self.node = node
        self.name = node.get_fully_qualified_name().lstrip("/") or node.get_name()
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", qos.DIAGNOSTICS)
        self.period_s = period_s
        self._last = ("", "")
        self._sent_at = -float("inf")

    def update(self, level: str, message: str, values: Callable[[], dict[str, object]]) -> None:
        """``values`` is called only when a message goes out (it is off the hot path)."""
        now = time.monotonic()
        if (level, message) == self._last and now - self._sent_at < self.period_s:
            return
        self._last, self._sent_at = (level, message), now
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        arr.status = [status(self.name, level, message, values())]
        self.pub.publish(arr)


def inputs_matched(node, required: tuple[str, ...] = ()) -> bool:
    """Every subscription of ``node`` is matched to every publisher the graph knows on its topic,
    and those on the ``required`` topics (relative names) to at least one (a node whose inputs
    are not yet connected is not ready: under load, discovery takes time)."""
    need = {node.resolve_topic_name(t) for t in required}
    return all(sub.get_publisher_count() >= max(int(sub.topic_name in need), node.count_publishers(sub.topic_name))
               for sub in node.subscriptions)


class Readiness:
    """Latches once ``inputs_matched`` holds; reported on /diagnostics as ``ready`` (the sim waits
    for it before its first step)."""

    def __init__(self, node, required: tuple[str, ...] = ()):
        self.node, self.required, self.ready = node, required, False

    def check(self) -> bool:
        if not self.ready and inputs_matched(self.node, self.required):
            self.ready = True
        return self.ready
