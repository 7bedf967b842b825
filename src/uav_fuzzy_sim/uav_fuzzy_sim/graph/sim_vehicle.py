"""What the sim node keeps per own-ship and what it tells each one of the world: the vehicle's
state and command bookkeeping (``SimVehicle``), the traffic it is told of, its body frame and the
world's obstacles as markers. Message-free except the markers; no node."""
from __future__ import annotations

import dataclasses

import numpy as np
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from uav_fuzzy_nav.profile import Profile

from ..sim.dynamics import UAVState
from ..sim.faults import FaultInjector
from ..sim.scenario import VehicleSpec
from ..sim.world import World
from . import ardupilot_vehicle as apv
from . import mavlink_vehicle as mlv
from .truth import TruthLog


@dataclasses.dataclass
class SimVehicle:
    """One simulated own-ship: its state, its topics (under ``prefix``: '' for the single UAV of a
    paper scenario, '<name>/' for each vehicle of a multi-UAV one) and its command bookkeeping."""

    vehicle: VehicleSpec
    prefix: str
    uav: UAVState
    cmd: tuple[float, float]
    inject: FaultInjector
    pub_odom: object = None
    pub_scan: object = None
    pub_intruders: object = None
    pub_mission: object = None
    ap: "apv.ApTopics | None" = None  # vehicle_interface ardupilot (pub_odom is then ArduPilot's pose)
    mav: "mlv.MavlinkEndpoint | None" = None  # vehicle_interface mavlink (pub_odom is then the scan)
    sub_cmd: object = None
    truth: TruthLog | None = None
    cmd_source: str = "initial"
    cmd_k: int = 0                  # step at which the applied command arrived
    cmd_wall: float | None = None   # wall time of the newest command
    answered: bool = False          # lockstep: the command for the current state has come
    failsafe_steps: int = 0
    z_m: float = 0.0                # the vertical channel (dynamics.vertical_step): altitude,
    vz_m_s: float = 0.0             # climb rate,
    cmd_vz_m_s: float = 0.0         # and the climb-rate command (linear.z; 0 on failsafe: level)

    def take(self, v_m_s: float, omega_rad_s: float, vz_m_s: float, k: int, wall_s: float) -> None:
        """Fly the controller's command from step ``k`` on (a cmd_vel, or a MAVLink setpoint)."""
        self.cmd, self.cmd_vz_m_s = (float(v_m_s), float(omega_rad_s)), float(vz_m_s)
        self.cmd_source, self.cmd_k, self.cmd_wall = "controller", k, wall_s

    @property
    def profile(self) -> Profile:
        return self.vehicle.profile

    def frame(self, frame: str) -> str:
        """The vehicle's own body frame: ``<vehicle>/base_link`` in a multi-UAV scenario (REP 105
        with one tf prefix per robot), the frame as set for the single UAV."""
        return f"{self.prefix}{frame}" if self.prefix and not frame.startswith(self.prefix) else frame


def traffic_of(world: World, crafts: list[SimVehicle],
               t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Everything that flies at ``t_s``, in ``fleet.traffic``'s order: every vehicle, then the
    world's intruders; (p (V + M, 3), v (V + M, 3), radius (V + M,)) with altitude and climb
    rate. Built once per step; :func:`traffic_for` takes one vehicle's view of it."""
    p, v = world.intruder_states(t_s)
    z, vz = world.intruder_altitudes(t_s) if world.intruders else (np.zeros(0), np.zeros(0))
    own_p = np.array([[*c.uav.position[0], c.z_m] for c in crafts]).reshape(-1, 3)
    own_v = np.array([[*c.uav.velocity[0], c.vz_m_s] for c in crafts]).reshape(-1, 3)
    radii = np.array([c.vehicle.radius_m for c in crafts] + [x.radius_m for x in world.intruders], dtype=float)
    return (np.concatenate([own_p, np.column_stack([p, z])]), np.concatenate([own_v, np.column_stack([v, vz])]),
            radii)


def traffic_for(traffic: tuple[np.ndarray, np.ndarray, np.ndarray],
                i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What vehicle ``i`` is told of the traffic (as ADS-B or Remote ID would): the other
    vehicles, then the world's intruders (``traffic_of``; each row's id its index in that list:
    the track numbers of this vehicle's own traffic source); its detector applies its own field
    of regard and range (``perception.detect``), the one home of the sensing model. Returns
    (p (N, 3), v (N, 3), radius, id)."""
    p, v, radii = traffic
    keep = np.arange(len(p)) != i
    return p[keep], v[keep], radii[keep], np.arange(len(p) - 1, dtype=float)


def world_markers(world: World, frame: str) -> MarkerArray:
    """The static obstacles as markers (``world_markers``, latched): polygons as closed line
    strips, circles as cylinders."""
    arr = MarkerArray()
    for i, poly in enumerate(world.polygons):
        m = Marker(ns="obstacles", id=i, type=Marker.LINE_STRIP, action=Marker.ADD)
        m.header.frame_id = frame
        m.pose.orientation.w, m.scale.x, m.color.a = 1.0, 0.1, 1.0
        m.points = [Point(x=float(x), y=float(y)) for x, y in np.vstack([poly.vertices, poly.vertices[:1]])]
        arr.markers.append(m)
    for j, c in enumerate(world.circles):
        m = Marker(ns="obstacles", id=len(world.polygons) + j, type=Marker.CYLINDER, action=Marker.ADD)
        m.header.frame_id = frame
        m.pose.position.x, m.pose.position.y = float(c.center[0]), float(c.center[1])
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = 2 * c.radius_m
        m.scale.z, m.color.a = 0.5, 1.0
        arr.markers.append(m)
    return arr
