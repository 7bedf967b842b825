"""The sim as a MAVLink vehicle, seen by MAVSDK: an independent MAVLink implementation (its wheel
bundles the MAVSDK C++ library) discovers the sim node's vehicle (``vehicle_interface:=mavlink``)
as an autopilot and reads its position and velocity. With no one commanding it, the vehicle
flies its start state straight on: what MAVSDK reads must be on that line, at the start
altitude, with the start velocity, placed about the home the sim was given."""
import math
import time

import numpy as np
import pytest
import yaml

mavsdk = pytest.importorskip("mavsdk")

from uav_fuzzy_nav.configio import resolve  # noqa: E402
from uav_fuzzy_nav.testing import node_process  # noqa: E402
from uav_fuzzy_nav.traffic.geodetic import LocalOrigin  # noqa: E402
from uav_fuzzy_sim.graph.mavlink_vehicle import PX4_SITL_HOME  # noqa: E402
from uav_fuzzy_sim.graph.supervisor import free_udp_port  # noqa: E402

X0, Y0, Z0, PSI0_DEG, V0 = 30.0, -20.0, 15.0, 30.0, 2.0


def test_mavsdk_connects_to_the_sims_mavlink_vehicle_and_reads_its_position_and_velocity(tmp_path):
    from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk
    from mavsdk.plugins.telemetry import Telemetry

    spec = yaml.safe_load(open(resolve("scenarios", "s6_fast_uav_intruder")))
    spec["start"].update(x_m=X0, y_m=Y0, z_m=Z0, psi_deg=PSI0_DEG, v_m_s=V0)
    path = tmp_path / "offset.yaml"
    path.write_text(yaml.safe_dump(spec))
    port = free_udp_port()
    lat0, lon0, alt0 = PX4_SITL_HOME
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        assert sdk.add_any_connection(f"udpin://127.0.0.1:{port}") == ConnectionResult.SUCCESS
        with node_process("uav_fuzzy_sim.sim_node", "-p", f"scenario:={path}", "-p", "clock_mode:=realtime",
                          "-p", "vehicle_interface:=mavlink", "-p", f"mavlink_url:=udpout:127.0.0.1:{port}",
                          "-p", "wait_for_nodes:=[none]", "-p", f"home_lat_deg:={lat0}", "-p", f"home_lon_deg:={lon0}",
                          "-p", f"home_alt_m:={alt0}"):
            system = sdk.first_autopilot(30.0)
            assert system is not None, "MAVSDK found no autopilot on the sim's endpoint"
            telemetry = Telemetry(system)
            deadline = time.monotonic() + 20.0
            while time.monotonic() < deadline:
                pos, vel = telemetry.position(), telemetry.velocity_ned()
                if math.isfinite(pos.latitude_deg) and pos.latitude_deg != 0.0 and vel.north_m_s != 0.0:
                    break
                time.sleep(0.2)
    finally:
        sdk.destroy()
    east, north, _ = LocalOrigin(*PX4_SITL_HOME).enu_position(pos.latitude_deg, pos.longitude_deg,
                                                             pos.absolute_altitude_m).reshape(-1)[:3]
    # on the start line, ahead of the start (degE7 on the wire: about 1 cm)
    along = (east - X0) * math.cos(math.radians(PSI0_DEG)) + (north - Y0) * math.sin(math.radians(PSI0_DEG))
    across = -(east - X0) * math.sin(math.radians(PSI0_DEG)) + (north - Y0) * math.cos(math.radians(PSI0_DEG))
    assert abs(across) < 0.03 and 0.0 <= along < V0 * 60.0, (along, across)
    assert pos.absolute_altitude_m == pytest.approx(alt0 + Z0, abs=1e-3)
    assert pos.relative_altitude_m == pytest.approx(Z0, abs=1e-3)
    # 2 m/s at 30 deg from east (ENU) = 60 deg from north: NED (1, 1.73, 0); cm/s on the wire
    assert (vel.north_m_s, vel.east_m_s, vel.down_m_s) == pytest.approx((1.0, math.sqrt(3.0), 0.0), abs=0.01)
    assert np.isfinite([east, north]).all()
