"""Stamp plausibility of a stream of stamped messages, and the motion gate of odometry (no rclpy).

A single odd stamp (zero, from the future, older than the last one) must not reset the
guidance state mid-avoidance; a real backward jump of time (a restarted sim, a bag played
again) must. :class:`StampGuard` tells the two apart; :class:`MotionGate` keeps a second
odometry source (or a corrupted message) from moving the own-ship.
"""
from __future__ import annotations

import math
from collections import deque

NEW, DUPLICATE, RESET = "NEW", "DUPLICATE", "RESET"
ZERO, FUTURE, BACKWARD = "ZERO", "FUTURE", "BACKWARD"  # rejected
REJECTED = (ZERO, FUTURE, BACKWARD)


class StampGuard:
    """Classify each stamp of one stream.

    * ``NEW``: newer than the last accepted (and not more than ``future_tolerance_ns`` ahead
      of the receiver's clock, when that clock is known);
    * ``DUPLICATE``: equal to the last accepted (a re-sent message);
    * ``RESET``: older, and time really went back: the receiver's clock went back with it
      (within the tolerance of the stamp), or ``reset_after`` stamps in a row, each older than
      the last accepted by more than the tolerance, increase (a publisher restarted on its own
      time base);
    * ``ZERO`` / ``FUTURE`` / ``BACKWARD``: rejected; the state is kept. An older stamp that
      agrees with the clock while the last one was ahead of it replaces that outlier (``NEW``).

    ``clock_ns``: the receiver's clock at reception (sim time under ``use_sim_time``), or
    None / 0 when unknown.
    """

    def __init__(self, future_tolerance_ns: int = 250_000_000, reset_after: int = 3):
        self.tol = int(future_tolerance_ns)
        self.reset_after = int(reset_after)
        self.last_ns: int | None = None
        self.reset_by_clock = False  # the last RESET had the receiver's clock as evidence
        self._older: deque[int] = deque(maxlen=max(1, self.reset_after))
        self.counts = {k: 0 for k in (NEW, DUPLICATE, RESET, *REJECTED)}

    def check(self, stamp_ns: int, clock_ns: int | None = None) -> str:
        """The verdict for ``stamp_ns`` (counted); a NEW or RESET stamp counts as the stream's
        last only once :meth:`commit` is called (the message may still fail other checks)."""
        verdict = self._classify(int(stamp_ns), clock_ns or None)
        self.counts[verdict] += 1
        return verdict

    def commit(self, stamp_ns: int) -> None:
        self.last_ns = int(stamp_ns)
        self._older.clear()

    def _classify(self, s: int, clock: int | None) -> str:
        last = self.last_ns
        if last is None:
            return FUTURE if clock is not None and s > clock + self.tol else NEW
        if s == last:
            return DUPLICATE
        if s > last:
            return FUTURE if clock is not None and s > clock + self.tol else NEW
        # older than the last accepted stamp
        self.reset_by_clock = False
        if clock is not None and clock < last - self.tol and abs(clock - s) <= self.tol:
            self.reset_by_clock = True
            return RESET  # the receiver's clock went back too: time really jumped
        if s == 0:
            return ZERO
        if clock is not None and last > clock + self.tol // 2 and abs(clock - s) <= self.tol // 2:
            return NEW  # the last stamp was an outlier ahead of the clock; this one agrees with it
        if last - s <= self.tol:
            return BACKWARD  # within the tolerance: jitter or an outlier, never a restart
        self._older.append(s)
        run = list(self._older)
        if len(run) >= self.reset_after and all(a < b for a, b in zip(run, run[1:])):
            return RESET
        return BACKWARD


class MotionGate:
    """Odometry consistency: a message whose position is farther from the last accepted one
    than the vehicle could have flown (``max_speed_m_s`` x elapsed stamp time + ``margin_m``)
    is rejected. After ``reacquire_after`` rejections in a row the next message is taken as
    the new reference (a relocalization, or the only source left)."""

    def __init__(self, max_speed_m_s: float, margin_m: float = 1.0, reacquire_after: int = 10):
        self.max_speed, self.margin, self.reacquire_after = max_speed_m_s, margin_m, reacquire_after
        self.last: tuple[int, float, float] | None = None
        self.rejected_in_a_row = 0

    def check(self, stamp_ns: int, x: float, y: float) -> bool:
        if self.last is not None and self.rejected_in_a_row < self.reacquire_after:
            s0, x0, y0 = self.last
            reach = self.max_speed * abs(stamp_ns - s0) / 1e9 + self.margin
            if math.hypot(x - x0, y - y0) > reach:
                self.rejected_in_a_row += 1
                return False
        self.last = (int(stamp_ns), x, y)
        self.rejected_in_a_row = 0
        return True

    def reset(self) -> None:
        self.last, self.rejected_in_a_row = None, 0


JUMP = "JUMP"  # rejected by the motion gate


class OdometryCheck:
    """The acceptance rule of own-ship odometry, shared by the detector and the controller:
    the stamp guard, then the motion gate; the stamp counts as the stream's last only when both
    pass (so a ghost message cannot make the real one of the same stamp look like a duplicate)."""

    def __init__(self, max_speed_m_s: float):
        self.guard = StampGuard()
        self.gate = MotionGate(max_speed_m_s)

    def check(self, stamp_ns: int, x: float, y: float, clock_ns: int | None) -> str:
        """NEW, DUPLICATE or RESET (take it; on RESET reset the state first), or a rejection:
        ZERO, FUTURE, BACKWARD, JUMP."""
        verdict = self.guard.check(stamp_ns, clock_ns)
        if verdict in REJECTED or verdict == DUPLICATE:
            return verdict
        if verdict == RESET and self.guard.reset_by_clock:
            self.gate.reset()  # a restarted sim may start anywhere; a restarted publisher may not
        if not self.gate.check(stamp_ns, x, y):
            self.guard.counts[JUMP] = self.guard.counts.get(JUMP, 0) + 1
            return JUMP
        self.guard.commit(stamp_ns)
        return verdict

    @property
    def last_ns(self) -> int | None:
        return self.guard.last_ns

    def rejected_counts(self) -> dict[str, int]:
        return {k.lower(): self.guard.counts.get(k, 0) for k in (*REJECTED, JUMP)}


def is_future(stamp_ns: int, clock_ns: int | None, tolerance_ns: int = 250_000_000) -> bool:
    """A stamp ahead of the receiver's (known) clock by more than the tolerance."""
    return bool(clock_ns) and stamp_ns > clock_ns + tolerance_ns
