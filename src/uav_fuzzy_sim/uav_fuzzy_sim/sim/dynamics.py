"""Point-mass UAV in the plane with Table 3 lags and limits, vectorized over vehicles.

State per vehicle: position (x east, y north; m), heading psi (rad, from +x, anticlockwise),
ground speed v (m/s) and turn rate omega (rad/s). Commands: speed v_c and turn rate omega_c.

* speed: first-order lag, v_dot = (v_c - v) / tau_v, |v_dot| <= a_max, v in [v_min, v_max];
* heading: the turn rate follows omega_c through a first-order lag tau_theta
  (Table 3's "time delay for controlling the heading angle"), |omega| <= omega_max;
* both lags are discretized exactly over dt (zero-order hold on the command); position
  integrates the mean speed along the mean heading of the step.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from uav_fuzzy_nav.profile import VehicleLimits


@dataclass(frozen=True)
class UAVState:
    """Arrays of shape (B,) (or scalars) for B vehicles."""

    x_m: np.ndarray
    y_m: np.ndarray
    psi_rad: np.ndarray
    v_m_s: np.ndarray
    omega_rad_s: np.ndarray

    @classmethod
    def make(cls, x_m, y_m, psi_rad, v_m_s, omega_rad_s=0.0) -> "UAVState":
        arrs = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float))
                                     for a in (x_m, y_m, psi_rad, v_m_s, omega_rad_s)))
        return cls(*(a.copy() for a in arrs))

    @property
    def position(self) -> np.ndarray:
        """(B, 2)."""
        return np.stack([self.x_m, self.y_m], axis=-1)

    @property
    def velocity(self) -> np.ndarray:
        """(B, 2) ground velocity."""
        return np.stack([self.v_m_s * np.cos(self.psi_rad), self.v_m_s * np.sin(self.psi_rad)], axis=-1)

    def take(self, index) -> "UAVState":
        """The sub-batch ``index`` (keeps the batch axis)."""
        return UAVState(*(np.atleast_1d(a[index]) for a in
                          (self.x_m, self.y_m, self.psi_rad, self.v_m_s, self.omega_rad_s)))

    def with_(self, **kw) -> "UAVState":
        return replace(self, **kw)


def clamp_command(v_c: np.ndarray, omega_c: np.ndarray, limits: VehicleLimits) -> tuple[np.ndarray, np.ndarray]:
    """Clip a command to the vehicle limits (non-finite values become v_min and 0)."""
    v_c = np.where(np.isfinite(v_c), v_c, limits.v_min_m_s)
    omega_c = np.where(np.isfinite(omega_c), omega_c, 0.0)
    return (np.clip(v_c, limits.v_min_m_s, limits.v_max_m_s),
            np.clip(omega_c, -limits.omega_max_rad_s, limits.omega_max_rad_s))


def step(state: UAVState, v_c: np.ndarray, omega_c: np.ndarray, limits: VehicleLimits,
         dt_s: float | None = None) -> UAVState:
    """Advance every vehicle by one time step under commands (v_c, omega_c).

    Parameters
    ----------
    state : UAVState
        Current state, arrays of shape (B,).
    v_c, omega_c : ndarray
        Commanded speed (m/s) and turn rate (rad/s); clipped to the limits first.
    limits : VehicleLimits
        Table 3 limits and lags.
    dt_s : float, optional
        Step, defaults to ``limits.dt_s``.
    """
    dt = limits.dt_s if dt_s is None else dt_s
    v_c, omega_c = clamp_command(np.asarray(v_c, dtype=float), np.asarray(omega_c, dtype=float), limits)
    dv = (v_c - state.v_m_s) * (1.0 - np.exp(-dt / limits.tau_v_s))
    dv = np.clip(dv, -limits.a_max_m_s2 * dt, limits.a_max_m_s2 * dt)
    v_new = np.clip(state.v_m_s + dv, limits.v_min_m_s, limits.v_max_m_s)
    w_new = state.omega_rad_s + (omega_c - state.omega_rad_s) * (1.0 - np.exp(-dt / limits.tau_theta_s))
    w_new = np.clip(w_new, -limits.omega_max_rad_s, limits.omega_max_rad_s)
    psi_mid = state.psi_rad + 0.25 * dt * (state.omega_rad_s + w_new)
    psi_new = state.psi_rad + 0.5 * dt * (state.omega_rad_s + w_new)
    v_mid = 0.5 * (state.v_m_s + v_new)
    psi_new = (psi_new + np.pi) % (2.0 * np.pi) - np.pi
    return UAVState(
        x_m=state.x_m + dt * v_mid * np.cos(psi_mid),
        y_m=state.y_m + dt * v_mid * np.sin(psi_mid),
        psi_rad=psi_new, v_m_s=v_new, omega_rad_s=w_new,
    )


def vertical_step(z_m: np.ndarray, vz_m_s: np.ndarray, vz_c: np.ndarray, limits: VehicleLimits,
                  dt_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The vertical channel (our addition; the paper's model is planar), decoupled from the
    horizontal one: the climb rate follows the command (``linear.z``, clipped to +-vz_max; a
    non-finite one is 0, level) through the first-order lag tau_z, discretized exactly over dt;
    the altitude integrates the mean climb rate of the step. Returns (z, vz)."""
    dt = limits.dt_s if dt_s is None else dt_s
    vz_c = np.asarray(vz_c, dtype=float)
    vz_c = np.clip(np.where(np.isfinite(vz_c), vz_c, 0.0), -limits.vz_max_m_s, limits.vz_max_m_s)
    vz_new = vz_m_s + (vz_c - vz_m_s) * (1.0 - np.exp(-dt / limits.tau_z_s))
    return z_m + 0.5 * dt * (vz_m_s + vz_new), vz_new
