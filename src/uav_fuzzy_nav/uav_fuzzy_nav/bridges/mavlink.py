"""MAVLink (PX4 and ArduPilot alike) to our frames and back: pure arithmetic, no ROS, no MAVLink
library (the node packs and parses with pymavlink; the tests check these numbers against it).

From MAVLink's common.xml (mavlink/mavlink, message_definitions/v1.0):

* ``LOCAL_POSITION_NED`` (32): x north, y east, z down (m) and vx, vy, vz (m/s) in
  ``MAV_FRAME_LOCAL_NED`` about the EKF origin (``GPS_GLOBAL_ORIGIN``, 49: lat/lon degE7,
  altitude mm above mean sea level);
* ``ATTITUDE`` (30): roll, pitch, yaw (rad; yaw from north, clockwise) and their rates in the
  body frame FRD (forward, right, down);
* ``SET_POSITION_TARGET_LOCAL_NED`` (84): a setpoint in ``coordinate_frame`` (1 =
  ``MAV_FRAME_LOCAL_NED``), ``type_mask`` bits (``POSITION_TARGET_TYPEMASK``) saying which fields
  to *ignore*; we send velocity and yaw rate, everything else ignored;
* ``HEARTBEAT`` (0): ``autopilot`` (3 ArduPilot, 12 PX4), ``type`` (the vehicle), ``base_mode``
  (128 = armed), ``custom_mode`` (the autopilot's own mode number).

Our side is REP 103 / 105: ENU world (x east, y north, z up), FLU body (x forward, y left, z up),
yaw from east, anticlockwise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# POSITION_TARGET_TYPEMASK (common.xml): a set bit says "ignore this field"
X_IGNORE, Y_IGNORE, Z_IGNORE = 1, 2, 4
VX_IGNORE, VY_IGNORE, VZ_IGNORE = 8, 16, 32
AX_IGNORE, AY_IGNORE, AZ_IGNORE = 64, 128, 256
FORCE_SET, YAW_IGNORE, YAW_RATE_IGNORE = 512, 1024, 2048
#: velocity and yaw rate, the rest ignored: 0b0000_0101_1100_0111 = 1479, the mask PX4's offboard
#: and ArduPilot's guided velocity control document for this setpoint
VELOCITY_YAW_RATE_MASK = X_IGNORE | Y_IGNORE | Z_IGNORE | AX_IGNORE | AY_IGNORE | AZ_IGNORE | YAW_IGNORE
MAV_FRAME_LOCAL_NED = 1
MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_PX4 = 3, 12
MAV_MODE_FLAG_SAFETY_ARMED = 128
#: PX4's custom_mode holds its main mode in bits 16..23 (src/modules/commander/px4_custom_mode.h);
#: PX4_CUSTOM_MAIN_MODE_OFFBOARD = 6
PX4_MAIN_MODE_OFFBOARD = 6
#: ArduPilot's GUIDED mode number by vehicle (ArduCopter/mode.h, ArduPlane/mode.h, Rover/mode.h,
#: ArduSub/mode.h), keyed by the HEARTBEAT's MAV_TYPE
_COPTER_TYPES = {2, 3, 4, 13, 14, 15, 29}     # quadrotor, coaxial, helicopter, hexa, octo, tri, dodeca
_PLANE_TYPES = {1, 16, 19, 20, 21, 22, 23, 24, 25}  # fixed wing, flapping wing, the VTOLs
_ROVER_TYPES = {10, 11}                        # ground rover, surface boat
_SUB_TYPES = {12}
ARDUPILOT_GUIDED = {**{t: 4 for t in _COPTER_TYPES | _SUB_TYPES}, **{t: 15 for t in _PLANE_TYPES | _ROVER_TYPES}}


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def enu_from_ned(north: float, east: float, down: float) -> tuple[float, float, float]:
    """A NED vector as ENU (east, north, up)."""
    return east, north, -down


def yaw_enu_from_ned(yaw_ned_rad: float) -> float:
    """Heading from north clockwise (NED) -> from east anticlockwise (ENU), in [-pi, pi)."""
    return wrap(math.pi / 2.0 - yaw_ned_rad)


def rates_flu_from_frd(p: float, q: float, r: float) -> tuple[float, float, float]:
    """Body rates FRD -> FLU (y and z flip)."""
    return p, -q, -r


@dataclass(frozen=True)
class VehicleState:
    """What our odometry says, in ENU / FLU (level body axes at the heading)."""

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    v_forward_m_s: float
    v_left_m_s: float
    v_up_m_s: float
    yaw_rate_rad_s: float


def vehicle_state(local_ned: tuple[float, float, float, float, float, float],
                  attitude: tuple[float, float, float, float, float, float]) -> VehicleState:
    """From ``LOCAL_POSITION_NED`` (x, y, z, vx, vy, vz) and ``ATTITUDE`` (roll, pitch, yaw,
    rollspeed, pitchspeed, yawspeed): the pose in ENU about the EKF origin, the heading, the
    velocity in the level body axes at that heading (as our odometry's twist), the turn rate
    (the body yaw rate, FLU). Roll and pitch are not carried: our nodes fly level."""
    x, y, z, vx, vy, vz = local_ned
    e, n, u = enu_from_ned(x, y, z)
    ve, vn, vu = enu_from_ned(vx, vy, vz)
    yaw = yaw_enu_from_ned(attitude[2])
    c, s = math.cos(yaw), math.sin(yaw)
    return VehicleState(e, n, u, yaw, c * ve + s * vn, -s * ve + c * vn, vu, rates_flu_from_frd(*attitude[3:6])[2])


@dataclass(frozen=True)
class Setpoint:
    """``SET_POSITION_TARGET_LOCAL_NED``'s fields for a velocity and yaw-rate setpoint."""

    vx_m_s: float  # north
    vy_m_s: float  # east
    vz_m_s: float  # down
    yaw_rate_rad_s: float  # NED: positive clockwise seen from above
    type_mask: int = VELOCITY_YAW_RATE_MASK
    coordinate_frame: int = MAV_FRAME_LOCAL_NED


def setpoint(v_m_s: float, omega_rad_s: float, climb_m_s: float, yaw_enu_rad: float) -> Setpoint:
    """Our command (speed along the heading, turn rate left positive, climb rate up) as a local
    NED velocity and yaw-rate setpoint, the velocity along the vehicle's present heading."""
    ve, vn = v_m_s * math.cos(yaw_enu_rad), v_m_s * math.sin(yaw_enu_rad)
    return Setpoint(vn, ve, -climb_m_s, -omega_rad_s)


def command_of(sp: Setpoint, yaw_enu_rad: float) -> tuple[float, float, float]:
    """The other way (the sim's MAVLink vehicle reads a setpoint): (v, omega, climb) with v the
    velocity's component along the heading."""
    ve, vn, vu = enu_from_ned(sp.vx_m_s, sp.vy_m_s, sp.vz_m_s)
    return ve * math.cos(yaw_enu_rad) + vn * math.sin(yaw_enu_rad), -sp.yaw_rate_rad_s, vu


@dataclass(frozen=True)
class Mode:
    """What a HEARTBEAT says about the autopilot's mode."""

    autopilot: str        # "px4", "ardupilot" or "other"
    name: str             # "OFFBOARD", "GUIDED", or the mode number
    accepts_setpoints: bool
    armed: bool


def mode_of(autopilot: int, mav_type: int, base_mode: int, custom_mode: int) -> Mode:
    """The autopilot's mode, and whether it flies our setpoints in it: PX4 in OFFBOARD, ArduPilot
    in GUIDED (its number for the vehicle type); any other autopilot never."""
    armed = bool(base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
    if autopilot == MAV_AUTOPILOT_PX4:
        main = (int(custom_mode) >> 16) & 0xFF
        ok = main == PX4_MAIN_MODE_OFFBOARD
        return Mode("px4", "OFFBOARD" if ok else f"main_mode {main}", ok, armed)
    if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA:
        guided = ARDUPILOT_GUIDED.get(int(mav_type))
        ok = guided is not None and int(custom_mode) == guided
        return Mode("ardupilot", "GUIDED" if ok else f"mode {int(custom_mode)}", ok, armed)
    return Mode("other", f"autopilot {autopilot} mode {custom_mode}", False, armed)


def geodetic_origin(lat_e7: int, lon_e7: int, alt_mm: int) -> tuple[float, float, float]:
    """``GPS_GLOBAL_ORIGIN`` / ``HOME_POSITION``'s position as (lat deg, lon deg, alt m AMSL)."""
    return lat_e7 * 1e-7, lon_e7 * 1e-7, alt_mm * 1e-3
