"""``traffic``: cooperative traffic (geodetic reports) -> intruders in the local frame.

Adapter only: ``ADSB_VEHICLE`` from a MAVLink link (``mavlink_url``) and rows of the
``traffic`` cloud (another stack's decoder: ``wire.TRAFFIC_FIELDS``) -> ``traffic.TrafficTracker``;
on every odometry message, the live tracks dead-reckoned to its stamp -> ``traffic/intruders``
(the intruders cloud, in the odometry's frame, stamped with its stamp: the detector takes it as
one of its ``intruder_topics``, synchronised like any other). The origin of the local frame
is the first valid fix on ``fix``, every message on ``fix`` (``origin_source:=topic``: the
ArduPilot bridge's ``origin``, home), or the ``origin_*`` parameters.

Until the origin is known nothing is published on ``traffic/intruders`` (an empty cloud would
say "no traffic", which the node does not know) and ``/diagnostics`` says WARN. Reports are
timed on arrival with the node's clock (sim time under ``use_sim_time``), which the odometry
stamps share; their ``tslc`` says how old each one already was.
"""
from __future__ import annotations

import math

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import NavSatFix, NavSatStatus, PointCloud2

from .ros import convert, qos
from .ros.diagnostics import Diagnostics
from .ros.managed import ManagedNode
from .ros.spin import run
from .ros.traffic_params import PARAMS, make_config
from .traffic import LocalOrigin, TrafficTracker
from .traffic.adsb_vehicle import adsb_vehicle_reports
from .traffic.reports import reports_from_rows
from .wire import INTRUDER_BOUNDS, valid_rows

SOURCE_MAVLINK, SOURCE_TOPIC = 0, 1


class TrafficNode(ManagedNode):
    def __init__(self, **kwargs):
        super().__init__("traffic", **kwargs)
        self.link = None

    def configure(self) -> None:
        """Parameters, the tracker, the publisher (lifecycle configure)."""
        self.declare_config(PARAMS, make_config)
        self.tracker = TrafficTracker(self.config.tracker)
        self.origin: LocalOrigin | None = self.config.origin
        self.rejected_by_input = {}
        self.beyond_wire = 0  # track rows outside the intruders cloud's bounds (id range, positions)
        self.published = 0
        self.pub = self.create_publisher(PointCloud2, "traffic/intruders", qos.STREAM)
        self.diagnostics = Diagnostics(self)

    def activate(self) -> None:
        """Subscriptions, the MAVLink link, the diagnostics timer (lifecycle activate)."""
        self.create_subscription(Odometry, "odom", self.guard("odom", self._on_odom), qos.SENSOR_IN)
        fix_qos = qos.VIEW_LATCHED_IN if self.config.origin_source == "topic" else qos.SENSOR_IN  # a latched origin
        self.create_subscription(NavSatFix, "fix", self.guard("fix", self._on_fix), fix_qos)
        self.create_subscription(PointCloud2, "traffic", self.guard("traffic", self._on_traffic), qos.SENSOR_IN)
        if self.config.mavlink_url:
            from .traffic.link import AdsbLink
            self.link = AdsbLink(self.config.mavlink_url, self._now_s)
        self.create_timer(0.5, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))  # also before /clock

    def _close_link(self) -> None:
        if self.link is not None:
            self.link.close()
            self.link = None

    def on_deactivate(self, state):
        self._close_link()
        return super().on_deactivate(state)

    def on_shutdown(self, state):
        self._close_link()
        return super().on_shutdown(state)

    def config_changed(self) -> None:
        self.tracker.config = self.config.tracker

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --- inputs ---------------------------------------------------------------------------
    def _on_fix(self, msg: NavSatFix) -> None:
        source = self.config.origin_source
        if source == "parameters" or (source == "first_fix" and self.origin is not None):
            return
        if msg.status.status < NavSatStatus.STATUS_FIX:
            return  # no fix yet: not an error
        values = (msg.latitude, msg.longitude, msg.altitude)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"fix with non-finite latitude, longitude or altitude {values}")
        origin = LocalOrigin.from_fix(*values, geoid_separation_m=self.config.geoid_separation_m)
        if origin == self.origin:
            return
        self.origin = origin  # the tracks keep their geodetic reports: the next cloud is in the new frame
        self.get_logger().info(f"origin ({source}): lat {origin.lat_deg:.7f} deg, lon {origin.lon_deg:.7f} deg, "
                               f"{origin.alt_m:.1f} m above mean sea level")

    def _on_traffic(self, msg: PointCloud2) -> None:
        now_s = self._now_s()
        self.tracker.update(reports_from_rows(convert.traffic_from_cloud(msg), now_s, SOURCE_TOPIC), now_s)

    def _drain_link(self) -> None:
        if self.link is None:
            return
        pairs = self.link.drain()
        if pairs:
            times = np.array([t for t, _ in pairs])
            self.tracker.update(adsb_vehicle_reports([m for _, m in pairs], times, SOURCE_MAVLINK), self._now_s())

    def _on_odom(self, msg: Odometry) -> None:
        stamp_ns = convert.stamp_to_ns(msg.header.stamp)
        z = msg.pose.pose.position.z
        if not math.isfinite(z):
            raise ValueError(f"odometry z {z} is not finite")
        self._drain_link()
        if self.origin is None:
            return
        tracks = self.tracker.tracks(stamp_ns * 1e-9, self.origin, z)
        rows = np.column_stack([tracks.p_enu_m[:, :2], tracks.v_enu_m_s[:, :2],
                                np.full(len(tracks), self.config.intruder_radius_m), tracks.address.astype(float),
                                tracks.p_enu_m[:, 2], tracks.v_enu_m_s[:, 2]])
        # what the intruders cloud can carry (an address beyond its id range, an aircraft on the far
        # side of the earth): the rest is counted, as the detector would drop it
        rows, dropped = valid_rows(rows, INTRUDER_BOUNDS)
        self.beyond_wire += dropped
        out = convert.intruder_cloud(msg.header.stamp, rows[:, [0, 1, 6]], rows[:, [2, 3, 7]], rows[:, 4], rows[:, 5],
                                     frame=msg.header.frame_id)
        self.pub.publish(out)
        self.published += 1

    def _on_timer(self) -> None:
        self._drain_link()
        self.tracker.prune(self._now_s())
        if self.origin is None:
            level, text = "WARN", "no origin yet: waiting for a message on fix"
        elif self.link is not None and self.link.errors:
            level, text = "WARN", f"MAVLink link: {self.link.errors[-1]}"
        else:
            level, text = "OK", f"{len(self.tracker)} tracks"
        self.diagnostics.update(level, text, self._diagnostic_values)

    def _diagnostic_values(self) -> dict[str, object]:
        values: dict[str, object] = {"tracks": len(self.tracker), "published": self.published,
                                     "rows_beyond_wire_bounds": self.beyond_wire}
        values.update({f"reports_{k}": v for k, v in self.tracker.counts.items()})
        values.update({f"rejected_{k}": v for k, v in self.rejected_by_input.items()})
        if self.origin is not None:
            values.update(origin_lat_deg=self.origin.lat_deg, origin_lon_deg=self.origin.lon_deg,
                          origin_alt_m=self.origin.alt_m)
        if self.link is not None:
            values.update(mavlink_url=self.link.url, mavlink_received=self.link.received,
                          mavlink_overflowed=self.link.overflowed)
        return values


#: the node this module runs (``python -m`` it alone, or compose it: ``uav_fuzzy_nav.container``)
NODE = TrafficNode


def main(args: list[str] | None = None) -> int:
    return run(TrafficNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
