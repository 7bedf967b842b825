"""ArduPilot's AP_DDS conventions (bridges/ardupilot.py) without ROS: headings, the earth-frame
twist in the body frame, the command in base_link, home from a fix and the pose."""
import math

import pymap3d
import pytest

from uav_fuzzy_nav.bridges import ardupilot as ap


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, 180.0, -135.0, 33.0])
def test_heading_and_body_velocity(yaw_deg):
    yaw = math.radians(yaw_deg)
    assert ap.yaw_of(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)) == pytest.approx(math.atan2(math.sin(yaw),
                                                                                                math.cos(yaw)))
    # flying along the heading at 3 m/s: all forward; drifting to the left of it at 1 m/s: all left
    fwd = ap.body_velocity(3 * math.cos(yaw), 3 * math.sin(yaw), -0.2, yaw)
    left = ap.body_velocity(-math.sin(yaw), math.cos(yaw), 0.0, yaw)
    assert fwd == pytest.approx((3.0, 0.0, -0.2), abs=1e-12) and left == pytest.approx((0.0, 1.0, 0.0), abs=1e-12)


def test_command_is_body_flu_in_base_link():
    assert ap.command_twist(1.2, -0.3, 0.4) == ((1.2, 0.0, 0.4), (0.0, 0.0, -0.3), "base_link")


def test_home_is_the_fix_moved_back_by_the_pose():
    home = ap.LocalOrigin(-33.8688, 151.2093, 12.0)
    for pose in ((-120.0, 45.0, 30.0), (2500.0, -4000.0, 120.0)):
        lat, lon, _ = pymap3d.enu2geodetic(pose[0], pose[1], 0.0, home.lat_deg, home.lon_deg, home.alt_m)
        alt = home.alt_m + pose[2]
        np_pose = home.enu_position(float(lat), float(lon), alt)[0]  # the vehicle in home's frame
        o = ap.home_origin(float(lat), float(lon), alt, *(float(v) for v in np_pose))
        assert ap.origin_moved_m(o, home) < 1e-3, pose
    with pytest.raises(ValueError, match="east_m"):
        ap.home_origin(0.0, 0.0, 0.0, math.nan, 0.0, 0.0)
