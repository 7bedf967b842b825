"""A MAVLink connection that collects ``ADSB_VEHICLE`` messages in a thread of its own
(pymavlink: its connection strings, ``udpin:0.0.0.0:14550``, ``tcp:host:5760``,
``/dev/ttyUSB0,57600``): ``mavlink_link.MavlinkLink`` keeping that one type. The node
drains it on its executor's thread, so the tracker is never touched from two threads. Every
message is timed on arrival with the caller's clock.
"""
from __future__ import annotations

from typing import Callable

from ..mavlink_link import MavlinkLink


class AdsbLink(MavlinkLink):
    """Receives ADSB_VEHICLE messages from ``url`` until :meth:`close`."""

    def __init__(self, url: str, clock_s: Callable[[], float], source_system: int = 255, max_queue: int = 10_000):
        super().__init__(url, clock_s, source_system, max_queue=max_queue, types=("ADSB_VEHICLE",), poll_s=0.2)
