"""The sim's own-ship as a MAVLink vehicle, and its intruders as an ADS-B receiver: what the sim
node speaks with ``vehicle_interface:=mavlink`` (and ``adsb_url``), so that the graph flies
through the ``mavlink_bridge`` and the ``traffic`` node exactly as on a PX4 vehicle. pymavlink
only, no ROS: the sim node owns the clock, the dynamics and the truth, and calls these.

``MavlinkEndpoint`` sends as PX4 does (common.xml units and frames): ``HEARTBEAT`` at 1 Hz (a
quadrotor, ``MAV_AUTOPILOT_PX4``, armed, in ``mode``: OFFBOARD, or POSCTL to see the bridge
withhold), ``ATTITUDE``, ``LOCAL_POSITION_NED`` and ``GLOBAL_POSITION_INT`` every step (20 Hz),
``GPS_GLOBAL_ORIGIN`` and ``HOME_POSITION`` at 1 Hz and on request, ``COMMAND_ACK`` for every
``COMMAND_LONG``, and ``ADSB_VEHICLE`` for each intruder at 5 Hz (as PX4 forwards a receiver's).
It takes ``SET_POSITION_TARGET_LOCAL_NED`` velocity and yaw-rate setpoints (``type_mask`` 1479,
``MAV_FRAME_LOCAL_NED``) in OFFBOARD only; the sim flies them and, without one for its
``cmd_timeout_s`` (0.5 s, PX4's offboard-loss timeout), loiters.

``AdsbReceiver`` is a stand-alone receiver (a uAvionix ping on its own serial or UDP link):
``HEARTBEAT`` as ``MAV_TYPE_ADSB`` and the intruders' ``ADSB_VEHICLE`` at 5 Hz.
"""
from __future__ import annotations

import math
import os
import time

import numpy as np

from uav_fuzzy_nav.bridges import mavlink as mv
from uav_fuzzy_nav.traffic.geodetic import LocalOrigin

PX4_SITL_HOME = (47.3977419, 8.5455938, 488.0)  #: PX4 SITL's default home (lat, lon deg; m AMSL)
MODES = {"offboard": 6 << 16, "posctl": 3 << 16}  #: PX4 custom_mode (main mode in bits 16..23)
MAV_RESULT_ACCEPTED, MAV_RESULT_UNSUPPORTED = 0, 3
MAV_TYPE_QUADROTOR, MAV_TYPE_ADSB, MAV_COMP_ID_ADSB = 2, 27, 156
ADSB_ADDRESS_BASE = 0x100000  #: intruder i is ICAO address 0x100000 + i
#: coordinates, altitude, heading, velocity, vertical velocity valid (ADSB_FLAGS)
ADSB_VALID = 1 | 2 | 4 | 8 | 128
TRAFFIC_PERIOD_S = 0.2


class Every:
    """A fixed-rate duty (a 1 Hz heartbeat, 5 Hz reports): ``due(now)`` is true once per period,
    the first time at once; a late call is not followed by a burst."""

    def __init__(self, period_s: float):
        self.period_s, self.next_s = period_s, -math.inf

    def due(self, now_s: float) -> bool:
        if now_s < self.next_s:
            return False
        self.next_s = max(self.next_s + self.period_s, now_s)
        return True


def _connect(url: str, component: int):
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil
    return mavutil.mavlink_connection(url, source_system=1, source_component=component, dialect="common")


def send_traffic(mav, origin: LocalOrigin, p_m: np.ndarray, v_m_s: np.ndarray) -> None:
    """One ``ADSB_VEHICLE`` per intruder: positions ``p_m`` (N, 3) ENU about ``origin`` and
    velocities ``v_m_s`` (N, 3), in the message's units (degE7, mm AMSL, cdeg, cm/s)."""
    if not len(p_m):
        return
    lat, lon, alt = origin.geodetic_of(p_m[:, 0], p_m[:, 1], p_m[:, 2])
    for i in range(len(p_m)):
        ve, vn, vu = (float(c) for c in v_m_s[i])
        course = math.degrees(math.atan2(ve, vn)) % 360.0  # clockwise from north
        mav.adsb_vehicle_send(ADSB_ADDRESS_BASE + i, int(round(lat[i] * 1e7)), int(round(lon[i] * 1e7)), 1,
                              int(round(alt[i] * 1000)), int(round(course * 100)) % 36000,
                              int(round(math.hypot(ve, vn) * 100)), int(round(vu * 100)), f"SIM{i:05d}".encode(),
                              0, 0, ADSB_VALID, 0)


class MavlinkEndpoint:
    """One vehicle behind the MAVLink connection ``url`` (pymavlink syntax, e.g. the bridge's
    end ``udpout:127.0.0.1:14540``)."""

    def __init__(self, url: str, origin: LocalOrigin, mode: str = "offboard"):
        self.conn = _connect(url, 1)
        self.mav = self.conn.mav
        self.origin = origin
        self.custom_mode = MODES[mode]
        self.peer_heard = False  #: a HEARTBEAT came from the other end (the bridge is connected)
        self.beat, self.traffic = Every(1.0), Every(TRAFFIC_PERIOD_S)
        self.counts = {"setpoints": 0, "setpoints_refused": 0, "commands": 0}

    def poll(self) -> mv.Setpoint | None:
        """Everything received since the last call: commands answered, the newest setpoint this
        vehicle flies returned (None: none came)."""
        newest = None
        while (m := self.conn.recv_match(blocking=False)) is not None:
            kind = m.get_type()
            if kind == "HEARTBEAT":
                self.peer_heard = True
            elif kind == "SET_POSITION_TARGET_LOCAL_NED":
                ok = (m.coordinate_frame == mv.MAV_FRAME_LOCAL_NED
                      and not m.type_mask & (mv.VX_IGNORE | mv.VY_IGNORE | mv.VZ_IGNORE | mv.YAW_RATE_IGNORE)
                      and all(math.isfinite(v) for v in (m.vx, m.vy, m.vz, m.yaw_rate)))
                if not ok or self.custom_mode != MODES["offboard"]:
                    self.counts["setpoints_refused"] += 1
                    continue
                newest = mv.Setpoint(m.vx, m.vy, m.vz, m.yaw_rate)
                self.counts["setpoints"] += 1
            elif kind == "COMMAND_LONG":
                self._command(m)
        return newest

    def _command(self, m) -> None:
        self.counts["commands"] += 1
        result = MAV_RESULT_UNSUPPORTED
        if m.command == 511:  # MAV_CMD_SET_MESSAGE_INTERVAL: every step anyway
            result = MAV_RESULT_ACCEPTED
        elif m.command == 512 and int(m.param1) in (49, 242):  # MAV_CMD_REQUEST_MESSAGE: the origin, home
            self._send_origin()
            result = MAV_RESULT_ACCEPTED
        self.mav.command_ack_send(m.command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent())

    def heartbeat(self, now_s: float) -> None:
        """The 1 Hz heartbeat and origin, due or not (call as often as you like)."""
        if self.beat.due(now_s):
            self.mav.heartbeat_send(MAV_TYPE_QUADROTOR, mv.MAV_AUTOPILOT_PX4, 1 | mv.MAV_MODE_FLAG_SAFETY_ARMED,
                                    self.custom_mode, 4)
            self._send_origin()

    def send_state(self, now_s: float, boot_ms: int, x_m: float, y_m: float, z_m: float, psi_rad: float,
                   v_m_s: float, vz_m_s: float, omega_rad_s: float) -> None:
        """One step's attitude and position (ENU/FLU state in, NED/FRD on the wire)."""
        ms = boot_ms & 0xFFFFFFFF
        ve, vn = v_m_s * math.cos(psi_rad), v_m_s * math.sin(psi_rad)
        yaw_ned = mv.wrap(math.pi / 2.0 - psi_rad)
        self.mav.attitude_send(ms, 0.0, 0.0, yaw_ned, 0.0, 0.0, -omega_rad_s)
        self.mav.local_position_ned_send(ms, y_m, x_m, -z_m, vn, ve, -vz_m_s)
        lat, lon, alt = self.origin.geodetic_of(x_m, y_m, z_m)
        self.mav.global_position_int_send(ms, int(round(lat[0] * 1e7)), int(round(lon[0] * 1e7)),
                                          int(round(alt[0] * 1000)), int(round(z_m * 1000)), int(round(vn * 100)),
                                          int(round(ve * 100)), int(round(-vz_m_s * 100)),
                                          int(round(math.degrees(yaw_ned) % 360.0 * 100)) % 36000)
        self.heartbeat(now_s)

    def traffic_due(self, now_s: float) -> bool:
        return self.traffic.due(now_s)

    def send_traffic(self, p_m: np.ndarray, v_m_s: np.ndarray) -> None:
        send_traffic(self.mav, self.origin, p_m, v_m_s)

    def _send_origin(self) -> None:
        lat, lon, alt = (int(round(self.origin.lat_deg * 1e7)), int(round(self.origin.lon_deg * 1e7)),
                         int(round(self.origin.alt_m * 1000)))
        self.mav.gps_global_origin_send(lat, lon, alt, int(time.time() * 1e6))
        self.mav.home_position_send(lat, lon, alt, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
                                    int(time.time() * 1e6))

    def close(self) -> None:
        self.conn.close()


class AdsbReceiver:
    """A stand-alone ADS-B receiver on its own MAVLink link ``url``: the intruders at 5 Hz."""

    def __init__(self, url: str, origin: LocalOrigin):
        self.conn = _connect(url, MAV_COMP_ID_ADSB)
        self.origin = origin
        self.beat, self.traffic = Every(1.0), Every(TRAFFIC_PERIOD_S)

    def update(self, now_s: float, p_m: np.ndarray, v_m_s: np.ndarray) -> None:
        """Send what is due: the 1 Hz heartbeat, the 5 Hz reports."""
        if self.beat.due(now_s):
            self.conn.mav.heartbeat_send(MAV_TYPE_ADSB, 8, 0, 0, 4)  # MAV_AUTOPILOT_INVALID, MAV_STATE_ACTIVE
        if self.traffic.due(now_s):
            send_traffic(self.conn.mav, self.origin, p_m, v_m_s)

    def close(self) -> None:
        self.conn.close()
