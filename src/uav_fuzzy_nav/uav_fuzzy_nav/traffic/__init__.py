"""Cooperative traffic in, tracks out: geodetic surveillance reports (MAVLink ``ADSB_VEHICLE``,
a receiver, another stack's decoder) converted to the local ENU frame of a stated origin, one
track per aircraft address, each dropped when its own age says it is stale.

Pure (numpy and pymap3d; no ROS, no MAVLink library): the bridges and nodes convert their
messages into :class:`TrafficReports` and read :class:`TrafficTracks` back.
"""
from .geodetic import LocalOrigin
from .reports import TrafficReports
from .tracker import TrafficConfig, TrafficTracker, TrafficTracks

__all__ = ["LocalOrigin", "TrafficConfig", "TrafficReports", "TrafficTracker", "TrafficTracks"]
