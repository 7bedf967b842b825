"""``none``: the inverse-dynamics cruise controller U_I only (the unequipped reference)."""
from __future__ import annotations

import numpy as np

from ..guidance import GuidanceState
from ..perception import Detection
from .base import Baseline, _command


class CruiseOnly(Baseline):
    """``none``: U_I to the waypoint, no avoidance."""

    name = "none"

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        idle = np.zeros(len(psi), dtype=bool)
        v_c, w_c = self._or_cruise(idle, v, omega, position, psi, v, omega, waypoint, final)
        return _command(v_c, w_c, idle), state
