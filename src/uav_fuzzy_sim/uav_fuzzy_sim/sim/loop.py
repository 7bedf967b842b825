"""The closed loop of one control step, batched over B vehicles, in the order of the data flow:

sense (scan + intruders in view) -> detect (eq. 1-13) -> mission -> guidance (cascade,
eq. 14) -> dynamics (Table 3). The ROS graph runs the same stages in the same order.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from uav_fuzzy_nav import mission as ms
from uav_fuzzy_nav.conflict import sense_code
from uav_fuzzy_nav.guidance import CascadeController, Command, GuidanceState
from uav_fuzzy_nav.perception import Detection, IntruderMemory, remember, scan_angles, with_memory, with_vertical
from uav_fuzzy_nav.profile import Profile
from uav_fuzzy_nav.resolution.stage import ResolutionStage

from . import compiled
from .dynamics import UAVState, step
from .engines import COMPILED, LoopEngine
from .world import World


@dataclass(frozen=True)
class LoopState:
    t_s: float
    uav: UAVState
    mission: ms.MissionState
    guidance: GuidanceState
    memory: IntruderMemory | None = None  # the detection's blind-sector memory (None: none yet)


@dataclass(frozen=True)
class StepRecord:
    """What one step saw and did (for metrics and tests)."""

    detection: Detection
    command: Command


def start_state(uav: UAVState, waypoints: np.ndarray, n_intruders: int) -> LoopState:
    batch = len(uav.x_m)
    return LoopState(0.0, uav, ms.MissionState.start(waypoints, batch), GuidanceState.start(batch, n_intruders))


def sense(world: World, uav: UAVState, profile: Profile, engine: LoopEngine = COMPILED) -> tuple[np.ndarray, np.ndarray]:
    """Scan ranges (B, K) over the field of regard and the beam angles (K,). Ranges are float32
    on the wire (sensor_msgs/LaserScan): quantized here too, so that the in-process loop and the
    ROS graph see the same numbers."""
    rel = scan_angles(profile.sensing)
    return engine.cast(world, uav.position, uav.psi_rad[:, None] + rel[None, :], profile.sensing.range_m), rel


def closed_loop_step(state: LoopState, world: World, controller: ResolutionStage,
                     intruder_p: np.ndarray | None = None,
                     intruder_v: np.ndarray | None = None,
                     perceive: Callable | None = None, engine: LoopEngine = COMPILED,
                     vertical: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[LoopState, StepRecord]:
    """Advance every vehicle one step. Intruder states default to the world's at ``state.t_s``
    (shared by the batch); pass (B, N, 2) arrays for per-encounter intruders. ``perceive``
    (e.g. a ``faults.FaultInjector``) maps the true (ranges, intruder_p, intruder_v) to what the
    avoidance stack sees. ``engine``: which implementation of every stage (``engines``).
    ``vertical``: (dz, dvz) (B, N), each intruder's altitude relative to the own-ship and its rate:
    the conflicts then need the vertical test too (``perception.with_vertical``); None: planar."""
    profile = controller.profile
    uav = state.uav
    batch = len(uav.x_m)
    if intruder_p is None:
        p, v = world.intruder_states(state.t_s)
        intruder_p = np.broadcast_to(p, (batch,) + p.shape)
        intruder_v = np.broadcast_to(v, (batch,) + v.shape)
    ranges, rel = sense(world, uav, profile, engine)
    if perceive is not None:
        ranges, intruder_p, intruder_v = perceive(ranges, intruder_p, intruder_v)
    position, velocity = uav.position, uav.velocity
    g = profile.guidance
    mission, _, _ = engine.advance_mission(state.mission, position, uav.psi_rad, rel, ranges, g.waypoint_radius_m,
                                           g.abort_radius_m)
    controller.observe_scan(ranges)  # for the stages that use every return
    det = engine.detect(position, velocity, uav.psi_rad, ranges, rel, intruder_p, intruder_v, profile.sensing,
                        profile.guidance)
    memory = state.memory
    if g.intruder_memory_s > 0.0 and intruder_p.shape[1]:  # blind-sector memory (perception.remember)
        if memory is None:
            memory = IntruderMemory.start(batch, intruder_p.shape[1])
        memory, p_eff, v_eff, coasting = remember(memory, state.t_s, det.intruder_valid, intruder_p, intruder_v,
                                                  g.intruder_memory_s)
        if coasting.any():
            det = with_memory(engine.detect(position, velocity, uav.psi_rad, ranges, rel, p_eff, v_eff,
                                            profile.sensing, profile.guidance), coasting, profile.sensing)
    if vertical is not None:  # (dz, dvz) (B, N) of every intruder: the detector's vertical test
        det = with_vertical(det, vertical[0], vertical[1], profile.guidance)
    cmd, gstate = engine.resolve(controller)(det, position, uav.psi_rad, uav.v_m_s, uav.omega_rad_s,
                                             mission.active_waypoint(), mission.is_final(), state.guidance)
    done = mission.done
    # Once the mission is complete the vehicle holds v_min and straight flight.
    v_c = np.where(done, profile.vehicle.v_min_m_s, cmd.v_m_s)
    w_c = np.where(done, 0.0, cmd.omega_rad_s)
    new_uav = step(uav, v_c, w_c, profile.vehicle)
    dt = profile.vehicle.dt_s
    return (LoopState(state.t_s + dt, new_uav, mission, gstate, memory),
            StepRecord(det, cmd))


class FusedLoop:
    """The whole closed-loop step of ``closed_loop_step`` (no ``perceive`` hook) as one compiled
    call per step (``compiled.step_batch``), the state kept in preallocated arrays.

    For a stage with a fused kernel (``compiled``: the cascades with compiled fuzzy systems, and
    ``none``, U_I alone); the other baselines run through ``closed_loop_step``. ``state()`` gives the ``LoopState`` back.
    """

    def __init__(self, state: LoopState, world: World, controller: CascadeController):
        if not controller.compiled:
            raise ValueError(f"FusedLoop needs a stage with a fused kernel; {controller.name!r} has none")
        prof = controller.profile
        self.world, self.controller, self.t_s = world, controller, state.t_s
        u, m, g = state.uav, state.mission, state.guidance
        c = lambda a, dt=float: np.array(a, dtype=dt, copy=True, order="C")  # noqa: E731
        self.x, self.y, self.psi, self.v, self.w = (c(a) for a in (u.x_m, u.y_m, u.psi_rad, u.v_m_s, u.omega_rad_s))
        self.waypoints, self.status, self.active = c(m.waypoints), c(m.status, np.int64), c(m.active, np.int64)
        self.g_mode, self.g_dir, self.g_sdir = (c(a, np.int64) for a in (g.mode, g.direction, g.static_direction))
        self.rel = scan_angles(prof.sensing)
        gd = prof.guidance
        self.sensing = np.array([prof.sensing.half_for_rad, prof.sensing.range_m, gd.d_m_m, gd.lookahead_s,
                                 np.radians(gd.track_angle_deg), gd.waypoint_radius_m, gd.abort_radius_m,
                                 float(sense_code(gd.resolution_sense)), *gd.sum_widening, gd.intruder_memory_s])
        self.kernel_args = (*world.kernel_arrays, self.sensing, *controller.kernel[:1],
                            compiled.dynamics_params(prof.vehicle), *controller.kernel[1:])
        n = self.g_dir.shape[1]
        mem = state.memory or IntruderMemory.start(len(self.x), n)
        self.memory = compiled.memory_scratch(*(c(a) for a in (mem.t_s, mem.p, mem.v)))
        self.scratch = (np.empty(len(self.rel)), compiled.detection_scratch(n), np.empty(2), self.memory)
        self.cmd = np.zeros((len(self.x), 7))

    def step(self, intruder_p: np.ndarray | None = None, intruder_v: np.ndarray | None = None) -> np.ndarray:
        """Advance every vehicle one step; intruders as in ``closed_loop_step``. Returns the
        command array (B, 7): v_c, omega_c, mode, eta, kind, index, direction."""
        B = len(self.x)
        if intruder_p is None:
            p, v = self.world.intruder_states(self.t_s)
            intruder_p = np.broadcast_to(p, (B,) + p.shape)
            intruder_v = np.broadcast_to(v, (B,) + v.shape)
        self.memory[6][0] = self.t_s  # the memory's clock, as closed_loop_step's t_s
        compiled.step_batch(self.x, self.y, self.psi, self.v, self.w, self.waypoints, self.status, self.active,
                            self.g_mode, self.g_dir, self.g_sdir, intruder_p, intruder_v, self.rel,
                            *self.kernel_args, *self.scratch, self.cmd)
        self.t_s += self.controller.profile.vehicle.dt_s
        return self.cmd

    def state(self) -> LoopState:
        uav = UAVState(self.x.copy(), self.y.copy(), self.psi.copy(), self.v.copy(), self.w.copy())
        mission = ms.MissionState(self.waypoints.copy(), self.status.copy(), self.active.copy())
        memory = IntruderMemory(*(a.copy() for a in self.memory[:3]))
        return LoopState(self.t_s, uav, mission, GuidanceState(self.g_mode.copy(), self.g_dir.copy(),
                                                               self.g_sdir.copy()), memory)
