"""The closed loop of one control step, batched over B vehicles, in the order of the data flow:

sense (scan + intruders in view) -> detect (eq. 1-13) -> mission -> guidance (cascade,
eq. 14) -> dynamics (Table 3). The ROS graph runs the same stages in the same order.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from uav_fuzzy_nav import mission as ms
from uav_fuzzy_nav.guidance import CascadeController, Command, GuidanceState
from uav_fuzzy_nav.perception import Detection, detect, scan_angles, scan_points
from uav_fuzzy_nav.profile import Profile

from .dynamics import UAVState, step
from .world import World


@dataclass(frozen=True)
class LoopState:
    t_s: float
    uav: UAVState
    mission: ms.MissionState
    guidance: GuidanceState


@dataclass(frozen=True)
class StepRecord:
    """What one step saw and did (for metrics and tests)."""

    detection: Detection
    command: Command


def start_state(uav: UAVState, waypoints: np.ndarray, n_intruders: int) -> LoopState:
    batch = len(uav.x_m)
    return LoopState(0.0, uav, ms.MissionState.start(waypoints, batch), GuidanceState.start(batch, n_intruders))


def sense(world: World, uav: UAVState, profile: Profile) -> tuple[np.ndarray, np.ndarray]:
    """Scan ranges (B, K) over the field of regard and the beam angles (K,)."""
    rel = scan_angles(profile.sensing)
    ranges = world.cast(uav.position, uav.psi_rad[:, None] + rel[None, :], profile.sensing.range_m)
    # Ranges are float32 on the wire (sensor_msgs/LaserScan): quantize here too, so that the
    # in-process loop and the ROS graph see the same numbers.
    return ranges.astype(np.float32).astype(np.float64), rel


def closed_loop_step(state: LoopState, world: World, controller: CascadeController,
                     intruder_p: np.ndarray | None = None,
                     intruder_v: np.ndarray | None = None,
                     perceive: Callable | None = None) -> tuple[LoopState, StepRecord]:
    """Advance every vehicle one step. Intruder states default to the world's at ``state.t_s``
    (shared by the batch); pass (B, N, 2) arrays for per-encounter intruders. ``perceive``
    (e.g. a ``faults.FaultInjector``) maps the true (ranges, intruder_p, intruder_v) to what the
    avoidance stack sees."""
    profile = controller.profile
    uav = state.uav
    batch = len(uav.x_m)
    if intruder_p is None:
        p, v = world.intruder_states(state.t_s)
        intruder_p = np.broadcast_to(p, (batch,) + p.shape)
        intruder_v = np.broadcast_to(v, (batch,) + v.shape)
    ranges, rel = sense(world, uav, profile)
    if perceive is not None:
        ranges, intruder_p, intruder_v = perceive(ranges, intruder_p, intruder_v)
    position, velocity = uav.position, uav.velocity
    points = scan_points(position, uav.psi_rad, rel, ranges)
    mission, _, _ = ms.advance(state.mission, position, points,
                                           profile.guidance.waypoint_radius_m, profile.guidance.abort_radius_m)
    observe = getattr(controller, "observe_scan", None)  # baselines that use every return
    if observe is not None:
        observe(ranges)
    det = detect(position, velocity, uav.psi_rad, ranges, rel, intruder_p, intruder_v,
                 profile.sensing, profile.guidance)
    cmd, gstate = controller.step(det, position, uav.psi_rad, uav.v_m_s, uav.omega_rad_s,
                                  mission.active_waypoint(), mission.is_final(), state.guidance)
    done = mission.done
    # Once the mission is complete the vehicle holds v_min and straight flight.
    v_c = np.where(done, profile.vehicle.v_min_m_s, cmd.v_m_s)
    w_c = np.where(done, 0.0, cmd.omega_rad_s)
    new_uav = step(uav, v_c, w_c, profile.vehicle)
    dt = profile.vehicle.dt_s
    return (LoopState(state.t_s + dt, new_uav, mission, gstate),
            StepRecord(det, cmd))
