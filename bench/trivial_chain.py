"""The reference chain of bench rows 6 and 7: three processes with trivial compute.

``sim`` publishes nav_msgs/Odometry (stamp k * dt), ``detector`` turns each into a
std_msgs/Float64MultiArray [stamp_ns, x, y], ``controller`` turns that into a
geometry_msgs/TwistStamped carrying the same stamp. In ``lockstep`` the sim publishes step k+1
when the command for step k arrives; in ``realtime`` it publishes one step per dt of wall time.
Same QoS and the same executor (``rclpy.spin``, SingleThreadedExecutor) as our nodes, so that
the difference to our graph is our compute and our message sizes.

    python bench/trivial_chain.py sim|detector|controller [--clock lockstep|realtime] [--dt 0.05]
"""
from __future__ import annotations

import argparse
import sys
import time

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from uav_fuzzy_nav.ros import convert, qos
from uav_fuzzy_nav.ros.spin import run


class Sim(Node):
    def __init__(self, clock: str, dt: float, subscribers: int):
        super().__init__("trivial_sim")
        self.dt, self.k, self.need, self.started, self.sent_at = dt, 0, subscribers, False, 0.0
        self.clock = clock
        self.pub = self.create_publisher(Odometry, "odom", qos.STREAM)
        self.create_subscription(TwistStamped, "cmd_vel", self._on_cmd, qos.STREAM)
        self.create_timer(dt if clock == "realtime" else 0.01, self._on_timer)

    def _publish(self) -> None:
        ns = int(round(self.k * self.dt * 1e9))
        self.pub.publish(convert.odometry(convert.ns_to_stamp(ns), 0.1 * self.k, 0.0, 0.0, 1.5, 0.0))
        self.sent_at = time.monotonic()

    def _on_timer(self) -> None:
        if not self.started:
            if self.pub.get_subscription_count() >= self.need and self.count_publishers("cmd_vel") >= 1:
                self.started = True
                self._publish()
            return
        if self.clock == "realtime":
            self.k += 1
            self._publish()
        elif time.monotonic() - self.sent_at > 0.5:  # lockstep: a step lost before matching
            self._publish()

    def _on_cmd(self, msg: TwistStamped) -> None:
        if self.clock == "lockstep" and convert.stamp_to_ns(msg.header.stamp) == int(round(self.k * self.dt * 1e9)):
            self.k += 1
            self._publish()


class Detector(Node):
    def __init__(self):
        super().__init__("trivial_detector")
        self.pub = self.create_publisher(Float64MultiArray, "conflicts_trivial", qos.STREAM)
        self.create_subscription(Odometry, "odom", self._on_odom, qos.STREAM)

    def _on_odom(self, msg: Odometry) -> None:
        p = msg.pose.pose.position
        self.pub.publish(Float64MultiArray(data=[float(convert.stamp_to_ns(msg.header.stamp)), p.x, p.y]))


class Controller(Node):
    def __init__(self):
        super().__init__("trivial_controller")
        self.pub = self.create_publisher(TwistStamped, "cmd_vel", qos.STREAM)
        self.create_subscription(Float64MultiArray, "conflicts_trivial", self._on_conflicts, qos.STREAM)

    def _on_conflicts(self, msg: Float64MultiArray) -> None:
        out = TwistStamped()
        out.header.stamp, out.header.frame_id = convert.ns_to_stamp(int(msg.data[0])), "base_link"
        out.twist.linear.x = 1.5
        self.pub.publish(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("role", choices=["sim", "detector", "controller"])
    parser.add_argument("--clock", choices=["lockstep", "realtime"], default="lockstep")
    parser.add_argument("--dt", type=float, default=0.05)
    parser.add_argument("--subscribers", type=int, default=2, help="sim: odom subscribers to wait for")
    args = parser.parse_args(argv)
    make = {"sim": lambda: Sim(args.clock, args.dt, args.subscribers), "detector": Detector,
            "controller": Controller}[args.role]
    return run(make, [])  # the same init / spin / shutdown as our nodes


if __name__ == "__main__":
    sys.exit(main())
