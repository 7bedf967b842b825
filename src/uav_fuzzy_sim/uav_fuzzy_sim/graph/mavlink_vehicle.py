"""The sim as a MAVLink vehicle: one scenario's own-ship, flown in real time by the Table 3 model
and the vertical channel, spoken as a PX4-like autopilot over MAVLink 2 (pymavlink), with the
scenario's intruders as ADS-B traffic. The ground truth of every step goes to a truth file.

What it sends, as PX4 does (common.xml units and frames): ``HEARTBEAT`` at 1 Hz (a quadrotor,
``MAV_AUTOPILOT_PX4``, armed, in ``--mode``: OFFBOARD, or POSCTL to see the bridge withhold),
``ATTITUDE``, ``LOCAL_POSITION_NED`` and ``GLOBAL_POSITION_INT`` every step (20 Hz),
``GPS_GLOBAL_ORIGIN`` and ``HOME_POSITION`` at 1 Hz and on request, ``ADSB_VEHICLE`` for each
intruder at 5 Hz, ``COMMAND_ACK`` for every ``COMMAND_LONG``. It flies
``SET_POSITION_TARGET_LOCAL_NED`` velocity and yaw-rate setpoints (``type_mask`` 1479) in
OFFBOARD; without one for 0.5 s it loiters (PX4's offboard-loss failsafe, our loiter turn).
The scenario clock starts at the first setpoint (until then the vehicle holds its start state),
so an encounter happens when the scenario says, however long the graph took to come up.

    python -m uav_fuzzy_sim.graph.mavlink_vehicle --scenario s5_slow_uav_intruder \\
        --url udpout:127.0.0.1:14540 --truth truth.csv
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from uav_fuzzy_nav.bridges import mavlink as mv
from uav_fuzzy_nav.command_policy import loiter_command
from uav_fuzzy_nav.traffic.geodetic import LocalOrigin

from ..sim.dynamics import UAVState, clamp_command, step, vertical_step
from ..sim.scenario import load_scenario
from .truth import TruthLog

PX4_SITL_HOME = (47.3977419, 8.5455938, 488.0)  #: PX4 SITL's default home (lat, lon deg; m AMSL)
MODES = {"offboard": 6 << 16, "posctl": 3 << 16}  #: PX4 custom_mode (main mode in bits 16..23)
SETPOINT_TIMEOUT_S = 0.5
MAV_RESULT_ACCEPTED, MAV_RESULT_UNSUPPORTED = 0, 3


class MavlinkVehicle:
    """The own-ship of ``scenario`` and its intruders behind a MAVLink connection ``url``."""

    def __init__(self, scenario, url: str, origin: tuple[float, float, float] = PX4_SITL_HOME, mode: str = "offboard",
                 truth: str | Path | None = None):
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink import mavutil

        self.sc = scenario
        self.lim = scenario.profile.vehicle
        self.conn = mavutil.mavlink_connection(url, source_system=1, source_component=1, dialect="common")
        self.mav = self.conn.mav
        self.origin = LocalOrigin(*origin)
        self.custom_mode = MODES[mode]
        s = scenario.start
        self.uav = UAVState.make(s.x_m, s.y_m, math.radians(s.psi_deg), s.v_m_s)
        self.z, self.vz = np.array([s.z_m]), np.zeros(1)
        self.cmd = (s.v_m_s, 0.0, 0.0)
        self.cmd_s = -math.inf
        self.cmd_source = "initial"
        self.started: float | None = None  # wall time of the first setpoint: the scenario's t = 0
        self.k = 0
        self.t0 = self.next_beat = self.next_traffic = time.monotonic()
        self.counts = {"setpoints": 0, "setpoints_refused": 0, "commands": 0}
        self.truth = TruthLog(truth, scenario) if truth else None

    # --- in ---------------------------------------------------------------------------------
    def receive(self, now: float) -> None:
        while (m := self.conn.recv_match(blocking=False)) is not None:
            kind = m.get_type()
            if kind == "SET_POSITION_TARGET_LOCAL_NED":
                ok = (m.coordinate_frame == mv.MAV_FRAME_LOCAL_NED
                      and not m.type_mask & (mv.VX_IGNORE | mv.VY_IGNORE | mv.VZ_IGNORE | mv.YAW_RATE_IGNORE)
                      and all(math.isfinite(v) for v in (m.vx, m.vy, m.vz, m.yaw_rate)))
                if not ok or self.custom_mode != MODES["offboard"]:
                    self.counts["setpoints_refused"] += 1
                    continue
                self.cmd = mv.command_of(mv.Setpoint(m.vx, m.vy, m.vz, m.yaw_rate), float(self.uav.psi_rad[0]))
                self.cmd_s, self.cmd_source = now, "controller"
                self.counts["setpoints"] += 1
                if self.started is None:
                    self.started = now
            elif kind == "COMMAND_LONG":
                self._command(m)

    def _command(self, m) -> None:
        self.counts["commands"] += 1
        result = MAV_RESULT_UNSUPPORTED
        if m.command == 511:  # MAV_CMD_SET_MESSAGE_INTERVAL: every step anyway
            result = MAV_RESULT_ACCEPTED
        elif m.command == 512 and int(m.param1) in (49, 242):  # MAV_CMD_REQUEST_MESSAGE: the origin, home
            self._send_origin()
            result = MAV_RESULT_ACCEPTED
        self.mav.command_ack_send(m.command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent())

    # --- one step ---------------------------------------------------------------------------
    def step(self, now: float) -> None:
        """Advance by one step if the scenario has started, then report the state."""
        if self.started is not None:
            v_c, w_c, vz_c = self.cmd
            source = self.cmd_source
            if now - self.cmd_s > SETPOINT_TIMEOUT_S:  # offboard lost: PX4 fails safe; we loiter, level
                (v_c, w_c), vz_c, source = loiter_command(self.lim), 0.0, "vehicle_failsafe"
            v_a, w_a = clamp_command(np.array([v_c]), np.array([w_c]), self.lim)
            vz_a = float(np.clip(vz_c, -self.lim.vz_max_m_s, self.lim.vz_max_m_s))
            u = self.uav
            if self.truth is not None:
                self.truth.write(self.k, self.k * self.lim.dt_s, (float(u.x_m[0]), float(u.y_m[0]), float(u.psi_rad[0]),
                                 float(u.v_m_s[0]), float(u.omega_rad_s[0])), (float(v_a[0]), float(w_a[0])), 0, source,
                                 vertical=(float(self.z[0]), float(self.vz[0]), vz_a))
            self.uav = step(u, v_a, w_a, self.lim)
            self.z, self.vz = vertical_step(self.z, self.vz, np.array([vz_a]), self.lim)
            self.k += 1
        self._send_state(now)

    @property
    def t_s(self) -> float:
        return self.k * self.lim.dt_s

    def _send_state(self, now: float) -> None:
        u = self.uav
        ms = int((now - self.t0) * 1000) & 0xFFFFFFFF
        psi, v, w = float(u.psi_rad[0]), float(u.v_m_s[0]), float(u.omega_rad_s[0])
        x, y, z, vz = float(u.x_m[0]), float(u.y_m[0]), float(self.z[0]), float(self.vz[0])
        ve, vn = v * math.cos(psi), v * math.sin(psi)
        yaw_ned = mv.wrap(math.pi / 2.0 - psi)
        self.mav.attitude_send(ms, 0.0, 0.0, yaw_ned, 0.0, 0.0, -w)
        self.mav.local_position_ned_send(ms, y, x, -z, vn, ve, -vz)
        lat, lon, alt = self.origin.geodetic_of(x, y, z)
        self.mav.global_position_int_send(ms, int(round(lat[0] * 1e7)), int(round(lon[0] * 1e7)),
                                          int(round(alt[0] * 1000)), int(round(z * 1000)), int(round(vn * 100)),
                                          int(round(ve * 100)), int(round(-vz * 100)),
                                          int(round(math.degrees(yaw_ned) % 360.0 * 100)) % 36000)
        if now >= self.next_beat:  # 1 Hz
            self.next_beat = max(self.next_beat + 1.0, now)
            self.mav.heartbeat_send(2, mv.MAV_AUTOPILOT_PX4, 1 | mv.MAV_MODE_FLAG_SAFETY_ARMED, self.custom_mode, 4)
            self._send_origin()
        if now >= self.next_traffic:  # 5 Hz
            self.next_traffic = max(self.next_traffic + 0.2, now)
            self._send_traffic()

    def _send_origin(self) -> None:
        lat, lon, alt = (int(round(self.origin.lat_deg * 1e7)), int(round(self.origin.lon_deg * 1e7)),
                         int(round(self.origin.alt_m * 1000)))
        self.mav.gps_global_origin_send(lat, lon, alt, int(time.time() * 1e6))
        self.mav.home_position_send(lat, lon, alt, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
                                    int(time.time() * 1e6))

    def _send_traffic(self) -> None:
        w = self.sc.world
        if not w.intruders:
            return
        p, vel = w.intruder_states(self.t_s)
        z, vz = w.intruder_altitudes(self.t_s)
        lat, lon, alt = self.origin.geodetic_of(p[:, 0], p[:, 1], z)
        flags = 1 | 2 | 4 | 8 | 128  # coordinates, altitude, heading, velocity, vertical velocity valid
        for i in range(len(p)):
            course = math.degrees(math.atan2(vel[i, 0], vel[i, 1])) % 360.0  # clockwise from north
            self.mav.adsb_vehicle_send(0x100000 + i, int(round(lat[i] * 1e7)), int(round(lon[i] * 1e7)), 1,
                                       int(round(alt[i] * 1000)), int(round(course * 100)) % 36000,
                                       int(round(math.hypot(*vel[i]) * 100)), int(round(vz[i] * 100)),
                                       f"SIM{i:05d}".encode(), 0, 0, flags, 0)

    def close(self) -> None:
        if self.truth is not None:
            self.truth.close()
        self.conn.close()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.graph.mavlink_vehicle",
                                description=__doc__.splitlines()[0])
    p.add_argument("--scenario", required=True, help="scenario name (config/scenarios) or a YAML path")
    p.add_argument("--url", default="udpout:127.0.0.1:14540", help="pymavlink connection string (the bridge's end)")
    p.add_argument("--mode", choices=sorted(MODES), default="offboard", help="the PX4 mode the vehicle reports")
    p.add_argument("--origin", default=",".join(map(str, PX4_SITL_HOME)),
                   help="lat,lon,alt of the EKF origin (deg, deg, m above mean sea level)")
    p.add_argument("--truth", default="", help="write the ground truth of every step here (CSV)")
    p.add_argument("--duration-s", type=float, default=0.0, help="stop after this much scenario time "
                   "(0: the scenario's duration)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        origin = tuple(float(v) for v in args.origin.split(","))
        if len(origin) != 3:
            raise ValueError("three values")
        scenario = load_scenario(args.scenario)
    except Exception as exc:  # noqa: BLE001 - a bad argument ends the command, naming it
        print(f"mavlink_vehicle: {exc}", file=sys.stderr)
        return 2
    if scenario.multi:
        print("mavlink_vehicle: one own-ship per MAVLink vehicle: a multi-UAV scenario is not supported",
              file=sys.stderr)
        return 2
    vehicle = MavlinkVehicle(scenario, args.url, origin, args.mode, args.truth or None)
    duration = args.duration_s or scenario.duration_s
    dt = vehicle.lim.dt_s
    next_step = time.monotonic()
    try:
        while vehicle.t_s < duration:
            now = time.monotonic()
            vehicle.receive(now)
            if now >= next_step:
                next_step = max(next_step + dt, now - dt)  # late steps are not bunched up
                vehicle.step(now)
            time.sleep(min(0.002, max(0.0, next_step - time.monotonic())))
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.close()
    print(f"mavlink_vehicle: {vehicle.k} steps, {vehicle.counts}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
