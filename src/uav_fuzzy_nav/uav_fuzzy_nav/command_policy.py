"""What the controller commands, and why, around the cascade: the real-time command policy.

Pure (no ROS): the controller node gathers the facts (freshness, the mission, the cascade's
command) and calls these functions; the tests call them directly.

* **normal step**: the cascade's command (``step_outcome`` says why);
* **degraded**: no usable conflicts; the cascade on the controller's own detection, at v_min
  unless an intruder is being resolved (its resolution heading assumes the speed:
  ``degraded_command``);
* **loiter**: no odometry for the deadline, or neither conflicts nor scan: v_min and a left turn
  at a fraction of omega_max (``loiter_command``; the vehicle cannot stop, a circle keeps it near
  where it was); the sim's own vehicle failsafe flies the same command;
* **hold**: odometry slower than the control rate but not stale: the last command again;
* **waiting**: before the first step, the loiter command.

``timer_outcome`` decides which of waiting, loiter and hold a control period with no step
gets; ``safe_command`` is the last word on every command published (finite, within Table 3).

A **hot standby** controller (``standby``) runs all of the above on the same inputs, so that its
state (latched directions, engagements, mission progress) is warm, and publishes its commands
only while the primary is silent (``standby_publishes``).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .profile import VehicleLimits

#: the kinds of command, counted in nav_status (``commands_<kind>``)
KINDS = ("step", "degraded", "loiter", "hold", "waiting")
#: a period with no step command holds the last one once this many periods have passed
HOLD_AFTER_PERIODS = 1.25
#: the loiter turn as a fraction of omega_max, unless the node's parameter says otherwise
DEFAULT_TURN_FRACTION = 0.5


@dataclasses.dataclass
class Outcome:
    """What one published command was, for nav_status and /diagnostics."""

    kind: str                 # one of KINDS
    mode: str
    level: str                # OK, WARN, ERROR
    reason: str
    stale: tuple[str, ...] = ()
    eta: float = 1.0
    critical: str = "none"
    track: int = -1
    direction: int = 0
    point: tuple[float, float] | None = None
    answers_step: bool = True  # False for the timer's commands (hold, loiter, waiting)
    alert: tuple[int, int] | None = None  # (level, track) most severe in the conflicts flown on; None: none used


def loiter_command(limits: VehicleLimits, turn_fraction: float = DEFAULT_TURN_FRACTION) -> tuple[float, float]:
    """(v, omega) of the loiter: v_min and a left turn at ``turn_fraction`` of omega_max."""
    return limits.v_min_m_s, turn_fraction * limits.omega_max_rad_s


def safe_command(v_m_s: float, omega_rad_s: float, limits: VehicleLimits) -> tuple[float, float]:
    """The command as published: a non-finite one becomes v_min straight, then both are clipped
    to the Table 3 limits."""
    if not (np.isfinite(v_m_s) and np.isfinite(omega_rad_s)):
        v_m_s, omega_rad_s = limits.v_min_m_s, 0.0
    return (float(np.clip(v_m_s, limits.v_min_m_s, limits.v_max_m_s)),
            float(np.clip(omega_rad_s, -limits.omega_max_rad_s, limits.omega_max_rad_s)))


def altitude_hold(z_m: float, z_ref_m: float | None, limits: VehicleLimits, gain_1_s: float) -> float:
    """The climb-rate command (``linear.z``, m/s) of the altitude hold: proportional to the error
    to ``z_ref_m`` (the altitude the mission started at), within the climb-rate limit; 0 with
    no reference or a non-finite altitude. The resolution itself stays horizontal (the paper's;
    ACAS sXu's horizontal advisories likewise)."""
    if z_ref_m is None or not (np.isfinite(z_m) and np.isfinite(z_ref_m)):
        return 0.0
    return safe_climb(gain_1_s * (z_ref_m - z_m), limits)


def safe_climb(vz_m_s: float, limits: VehicleLimits) -> float:
    """The climb-rate command as published: finite (else 0, level) and within +-vz_max."""
    if not np.isfinite(vz_m_s):
        return 0.0
    return float(np.clip(vz_m_s, -limits.vz_max_m_s, limits.vz_max_m_s))


def timer_outcome(*, stepped: bool, has_mission: bool, odom_stale: bool, odom_age_s: float, odom_rejected: int,
                  since_command_s: float, period_s: float, last: Outcome, has_last_command: bool) -> Outcome | None:
    """The command a control period with no step command gets, or None (a command left less
    than a period ago, or nothing to hold). Loiter and waiting fly ``loiter_command``, hold the
    last command."""
    if since_command_s < period_s:
        return None
    if not stepped:
        return Outcome("waiting", "WAITING", "OK", "no mission yet" if not has_mission else "no odometry yet",
                       answers_step=False)
    if odom_stale:
        return Outcome("loiter", "FAILSAFE", "ERROR", f"odometry stale for {odom_age_s:.2f} s ({odom_rejected} "
                       "rejected): loitering", ("odom",), answers_step=False)
    if since_command_s >= HOLD_AFTER_PERIODS * period_s and has_last_command:
        return dataclasses.replace(last, kind="hold", level="WARN", answers_step=False,
                                   reason="odometry slower than the control rate: last command held")
    return None


def blind_outcome(stale: tuple[str, ...]) -> Outcome:
    """A step with neither conflicts nor scan: loiter."""
    return Outcome("loiter", "FAILSAFE", "ERROR", "conflicts and scan stale: loitering", stale)


def step_outcome(mode: str, reason: str, late: tuple[str, ...], scan_missing: bool, stale: tuple[str, ...],
                 **facts) -> Outcome:
    """A normal step's outcome: WARN when an input it waits for was late or missing, and why."""
    if scan_missing:
        reason += "; scan stale: waypoint abort check blind"
    elif late:
        reason += f"; late input: {', '.join(late)}"
    return Outcome("step", mode, "WARN" if late or scan_missing else "OK", reason, stale, **facts)


def step_reason(critical: str, direction: str, *, static_range_m: float = 0.0, static_bearing_deg: float = 0.0,
                track: int = -1, d_c_m: float = 0.0, tau_s: float = 0.0) -> str:
    """Why a normal step commands what it does, by its critical object (``static``,
    ``intruder`` or ``none``): the words of ``nav_status``'s reason and the mode log."""
    if critical == "static":
        return (f"static obstacle at {static_range_m:.2f} m, bearing {static_bearing_deg:.0f} deg, "
                f"passing {direction}")
    if critical == "intruder":
        return f"intruder {track} in conflict (d_c {d_c_m:.2f} m, tau {tau_s:.1f} s), resolving {direction}"
    return "no obstacle inside the safety boundary and no conflict"


def degraded_command(v_m_s: float, omega_rad_s: float, resolving_intruder: bool,
                     limits: VehicleLimits) -> tuple[float, float]:
    """The degraded mode's command: the cascade's, at v_min unless an intruder is being resolved."""
    return (v_m_s if resolving_intruder else limits.v_min_m_s), omega_rad_s


def degraded_outcome(rejected_in_a_row: int, stale: tuple[str, ...], *, intruder: int | None = None,
                     direction: int = 0, direction_name: str = "", n_tracks: int = 0,
                     static: bool = False) -> Outcome:
    """The degraded mode's outcome (FAILSAFE): why the conflicts are not used, and what the own
    detection resolves (``intruder``: its track id) or that it flies at v_min."""
    why = f"the last {rejected_in_a_row} rejected" if rejected_in_a_row else "none within the deadline"
    if intruder is not None:
        return Outcome("degraded", "FAILSAFE", "ERROR", f"conflicts stale ({why}): own detection, resolving "
                       f"intruder {intruder} {direction_name}", stale, 0.0, f"intruder:{intruder}", -1, direction)
    return Outcome("degraded", "FAILSAFE", "ERROR", f"conflicts stale ({why}): own detection (scan and {n_tracks} "
                   f"intruder tracks) at v_min", stale, 0.0, "static" if static else "none")


class DirectionLatch:
    """The resolution direction latched per intruder track between steps (the cascade's state
    is per row; tracks come and go between messages, so the direction is kept by track id)."""

    def __init__(self) -> None:
        self.by_track: dict[int, int] = {}

    def directions(self, tracks: np.ndarray) -> np.ndarray:
        """The (1, N) latched directions for this step's tracks (0: none)."""
        return np.array([[self.by_track.get(int(t), 0) for t in tracks]], dtype=int)

    def update(self, tracks: np.ndarray, directions: np.ndarray) -> None:
        """Keep the non-zero directions the cascade left for ``tracks`` (one row)."""
        self.by_track = {int(t): int(d) for t, d in zip(tracks, directions) if d != 0}

    def clear(self) -> None:
        self.by_track = {}


#: a standby takes over once the primary's last status is this many control periods old
DEFAULT_TAKEOVER_PERIODS = 1.5


def standby_publishes(primary_status_age_s: float, period_s: float,
                      takeover_periods: float = DEFAULT_TAKEOVER_PERIODS) -> bool:
    """Whether a hot standby publishes its command now: the primary's last ``nav_status`` (it
    sends one with every command it publishes) arrived ``primary_status_age_s`` ago on the steady
    clock (inf: never). While the primary answers each odometry step its status is at most about
    one period old when the standby answers the next; dead or stopped, it ages past
    ``takeover_periods`` within two steps, and the standby's command is the vehicle's from then
    until the primary answers again. A primary that is only late makes both publish for a while:
    two commands from the same core on the same inputs, never none."""
    return not primary_status_age_s < takeover_periods * period_s


def primary_answers(mode: str, primary_cmd_readers: int, own_cmd_readers: int) -> bool:
    """Whether a status of the primary shows it in control of every reader the standby reaches:
    in any mode but ``WAITING``, its ``cmd_vel`` matched to at least as many subscriptions as the
    standby's (``cmd_readers`` in its status). A primary started again (respawned) is ``WAITING``
    until its first step, and discovery matches each direction on its own: its status can reach
    the standby, and its odometry come in, while its commands do not yet reach the vehicle
    (measured: 6 steps on one command at the vehicle, 0.45-0.72 s of silence at a probe, when
    the standby stood by on the status alone). Until then the standby keeps publishing."""
    return mode != "WAITING" and primary_cmd_readers >= own_cmd_readers
