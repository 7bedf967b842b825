"""Traffic ingestion core: MAVLink ADSB_VEHICLE as pymavlink packs it, the local frame (with
the antimeridian, the poles and an origin change), and the track rules (staleness by the
report's own age, merge by address, unknown fields conservatively)."""
import math

import numpy as np
import pymap3d
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from uav_fuzzy_nav.traffic import LocalOrigin, TrafficConfig, TrafficReports, TrafficTracker
from uav_fuzzy_nav.traffic import adsb_vehicle as av

ALL_VALID = (av.ADSB_FLAGS_VALID_COORDS | av.ADSB_FLAGS_VALID_ALTITUDE | av.ADSB_FLAGS_VALID_HEADING
             | av.ADSB_FLAGS_VALID_VELOCITY | av.ADSB_FLAGS_VERTICAL_VELOCITY_VALID)
ORIGIN = LocalOrigin(47.0, 8.0, 400.0)


def over_the_wire(**fields):
    """An ADSB_VEHICLE packed into MAVLink 2 bytes by pymavlink and parsed back by it."""
    args = {"ICAO_address": 0xABC123, "lat": 470000000, "lon": 80000000, "altitude_type": 1, "altitude": 500000,
            "heading": 9000, "hor_velocity": 3000, "ver_velocity": -150, "callsign": b"TEST1234",
            "emitter_type": 1, "tslc": 1, "flags": ALL_VALID, "squawk": 1200}
    args.update(fields)
    tx, rx = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1), mavlink2.MAVLink(None)
    data = tx.adsb_vehicle_encode(**args).pack(tx)
    msgs = [m for m in (rx.parse_char(bytes([b])) for b in data) if m is not None]
    assert len(msgs) == 1 and msgs[0].get_type() == "ADSB_VEHICLE"
    return msgs[0]


def report(address=1, lat=47.0, lon=8.0, alt=450.0, course=0.0, gs=0.0, vz=0.0, tslc=0.0, received=0.0, source=0):
    return TrafficReports(address=[address], lat_deg=[lat], lon_deg=[lon], alt_m=[alt], course_rad=[course],
                          ground_speed_m_s=[gs], vertical_rate_m_s=[vz], tslc_s=[tslc], received_s=[received],
                          source=[source])


def test_adsb_vehicle_from_pymavlink_bytes_in_si_units():
    r = av.adsb_vehicle_reports([over_the_wire()], received_s=12.5, source=3)
    assert r.address[0] == 0xABC123 and r.source[0] == 3
    np.testing.assert_allclose([r.lat_deg[0], r.lon_deg[0], r.alt_m[0]], [47.0, 8.0, 500.0])
    np.testing.assert_allclose([r.course_rad[0], r.ground_speed_m_s[0], r.vertical_rate_m_s[0]],
                               [math.pi / 2, 30.0, -1.5])
    assert r.tslc_s[0] == 1.0 and r.last_contact_s[0] == 11.5


@pytest.mark.parametrize("flags, sentinel, unknown", [
    (ALL_VALID & ~av.ADSB_FLAGS_VALID_ALTITUDE, {}, "alt_m"),
    (ALL_VALID, {"altitude": av.INT32_MAX}, "alt_m"),
    (ALL_VALID & ~av.ADSB_FLAGS_VALID_HEADING, {}, "course_rad ground_speed_m_s"),
    (ALL_VALID, {"hor_velocity": av.UINT16_MAX}, "course_rad ground_speed_m_s"),
    (ALL_VALID & ~av.ADSB_FLAGS_VERTICAL_VELOCITY_VALID, {}, "vertical_rate_m_s"),
    (ALL_VALID, {"ver_velocity": av.INT16_MAX}, "vertical_rate_m_s"),
    (ALL_VALID & ~av.ADSB_FLAGS_VALID_COORDS, {}, "lat_deg lon_deg"),
    (ALL_VALID, {"lat": av.INT32_MAX}, "lat_deg lon_deg"),
])
def test_a_field_is_known_only_when_flagged_and_not_its_sentinel(flags, sentinel, unknown):
    r = av.adsb_vehicle_reports([over_the_wire(flags=flags, **sentinel)], received_s=0.0)
    for name in ("lat_deg", "lon_deg", "alt_m", "course_rad", "ground_speed_m_s", "vertical_rate_m_s"):
        assert np.isnan(getattr(r, name)[0]) == (name in unknown.split()), name


def test_the_local_frame_keeps_one_altitude_one_height_at_any_distance():
    p = ORIGIN.enu_position([47.0 + 1000 / 111_195, 47.0], [8.0, 8.0 + 10_000 / (111_195 * math.cos(math.radians(47)))],
                            [400.0, 400.0])
    np.testing.assert_allclose(p[0], [0.0, 1000.0, 0.0], atol=2.0)  # 1 km north (WGS84, not a sphere: within 2 m)
    np.testing.assert_allclose(p[1, :2], [10_000.0, 0.0], atol=40.0)
    assert p[1, 2] == 0.0  # co-altitude at 10 km is co-altitude (ENU "up" would say -7.8 m)
    _, _, up = pymap3d.geodetic2enu(47.0, p[1, 0] / (111_195 * math.cos(math.radians(47))) + 8.0, 400.0, 47.0, 8.0, 400.0)
    assert up < -7.0


@pytest.mark.parametrize("origin, lat, lon", [
    (LocalOrigin(10.0, 179.999, 0.0), 10.0, -179.999),  # across the antimeridian
    (LocalOrigin(89.99, 0.0, 0.0), 89.95, 120.0),  # near the north pole, another meridian
    (LocalOrigin(-89.99, 45.0, 0.0), -90.0, 0.0),  # at the south pole itself
])
@pytest.mark.parametrize("course_deg", [0.0, 90.0, 225.0])
def test_velocity_is_the_rate_of_the_position_in_the_origins_axes(origin, lat, lon, course_deg):
    """The velocity rotated through ECEF equals the finite difference of positions one second
    apart, the aircraft moved along its course in its own local frame (pymap3d)."""
    gs, c = 40.0, math.radians(course_deg)
    lat1, lon1, _ = pymap3d.enu2geodetic(gs * math.sin(c) * 1.0, gs * math.cos(c) * 1.0, 0.0, lat, lon, 0.0)
    p0 = origin.enu_position(lat, lon, 0.0)[0]
    p1 = origin.enu_position(lat1, lon1, 0.0)[0]
    v = origin.enu_velocity(lat, lon, c, gs, 2.0)[0]
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(p0))
    np.testing.assert_allclose(v[:2], (p1 - p0)[:2], atol=0.05)
    assert v[2] == 2.0 and np.hypot(*v[:2]) == pytest.approx(gs, rel=1e-3)


def test_a_track_lives_by_its_own_age_and_a_late_report_never_makes_one():
    t = TrafficTracker(TrafficConfig(stale_after_s=5.0))
    t.update(report(address=1, tslc=4.0, received=10.0), now_s=10.0)  # heard at 6.0
    t.update(report(address=2, tslc=6.0, received=10.0), now_s=10.0)  # heard at 4.0: already stale
    assert list(t.tracks(11.0, ORIGIN, 0.0).address) == [1] and t.counts["dropped_stale"] == 1
    assert len(t.tracks(11.01, ORIGIN, 0.0)) == 0 and t.counts["dropped_stale"] == 2


def test_two_receivers_one_aircraft_make_one_track_the_newest_wins():
    t = TrafficTracker()
    a = report(address=7, lat=47.001, tslc=1.0, received=5.0, source=0)  # heard at 4.0
    b = report(address=7, lat=47.002, tslc=0.5, received=5.0, source=1)  # heard at 4.5
    t.update(TrafficReports.concatenate([b, a]), now_s=5.0)
    tr = t.reports()
    assert len(tr) == 1 and tr.source[0] == 1 and tr.lat_deg[0] == 47.002
    t.update(a, now_s=5.1)  # the older one again, late: it changes nothing
    assert t.reports().source[0] == 1 and t.counts["superseded"] == 2
    # a tie of last contact: the report that knows more fields
    t.update(TrafficReports.concatenate([report(address=9, alt=np.nan, received=5.0, source=0),
                                         report(address=9, alt=700.0, received=5.0, source=1)]), now_s=5.0)
    t.update(report(address=9, alt=np.nan, received=5.0, source=2), now_s=5.0)
    r9 = t.reports().take(t.reports().address == 9)
    assert r9.source[0] == 1 and r9.alt_m[0] == 700.0


def test_invalid_reports_are_rejected_and_counted():
    t = TrafficTracker()
    bad = TrafficReports.concatenate([report(address=1, lat=np.nan), report(address=2, lat=91.0),
                                      report(address=3, tslc=np.nan), report(address=4, tslc=-1.0),
                                      report(address=5, received=np.inf), report(address=6)])
    t.update(bad, now_s=0.0)
    assert list(t.reports().address) == [6] and t.counts["rejected_invalid"] == 5
    t.update(TrafficReports.empty(), now_s=0.1)  # nothing new: nothing changes
    assert list(t.reports().address) == [6]


def test_unknown_altitude_is_co_altitude_and_unknown_velocity_is_stationary():
    t = TrafficTracker()
    t.update(TrafficReports.concatenate([report(address=1, alt=np.nan, course=0.0, gs=20.0, vz=5.0),
                                         report(address=2, course=np.nan, gs=np.nan, tslc=2.0, received=2.0)]),
             now_s=2.0)
    tr = t.tracks(2.0, ORIGIN, own_z_m=35.0)
    assert list(tr.altitude_known) == [False, True] and list(tr.velocity_known) == [True, False]
    assert tr.p_enu_m[0, 2] == pytest.approx(35.0) and tr.v_enu_m_s[0, 2] == 0.0  # level, at the own-ship's height
    np.testing.assert_array_equal(tr.v_enu_m_s[1], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(tr.p_enu_m[1], ORIGIN.enu_position(47.0, 8.0, 450.0)[0])  # where it was heard


def test_tracks_are_dead_reckoned_from_their_last_contact():
    t = TrafficTracker()
    t.update(report(address=1, course=math.pi / 2, gs=30.0, vz=-1.0, tslc=2.0, received=10.0), now_s=10.0)
    tr = t.tracks(10.5, ORIGIN, 0.0)  # heard at 8.0: 2.5 s ago
    heard = ORIGIN.enu_position(47.0, 8.0, 450.0)[0]
    np.testing.assert_allclose(tr.p_enu_m[0] - heard, [75.0, 0.0, -2.5], atol=1e-3)
    assert tr.age_s[0] == pytest.approx(2.5)


def test_an_origin_change_reprojects_every_track_and_loses_none():
    t = TrafficTracker()
    t.update(TrafficReports.concatenate([report(address=i, lat=47.0 + 0.001 * i, lon=8.0 - 0.002 * i, alt=450.0 + i)
                                         for i in range(5)]), now_s=0.0)
    moved = LocalOrigin(47.01, 8.02, 380.0)
    a, b = t.tracks(0.0, ORIGIN, 0.0), t.tracks(0.0, moved, 0.0)
    assert list(a.address) == list(b.address) == list(range(5))
    for origin, tr in ((ORIGIN, a), (moved, b)):
        lat, lon, _ = pymap3d.enu2geodetic(tr.p_enu_m[:, 0], tr.p_enu_m[:, 1], 0.0, origin.lat_deg, origin.lon_deg,
                                           origin.alt_m)
        # the horizontal position round-trips (the aircraft's height is not ENU up, so a small residue)
        np.testing.assert_allclose(lat, 47.0 + 0.001 * np.arange(5), atol=1e-6)
        np.testing.assert_allclose(lon, 8.0 - 0.002 * np.arange(5), atol=1e-6)
        np.testing.assert_allclose(tr.p_enu_m[:, 2], 450.0 + np.arange(5) - origin.alt_m)


def test_bad_configuration_and_origin_are_refused():
    with pytest.raises(ValueError, match="stale_after_s"):
        TrafficConfig(stale_after_s=0.0)
    with pytest.raises(ValueError, match="lat_deg"):
        LocalOrigin(91.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="alt_m"):
        LocalOrigin(0.0, 0.0, math.nan)
    assert LocalOrigin.from_fix(47.0, 8.0, 448.0, geoid_separation_m=48.0).alt_m == 400.0
