"""One track per aircraft address, from reports of any number of receivers.

The rules, each in one place:

* **Validity.** A report without usable coordinates (not finite, latitude beyond +-90), or
  without a usable age or receipt time, is rejected and counted; it changes no track.
* **Merge by address.** Reports of one address (two receivers hearing one aircraft, or a
  receiver repeating itself) make one track: the one heard last wins (``received - tslc``), on
  a tie the one that knows more fields. A report that is not its address's newest (the second
  receiver's copy, or one older than its track) is counted as superseded.
* **Staleness by the report's own age.** A track is dropped once ``now - last contact`` exceeds
  ``stale_after_s`` (ArduPilot's ADS-B list drops a vehicle after 5 s without an update:
  ``VEHICLE_TIMEOUT_MS`` in ``libraries/AP_ADSB``). A report that arrives already older than
  that never makes a track.
* **Unknowns, conservatively.** An unknown altitude puts the aircraft at the own-ship's height
  (co-altitude: the vertical test cannot clear it), level, with ``altitude_known`` false; an unknown
  vertical rate is taken as level; an unknown horizontal velocity as stationary at the last
  reported position (``velocity_known`` false; there is nothing to extrapolate).
* **Positions now.** Each track is dead-reckoned from its last contact to ``now`` with its
  velocity (the ages of ADS-B reports are seconds; a tenth of that at 30 m/s is metres).

The tracker keeps geodetic reports; the ENU frame is applied when tracks are read, so an origin
change (a new GPS origin) re-projects every track at once and loses none.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .geodetic import LocalOrigin
from .reports import TrafficReports


@dataclass(frozen=True)
class TrafficConfig:
    stale_after_s: float = 5.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.stale_after_s) and self.stale_after_s > 0):
            raise ValueError(f"stale_after_s: must be a finite number > 0, got {self.stale_after_s}")


@dataclass(frozen=True)
class TrafficTracks:
    """The live tracks at ``now``, in the origin's frame (``p_enu_m``, ``v_enu_m_s``: (n, 3), east,
    north, height above the origin; see :mod:`~uav_fuzzy_nav.traffic.geodetic`)."""

    address: np.ndarray
    p_enu_m: np.ndarray
    v_enu_m_s: np.ndarray
    altitude_known: np.ndarray
    velocity_known: np.ndarray
    age_s: np.ndarray  # now - last contact
    source: np.ndarray

    def __len__(self) -> int:
        return len(self.address)


def _known_fields(r: TrafficReports) -> np.ndarray:
    return (np.isfinite(r.alt_m).astype(int) + np.isfinite(r.course_rad) + np.isfinite(r.ground_speed_m_s)
            + np.isfinite(r.vertical_rate_m_s))


class TrafficTracker:
    """Holds the newest report per address; :meth:`update` merges a batch, :meth:`tracks` reads."""

    def __init__(self, config: TrafficConfig | None = None):
        self.config = config or TrafficConfig()
        self._latest = TrafficReports.empty()  # one row per address, sorted by address
        self.counts = {"accepted": 0, "rejected_invalid": 0, "superseded": 0, "dropped_stale": 0}

    def __len__(self) -> int:
        return len(self._latest)

    def update(self, reports: TrafficReports, now_s: float) -> None:
        """Merge a batch of reports received by ``now_s`` (the receiver's clock)."""
        ok = (np.isfinite(reports.lat_deg) & np.isfinite(reports.lon_deg) & (np.abs(reports.lat_deg) <= 90.0)
              & np.isfinite(reports.tslc_s) & (reports.tslc_s >= 0) & np.isfinite(reports.received_s))
        self.counts["rejected_invalid"] += int((~ok).sum())
        fresh = reports.take(ok)
        young = now_s - fresh.last_contact_s <= self.config.stale_after_s
        self.counts["dropped_stale"] += int((~young).sum())
        fresh = fresh.take(young)
        self.counts["accepted"] += len(fresh)
        if len(fresh) == 0:
            self.prune(now_s)
            return
        both = TrafficReports.concatenate([self._latest, fresh])
        is_new = np.r_[np.zeros(len(self._latest), bool), np.ones(len(fresh), bool)]
        # per address: the newest last contact, then the most known fields, then the batch over the track
        order = np.lexsort((is_new, _known_fields(both), both.last_contact_s, both.address))
        addr = both.address[order]
        last = np.r_[addr[1:] != addr[:-1], True]
        winners = order[last]
        # reports of the batch that are not their address's newest (a second receiver's copy, or
        # older than the track)
        self.counts["superseded"] += int(is_new.sum() - is_new[winners].sum())
        self._latest = both.take(winners)
        self.prune(now_s)

    def prune(self, now_s: float) -> None:
        """Drop the tracks whose last contact is older than ``stale_after_s``."""
        live = now_s - self._latest.last_contact_s <= self.config.stale_after_s
        self.counts["dropped_stale"] += int((~live).sum())
        self._latest = self._latest.take(live)

    def tracks(self, now_s: float, origin: LocalOrigin, own_z_m: float) -> TrafficTracks:
        """The live tracks at ``now_s`` in ``origin``'s frame. ``own_z_m``, the own-ship's height
        above the origin, is where an aircraft of unknown altitude is put (co-altitude)."""
        self.prune(now_s)
        r = self._latest
        alt_known = np.isfinite(r.alt_m)
        vel_known = np.isfinite(r.course_rad) & np.isfinite(r.ground_speed_m_s)
        p = origin.enu_position(r.lat_deg, r.lon_deg, np.where(alt_known, r.alt_m, origin.alt_m + own_z_m))
        vz = np.where(alt_known & np.isfinite(r.vertical_rate_m_s), r.vertical_rate_m_s, 0.0)
        v = origin.enu_velocity(r.lat_deg, r.lon_deg, np.where(vel_known, r.course_rad, 0.0),
                                np.where(vel_known, r.ground_speed_m_s, 0.0), vz)
        age = np.maximum(now_s - r.last_contact_s, 0.0)  # a report stamped ahead of now is not run backwards
        p = p + v * age[:, None]
        return TrafficTracks(address=r.address.copy(), p_enu_m=p, v_enu_m_s=v, altitude_known=alt_known,
                             velocity_known=vel_known, age_s=age, source=r.source.copy())

    def reports(self) -> TrafficReports:
        """The newest report of every live track (geodetic), sorted by address."""
        return TrafficReports(**{f.name: getattr(self._latest, f.name).copy() for f in fields(TrafficReports)})
