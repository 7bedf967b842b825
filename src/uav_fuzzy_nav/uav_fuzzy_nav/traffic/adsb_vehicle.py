"""MAVLink ``ADSB_VEHICLE`` (message 246, common.xml) to :class:`TrafficReports`.

Field units and sentinels as common.xml defines them: ``lat``/``lon`` degE7 (``INT32_MAX``:
invalid), ``altitude`` mm above mean sea level (``INT32_MAX``), ``heading`` course over ground
in cdeg (``UINT16_MAX``), ``hor_velocity`` cm/s (``UINT16_MAX``), ``ver_velocity`` cm/s,
positive up (``INT16_MAX``), ``tslc`` s (the age of the information), and ``flags``
(``ADSB_FLAGS``: set = valid). A field counts as known only when its flag is set *and* it is not
its sentinel. ``altitude_type`` (pressure QNH or geometric) is kept beside the report: both are
taken as height above mean sea level (a QNH-corrected pressure altitude approximates it; the
difference is the user's error budget and is documented).

Takes any object with the message's attributes (a pymavlink message, a test double), so the
core needs no MAVLink library.
"""
from __future__ import annotations

import numpy as np

from .reports import TrafficReports

# ADSB_FLAGS (common.xml)
ADSB_FLAGS_VALID_COORDS = 1
ADSB_FLAGS_VALID_ALTITUDE = 2
ADSB_FLAGS_VALID_HEADING = 4
ADSB_FLAGS_VALID_VELOCITY = 8
ADSB_FLAGS_VALID_CALLSIGN = 16
ADSB_FLAGS_VALID_SQUAWK = 32
ADSB_FLAGS_SIMULATED = 64
ADSB_FLAGS_VERTICAL_VELOCITY_VALID = 128
ADSB_FLAGS_BARO_VALID = 256
ADSB_FLAGS_SOURCE_UAT = 32768
INT32_MAX, UINT16_MAX, INT16_MAX = 2**31 - 1, 2**16 - 1, 2**15 - 1
FIELDS = ("ICAO_address", "lat", "lon", "altitude", "heading", "hor_velocity", "ver_velocity", "tslc", "flags")


def adsb_vehicle_reports(messages, received_s, source: int = 0) -> TrafficReports:
    """Reports of a sequence of ``ADSB_VEHICLE`` messages received at ``received_s`` (one time
    for all, or one per message). A message with invalid coordinates becomes a row with NaN
    coordinates, which the tracker rejects and counts."""
    msgs = list(messages)
    raw = {f: np.array([getattr(m, f) for m in msgs], dtype=np.int64).reshape(len(msgs)) for f in FIELDS}
    flags = raw["flags"]

    def known(field: str, flag: int, sentinel: int) -> np.ndarray:
        return ((flags & flag) != 0) & (raw[field] != sentinel)

    coords = known("lat", ADSB_FLAGS_VALID_COORDS, INT32_MAX) & (raw["lon"] != INT32_MAX)
    alt = known("altitude", ADSB_FLAGS_VALID_ALTITUDE, INT32_MAX)
    heading = known("heading", ADSB_FLAGS_VALID_HEADING, UINT16_MAX)
    speed = known("hor_velocity", ADSB_FLAGS_VALID_VELOCITY, UINT16_MAX)
    horizontal = heading & speed  # a speed without a course (or the reverse) is no velocity
    vertical = known("ver_velocity", ADSB_FLAGS_VERTICAL_VELOCITY_VALID, INT16_MAX)
    nan = np.nan
    return TrafficReports(
        address=raw["ICAO_address"],
        lat_deg=np.where(coords, raw["lat"] * 1e-7, nan),
        lon_deg=np.where(coords, raw["lon"] * 1e-7, nan),
        alt_m=np.where(alt, raw["altitude"] * 1e-3, nan),
        course_rad=np.where(horizontal, np.radians(raw["heading"] * 1e-2), nan),
        ground_speed_m_s=np.where(horizontal, raw["hor_velocity"] * 1e-2, nan),
        vertical_rate_m_s=np.where(vertical, raw["ver_velocity"] * 1e-2, nan),
        tslc_s=raw["tslc"].astype(float),
        received_s=np.broadcast_to(np.asarray(received_s, float), (len(msgs),)),
        source=np.full(len(msgs), source),
    )
