"""Input freshness and step synchronization, one implementation for both nodes (no rclpy).

In the spirit of nav2 collision monitor's ``Source::sourceValid``: every input is a
:class:`Source` that knows its own last *accepted* message, and a :class:`StepSync` decides,
for each step stamp (the trigger: an odometry stamp), whether the step is

* ``READY``: every required input has a message usable for this stamp;
* ``WAIT``: a required input's message for this stamp may still come (within ``wait_s`` of
  wall time after the trigger arrived; forever in lockstep, where no wall clock decides);
* ``DEGRADED``: some required inputs have nothing usable (``Decision.missing`` names them);
* ``IMPOSSIBLE``: no required input has anything usable.

A message is usable for step stamp t when its stamp s satisfies ``t - deadline <= s <= t``
with the deadline expressed in control periods of the configured rate. Deadlines are measured
from the input's own last accepted message, so an input that streams never hides one that has
stopped, and an input whose every message is rejected goes stale like a silent one.

Times: stamps are integer nanoseconds; ``now_s`` is any monotonic clock in seconds (the steady
wall clock in the nodes, a fake clock in tests). Everything here is deterministic given the
calls and their arguments.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

READY, WAIT, DEGRADED, IMPOSSIBLE = "READY", "WAIT", "DEGRADED", "IMPOSSIBLE"


@dataclass(frozen=True)
class InputSpec:
    """One input of a step. ``deadline_periods``: oldest usable message, in control periods
    before the step's stamp (0 = only the step's own stamp)."""

    name: str
    deadline_periods: float = 2.0
    required: bool = True


@dataclass
class Source:
    """One input: its recent accepted messages by stamp, and its acceptance counts."""

    spec: InputSpec
    keep: int = 64
    messages: dict[int, Any] = field(default_factory=dict)
    last_stamp_ns: int | None = None
    last_accepted_s: float | None = None
    accepted: int = 0
    rejected: int = 0
    rejected_in_a_row: int = 0  # since the last accepted message

    def accept(self, stamp_ns: int, now_s: float, value: Any) -> None:
        """Keep the message; beyond ``keep`` the *earliest received* goes (by arrival, not by
        stamp: messages with absurd stamps cannot push the real ones out)."""
        self.messages.pop(stamp_ns, None)
        self.messages[stamp_ns] = value
        while len(self.messages) > self.keep:
            del self.messages[next(iter(self.messages))]
        self.last_stamp_ns = stamp_ns if self.last_stamp_ns is None else max(self.last_stamp_ns, stamp_ns)
        self.last_accepted_s = now_s
        self.accepted += 1
        self.rejected_in_a_row = 0

    def reject(self) -> None:
        self.rejected += 1
        self.rejected_in_a_row += 1

    def usable(self, stamp_ns: int, deadline_ns: int) -> int | None:
        """Stamp of the newest message usable for step ``stamp_ns``, or None."""
        best = None
        for s in self.messages:
            if stamp_ns - deadline_ns <= s <= stamp_ns and (best is None or s > best):
                best = s
        return best

    def wall_age_s(self, now_s: float) -> float:
        """Wall time since the last accepted message (inf if none ever was)."""
        return float("inf") if self.last_accepted_s is None else now_s - self.last_accepted_s

    def clear(self) -> None:
        self.messages.clear()
        self.last_stamp_ns = None


@dataclass(frozen=True)
class Decision:
    verdict: str
    stamp_ns: int
    use: dict[str, int | None]          # input -> stamp of the message to use (None: nothing usable)
    missing: tuple[str, ...] = ()       # required inputs with nothing usable
    late: tuple[str, ...] = ()          # inputs used with an older stamp than the step's

    def value(self, sync: "StepSync", name: str) -> Any:
        s = self.use.get(name)
        return None if s is None else sync.sources[name].messages[s]


class StepSync:
    """Steps triggered by stamped messages (odometry), each waiting for its inputs.

    ``period_s``: the control period of the configured rate; ``wait_s``: wall time a step
    waits for inputs carrying its own stamp before it goes ahead with older ones (or none);
    ``lockstep``: wait for them forever (no wall clock decides what a step computes);
    ``trigger_deadline_periods``: the trigger itself is stale (no accepted message) after
    this many periods of wall time.
    """

    def __init__(self, inputs: list[InputSpec], period_s: float, wait_s: float, lockstep: bool = False,
                 trigger_deadline_periods: float = 2.5):
        if period_s <= 0 or wait_s < 0:
            raise ValueError("period_s must be > 0 and wait_s >= 0")
        self.period_s, self.wait_s, self.lockstep = period_s, wait_s, lockstep
        self.trigger = Source(InputSpec("trigger", trigger_deadline_periods))
        self.sources = {s.name: Source(s) for s in inputs}
        self.done_ns = -1           # newest step stamp handled
        self.skipped = 0            # triggers superseded by a newer one before they could run
        self._arrived: dict[int, float] = {}  # pending trigger stamp -> wall time it arrived

    def deadline_ns(self, name: str) -> int:
        return int(round(self.sources[name].spec.deadline_periods * self.period_s * 1e9))

    # --- inputs -------------------------------------------------------------------------------
    def accept_trigger(self, stamp_ns: int, now_s: float, value: Any) -> None:
        self.trigger.accept(stamp_ns, now_s, value)
        if stamp_ns > self.done_ns:
            self._arrived[stamp_ns] = now_s
        if len(self._arrived) > len(self.trigger.messages) or any(t not in self.trigger.messages for t in self._arrived):
            # a step whose trigger message is no longer kept cannot run
            self._arrived = {t: a for t, a in self._arrived.items() if t in self.trigger.messages}

    def accept(self, name: str, stamp_ns: int, now_s: float, value: Any) -> None:
        self.sources[name].accept(stamp_ns, now_s, value)

    def reject(self, name: str) -> None:
        (self.trigger if name == "trigger" else self.sources[name]).reject()

    def reset(self) -> None:
        """Time went backward (a restarted sim): forget every stamp."""
        for src in (self.trigger, *self.sources.values()):
            src.clear()
        self._arrived.clear()
        self.done_ns = -1

    # --- decisions ----------------------------------------------------------------------------
    def decide(self, stamp_ns: int, now_s: float) -> Decision:
        """The verdict for step ``stamp_ns`` at wall time ``now_s``."""
        required = [s for s in self.sources.values() if s.spec.required]
        exact = all(stamp_ns in s.messages for s in required)
        arrived = self._arrived.get(stamp_ns, now_s)
        if not exact and (self.lockstep or now_s - arrived < self.wait_s):
            return Decision(WAIT, stamp_ns, {})
        use = {name: src.usable(stamp_ns, self.deadline_ns(name)) for name, src in self.sources.items()}
        missing = tuple(s.spec.name for s in required if use[s.spec.name] is None)
        late = tuple(n for n, s in use.items() if s is not None and s != stamp_ns)
        if not missing:
            verdict = READY
        elif len(missing) == len(required):
            verdict = IMPOSSIBLE
        else:
            verdict = DEGRADED
        return Decision(verdict, stamp_ns, use, missing, late)

    def pending(self) -> list[int]:
        return sorted(s for s in self._arrived if s > self.done_ns)

    def next_step(self, now_s: float) -> Decision | None:
        """The step to compute now, if any: the newest pending trigger whose verdict is not
        WAIT (older pending ones are superseded and counted in ``skipped``)."""
        for stamp in reversed(self.pending()):
            d = self.decide(stamp, now_s)
            if d.verdict != WAIT:
                return d
        return None

    def mark_done(self, stamp_ns: int) -> None:
        older = [s for s in self._arrived if s < stamp_ns and s > self.done_ns]
        self.skipped += len(older)
        self.done_ns = max(self.done_ns, stamp_ns)
        self._arrived = {s: t for s, t in self._arrived.items() if s > self.done_ns}

    def waiting_since(self, now_s: float) -> tuple[int, float] | None:
        """The oldest pending step and how long it has waited (s), or None."""
        p = self.pending()
        return (p[0], now_s - self._arrived[p[0]]) if p else None

    def trigger_stale(self, now_s: float) -> bool:
        """No accepted trigger within its deadline (never stale in lockstep)."""
        if self.lockstep:
            return False
        return self.trigger.wall_age_s(now_s) > self.trigger.spec.deadline_periods * self.period_s

    def stale_inputs(self, stamp_ns: int) -> tuple[str, ...]:
        """Inputs with nothing usable for ``stamp_ns`` (required or not)."""
        return tuple(n for n, s in self.sources.items() if s.usable(stamp_ns, self.deadline_ns(n)) is None)

    def counts(self) -> dict[str, tuple[int, int]]:
        """input -> (accepted, rejected); the trigger is reported as 'trigger'."""
        out = {"trigger": (self.trigger.accepted, self.trigger.rejected)}
        out.update({n: (s.accepted, s.rejected) for n, s in self.sources.items()})
        return out
