"""``orca``: RVO2's ORCA (``pyrvo``), own-ship and intruders in view as agents, scan returns as static agents."""
from __future__ import annotations

import numpy as np

from ..guidance import AVOID, CRUISE, GuidanceState
from ..perception import Detection
from ..profile import Profile
from .base import Baseline, _command, _scan_world, _xy, heading_command


class Orca(Baseline):
    """``orca``: RVO2's ORCA through ``pyrvo``, as a user would set it up for this UAV: own-ship
    and intruders of radius r_a each (ORCA shares the avoidance between two agents; an intruder
    that does not cooperate leaves half undone, so the combined radius 2 r_a asks for r_a from
    own-ship alone), neighbours within the sensing range, time horizon = the look-ahead, intruders
    in view as agents with their velocities, scan returns (every ``static_stride``-th) as
    stationary agents of radius 0.05 m. ORCA's new velocity is flown as heading and speed
    commands."""

    name = "orca"

    def __init__(self, profile: Profile, static_stride: int = 5, radius_m: float | None = None):
        super().__init__(profile)
        import pyrvo  # optional dependency (requirements.txt); imported only when used
        self._rvo = pyrvo
        self.stride = static_stride
        self.radius = radius_m if radius_m is not None else profile.guidance.r_a_m

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        g, lim = self.profile.guidance, self.profile.vehicle
        B = len(psi)
        m = det.intruder_metrics
        pts, valid = _scan_world(self._ranges(B)[:, ::self.stride], self.angles[::self.stride], position, psi)
        psi_d, speed_d, active = psi.copy(), v.copy(), np.zeros(B, dtype=bool)
        # With no neighbour ORCA returns the preferred velocity (when within the agent's max
        # speed): not active, and the command is the cruise command; skip the simulator there.
        alone = ~(det.intruder_valid.any(axis=1) | valid.any(axis=1)) & (g.cruise_speed_m_s <= lim.v_max_m_s)
        for b in np.flatnonzero(~alone):
            sim = self._rvo.RVOSimulator()
            sim.set_time_step(lim.dt_s)
            sim.set_agent_defaults(self.profile.sensing.range_m, 16, g.lookahead_s, 2.0, self.radius, lim.v_max_m_s,
                                   (0.0, 0.0))
            own_v = v[b] * np.array([np.cos(psi[b]), np.sin(psi[b])])
            me = sim.add_agent(_xy(position[b]))
            sim.set_agent_velocity(me, _xy(own_v))
            wp = waypoint[b] - position[b]
            pref = g.cruise_speed_m_s * wp / max(np.linalg.norm(wp), 1e-9)
            sim.set_agent_pref_velocity(me, _xy(pref))
            for j in np.flatnonzero(det.intruder_valid[b]):
                p_a = position[b] + m.range_m[b, j] * np.array([np.cos(m.bearing_rad[b, j]), np.sin(m.bearing_rad[b, j])])
                v_a = own_v - m.v_r[b, j]
                a = sim.add_agent(_xy(p_a))
                sim.set_agent_velocity(a, _xy(v_a))
                sim.set_agent_pref_velocity(a, _xy(v_a))
                sim.set_agent_radius(a, self.radius)
            for k in np.flatnonzero(valid[b]):
                a = sim.add_agent(_xy(pts[b, k]))
                sim.set_agent_max_speed(a, 0.0)
                sim.set_agent_radius(a, 0.05)
                sim.set_agent_pref_velocity(a, (0.0, 0.0))
            sim.do_step()
            out = sim.get_agent_velocity(me)
            ov = np.array([out.x, out.y])
            speed_d[b] = np.linalg.norm(ov)
            psi_d[b] = np.arctan2(ov[1], ov[0]) if speed_d[b] > 1e-6 else psi[b]
            active[b] = np.linalg.norm(ov - pref) > 0.05
        v_h, w_h = heading_command(position, psi, v, omega, psi_d, speed_d, self.profile)
        v_out, w_out = self._or_cruise(active, v_h, w_h, position, psi, v, omega, waypoint, final)
        return _command(v_out, w_out, active), GuidanceState(np.where(active, AVOID, CRUISE), state.direction,
                                                              state.static_direction)


#: the tuned variant's theta_w scaling, chosen on a 500-encounter set (seed 1) from {1, 2, 3, 5}:
#: 1 -> p_los 0.130, 2 -> 0.100, 3 -> 0.098, 5 -> 0.100 (docs/evaluation.md "Safety")
