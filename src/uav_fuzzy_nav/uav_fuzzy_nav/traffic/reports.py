"""A batch of surveillance reports, one row per report, in SI units (struct of arrays, so that
a thousand aircraft at 5 Hz cost a few numpy operations, not a Python loop).

Unknown values are NaN, whatever the source's way of saying so (MAVLink's validity flags and
``INT32_MAX`` sentinels, a receiver's missing field): one convention from here on.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class TrafficReports:
    """``n`` reports. ``course_rad`` is the course over ground, clockwise from true north;
    ``vertical_rate_m_s`` is positive up; ``alt_m`` is above mean sea level, in the datum of the
    origin's ``alt_m`` (see :class:`~uav_fuzzy_nav.traffic.geodetic.LocalOrigin`);
    ``tslc_s`` is the report's age when it was received (the source's time since last contact)
    and ``received_s`` when it was received, on the receiver's clock (the one ``now_s`` of the
    tracker is on). ``source`` tells receivers apart (for the record; duplicates are merged by
    address whatever their source)."""

    address: np.ndarray  # int64, the aircraft's address (ICAO 24-bit or the source's own)
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    alt_m: np.ndarray  # NaN: altitude unknown
    course_rad: np.ndarray  # NaN: horizontal velocity unknown
    ground_speed_m_s: np.ndarray  # NaN: horizontal velocity unknown
    vertical_rate_m_s: np.ndarray  # NaN: vertical rate unknown
    tslc_s: np.ndarray
    received_s: np.ndarray
    source: np.ndarray  # int64

    def __post_init__(self) -> None:
        n = None
        for f in fields(self):
            a = np.atleast_1d(np.asarray(getattr(self, f.name), dtype=np.int64 if f.name in ("address", "source")
                                         else float))
            if a.ndim != 1 or (n is not None and len(a) != n):
                raise ValueError(f"TrafficReports.{f.name}: expected one value per report, got shape {a.shape}")
            n = len(a)
            object.__setattr__(self, f.name, a)

    def __len__(self) -> int:
        return len(self.address)

    @property
    def last_contact_s(self) -> np.ndarray:
        """When each aircraft was last heard, on the receiver's clock."""
        return self.received_s - self.tslc_s

    def take(self, index) -> "TrafficReports":
        return TrafficReports(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    @staticmethod
    def concatenate(batches: "list[TrafficReports]") -> "TrafficReports":
        if not batches:
            return TrafficReports.empty()
        return TrafficReports(**{f.name: np.concatenate([getattr(b, f.name) for b in batches])
                                 for f in fields(TrafficReports)})

    @staticmethod
    def empty() -> "TrafficReports":
        return TrafficReports(**{f.name: np.zeros(0) for f in fields(TrafficReports)})


def reports_from_rows(rows: np.ndarray, received_s: float, source: int = 0) -> TrafficReports:
    """Reports of ``traffic`` rows (``wire.TRAFFIC_FIELDS`` order). A value outside what it can
    be (a ground speed below 0 or above 1,000 m/s, a vertical rate beyond 1,000 m/s, an altitude
    beyond 100 km) is unknown; an address that is no integer in [0, 2^32) drops the row (its
    coordinates become NaN: the tracker rejects and counts it)."""
    rows = np.asarray(rows, dtype=float).reshape(-1, 8)
    address, lat, lon, alt, course_deg, gs, vz, tslc = rows.T
    with np.errstate(invalid="ignore"):
        good_address = np.isfinite(address) & (address >= 0) & (address < 2.0**32) & (np.floor(address) == address)
        gs = np.where((gs >= 0) & (gs <= 1000.0), gs, np.nan)
        vz = np.where(np.abs(vz) <= 1000.0, vz, np.nan)
        alt = np.where(np.abs(alt) <= 100_000.0, alt, np.nan)
    horizontal = np.isfinite(course_deg) & np.isfinite(gs)
    return TrafficReports(
        address=np.where(good_address, address, 0).astype(np.int64),
        lat_deg=np.where(good_address, lat, np.nan), lon_deg=lon, alt_m=alt,
        course_rad=np.where(horizontal, np.radians(np.mod(np.where(horizontal, course_deg, 0.0), 360.0)), np.nan),
        ground_speed_m_s=np.where(horizontal, gs, np.nan), vertical_rate_m_s=vz, tslc_s=tslc,
        received_s=np.full(len(rows), float(received_s)), source=np.full(len(rows), int(source)))


def rows_from_reports(reports: TrafficReports) -> np.ndarray:
    """(n, 8) ``traffic`` rows of ``reports`` (``wire.TRAFFIC_FIELDS`` order; NaN = unknown): what
    a bridge that decodes reports publishes for the traffic node (``reports_from_rows`` reads them)."""
    return np.column_stack([reports.address.astype(float), reports.lat_deg, reports.lon_deg, reports.alt_m,
                            np.degrees(reports.course_rad), reports.ground_speed_m_s, reports.vertical_rate_m_s,
                            reports.tslc_s]).reshape(-1, 8)
