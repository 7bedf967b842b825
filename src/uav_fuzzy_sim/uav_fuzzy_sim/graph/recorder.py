"""The bringup's recorder node: every equipped vehicle's ``nav_status`` by the step it answers."""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import String

from uav_fuzzy_nav.ros import qos
from uav_fuzzy_nav.ros.diagnostics import answered_stamp, status_values


class StatusRecorder(Node):
    """A node recording nav_status by the stamp it answers, and the mode, of every equipped
    vehicle (``vehicles``: their names, '' for the single UAV; topics ``<vehicle>/nav_status``).
    It subscribes to odom (also of the ``others``: vehicles driven from outside) only so that the
    sim, which waits for it on every vehicle's odom, cannot start before it is listening."""

    def __init__(self, namespace: str, vehicles: tuple[str, ...] = ("",), others: tuple[str, ...] = ()):
        super().__init__("bringup_recorder", namespace=namespace or "")
        self.vehicles, self.others = vehicles, others
        self.statuses: dict[str, dict[int, dict[str, str]]] = {v: {} for v in vehicles}
        self.modes: dict[str, str] = {v: "" for v in vehicles}
        self.received = 0  # messages taken (the drain loop stops when this stops growing)
        self.done_ns: dict[str, int] = {}  # per vehicle: stamp of its first DONE status
        self.status_subs = [self.create_subscription(DiagnosticStatus, self._topic(v, "nav_status"),
                                                     lambda m, v=v: self._on_status(m, v), qos.RECORD)
                            for v in vehicles]
        for v in vehicles:
            self.create_subscription(String, self._topic(v, "nav_mode"), lambda m, v=v: self._on_mode(m, v),
                                     qos.LATCHED)
        self.odom_subs = None
        self.gate = None  # --record: the bag recorder's ready(now), which must hold too

    @staticmethod
    def _topic(vehicle: str, name: str) -> str:
        return f"{vehicle}/{name}" if vehicle else name

    @property
    def status(self) -> dict[int, dict[str, str]]:
        """The statuses of the (first) vehicle: the single UAV's."""
        return self.statuses[self.vehicles[0]]

    @property
    def mode(self) -> str:
        return self.modes[self.vehicles[0]]

    def heard(self) -> None:
        self.received += 1

    def arm(self) -> bool:
        """Subscribe to odom (which the sim counts before its first step) only once every
        nav_status is matched to its controller, so that no step's status can be missed."""
        if self.odom_subs is None and all(s.get_publisher_count() >= 1 for s in self.status_subs) and \
                (self.gate is None or self.gate(time.monotonic())):
            self.odom_subs = [self.create_subscription(Odometry, self._topic(v, "odom"), self._on_odom, qos.RECORD,
                                                       raw=True)  # only counted: never deserialized
                              for v in self.vehicles + self.others]
        return self.odom_subs is not None

    def _on_odom(self, msg):
        self.received += 1

    def _on_status(self, msg, vehicle: str = ""):
        self.received += 1
        values = status_values(msg)
        ns = answered_stamp(values)
        if ns is not None:  # commands from the timer (hold, loiter, waiting) answer no step
            self.statuses[vehicle].setdefault(ns, values)
            if values.get("mode") == "DONE" and ns < self.done_ns.get(vehicle, ns + 1):
                self.done_ns[vehicle] = ns

    def done_step(self, dt_s: float) -> int | None:
        """The step by which every vehicle had sent its first DONE status, or None."""
        if len(self.done_ns) < len(self.vehicles):
            return None
        return int(round(max(self.done_ns.values()) / (dt_s * 1e9)))

    def drain(self, executor, wait_s: float, max_calls: int = 1000) -> None:
        """Take every message waiting (one spin_once takes one): a recorder that falls behind
        the graph must not lose the statuses still queued when the run ends."""
        executor.spin_once(timeout_sec=wait_s)
        for _ in range(max_calls):
            before = self.received
            executor.spin_once(timeout_sec=0.0)
            if self.received == before:
                break

    def _on_mode(self, msg, vehicle: str = ""):
        self.modes[vehicle] = msg.data
