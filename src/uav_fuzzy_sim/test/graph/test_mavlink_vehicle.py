"""The sim as a MAVLink vehicle, seen by MAVSDK: an independent MAVLink implementation (its wheel
bundles the MAVSDK C++ library) discovers the sim's vehicle as an autopilot and reads its
position and velocity, which must be the scenario's start state placed about the origin."""
import math
import socket
import subprocess
import sys
import time

import pytest
import yaml

mavsdk = pytest.importorskip("mavsdk")

from uav_fuzzy_nav.configio import resolve  # noqa: E402
from uav_fuzzy_nav.traffic.geodetic import LocalOrigin  # noqa: E402
from uav_fuzzy_sim.graph.mavlink_vehicle import PX4_SITL_HOME  # noqa: E402


def test_mavsdk_connects_to_the_sims_mavlink_vehicle_and_reads_its_position_and_velocity(tmp_path):
    from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk
    from mavsdk.plugins.telemetry import Telemetry

    spec = yaml.safe_load(open(resolve("scenarios", "s6_fast_uav_intruder")))
    spec["start"].update(x_m=30.0, y_m=-20.0, z_m=15.0, psi_deg=30.0, v_m_s=2.0)
    path = tmp_path / "offset.yaml"
    path.write_text(yaml.safe_dump(spec))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.graph.mavlink_vehicle", "--scenario", str(path),
                             "--url", f"udpout:127.0.0.1:{port}"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        assert sdk.add_any_connection(f"udpin://127.0.0.1:{port}") == ConnectionResult.SUCCESS
        system = sdk.first_autopilot(30.0)
        assert system is not None, "MAVSDK found no autopilot on the sim's endpoint"
        telemetry = Telemetry(system)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            pos, vel = telemetry.position(), telemetry.velocity_ned()
            if math.isfinite(pos.latitude_deg) and pos.latitude_deg != 0.0 and vel.north_m_s != 0.0:
                break
            time.sleep(0.2)
        lat, lon, alt = LocalOrigin(*PX4_SITL_HOME).geodetic_of(30.0, -20.0, 15.0)
        assert (pos.latitude_deg, pos.longitude_deg) == pytest.approx((lat[0], lon[0]), abs=2e-7)  # degE7 on the wire
        assert pos.absolute_altitude_m == pytest.approx(alt[0], abs=1e-3)
        assert pos.relative_altitude_m == pytest.approx(15.0, abs=1e-3)
        # 2 m/s at 30 deg from east (ENU) = 60 deg from north: NED (1, 1.73, 0); cm/s on the wire
        assert (vel.north_m_s, vel.east_m_s, vel.down_m_s) == pytest.approx((1.0, math.sqrt(3.0), 0.0), abs=0.01)
    finally:
        sdk.destroy()
        proc.send_signal(2)
        out = proc.communicate(timeout=20)[0]
    assert proc.returncode == 0, out
