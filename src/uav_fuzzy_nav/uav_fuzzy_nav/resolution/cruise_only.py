"""``none``: the inverse-dynamics cruise controller U_I only (the unequipped reference)."""
from __future__ import annotations

from functools import cached_property

import numpy as np

from ..guidance import CascadeController, GuidanceState
from ..perception import Detection
from .base import Baseline, _command


class CruiseOnly(Baseline):
    """``none``: U_I to the waypoint, no avoidance.

    Its fused form (``kernel``) is the cascade's vector of the same profile with
    ``P_CRUISE_ONLY`` set: the fused loop then flies U_I alone (the compiled ``cruise``, the
    same law as ``inverse_dynamics_cruise``) and detects nothing, so every Monte Carlo run's
    unequipped reference costs a fraction of a detecting stage's step. The fuzzy tables in the
    tuple only fill the kernel's arguments."""

    name = "none"

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        idle = np.zeros(len(psi), dtype=bool)
        v_c, w_c = self._or_cruise(idle, v, omega, position, psi, v, omega, waypoint, final)
        return _command(v_c, w_c, idle), state

    @cached_property
    def kernel(self) -> tuple | None:
        from ..compiled import cascade as k
        fused = CascadeController.from_config(self.profile).kernel
        if fused is None:
            return None
        prm = fused[0].copy()
        prm[k.P_CRUISE_ONLY] = 1.0
        return (prm, *fused[1:])

    @property
    def compiled(self) -> bool:
        return self.kernel is not None
