"""Lifecycle transitions driven from a supervisor's rclpy node: ``lifecycle_msgs/srv/ChangeState``
to several managed nodes at once, surviving a request or an answer lost in DDS (``_Call``), and
``NodeDied`` for a node whose process ends meanwhile. ``supervisor.bring_up`` and ``bring_down``
drive the graph with these."""
from __future__ import annotations

import subprocess
import sys
import time


class NodeDied(RuntimeError):
    """A process of the graph ended: ``name`` is the process (a node's name, or a container's
    with its nodes in the message)."""

    def __init__(self, name: str, code: int, nodes: tuple[str, ...] = ()):
        what = f"node {name}" if not nodes or nodes == (name,) else f"process {name} ({', '.join(nodes)})"
        super().__init__(f"{what} exited with code {code}")
        self.name, self.code, self.nodes = name, code, nodes or (name,)


#: a ChangeState unanswered this long is checked with GetState. rclpy's lifecycle node serves
#: both in one mutually exclusive group, so a node busy in its transition answers the check only
#: after it: a check unanswered for 6 s is asked again by a new client, then after 12, 24 s ...
#: (a transition of up to 9 s never sees it). Only a node found in the state the
#: transition starts from is sent the request again, by a new client. Fresh clones lost the sim's
#: first configure in 4 of 5 runs (at nice 10, beside the real-time track): the request and the
#: GetState sent 3 s later were never answered, yet the same node answered the teardown's new
#: clients at once (docs/testing.md).
RESEND_S = 3.0


def _start_states() -> dict[int, int]:
    """The primary state each transition starts from (lifecycle_msgs ids)."""
    from lifecycle_msgs.msg import State, Transition
    return {Transition.TRANSITION_CONFIGURE: State.PRIMARY_STATE_UNCONFIGURED,
            Transition.TRANSITION_ACTIVATE: State.PRIMARY_STATE_INACTIVE,
            Transition.TRANSITION_DEACTIVATE: State.PRIMARY_STATE_ACTIVE,
            Transition.TRANSITION_CLEANUP: State.PRIMARY_STATE_INACTIVE,
            Transition.TRANSITION_UNCONFIGURED_SHUTDOWN: State.PRIMARY_STATE_UNCONFIGURED,
            Transition.TRANSITION_INACTIVE_SHUTDOWN: State.PRIMARY_STATE_INACTIVE,
            Transition.TRANSITION_ACTIVE_SHUTDOWN: State.PRIMARY_STATE_ACTIVE}


def _goal_states() -> dict[int, int]:
    """The primary state each transition leads to (lifecycle_msgs ids)."""
    from lifecycle_msgs.msg import State, Transition
    return {Transition.TRANSITION_CONFIGURE: State.PRIMARY_STATE_INACTIVE,
            Transition.TRANSITION_ACTIVATE: State.PRIMARY_STATE_ACTIVE,
            Transition.TRANSITION_DEACTIVATE: State.PRIMARY_STATE_INACTIVE,
            Transition.TRANSITION_CLEANUP: State.PRIMARY_STATE_UNCONFIGURED,
            **{t: State.PRIMARY_STATE_FINALIZED for t in (Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
                                                          Transition.TRANSITION_INACTIVE_SHUTDOWN,
                                                          Transition.TRANSITION_ACTIVE_SHUTDOWN)}}


class _Call:
    """One node's transition in flight: its clients, every request sent, what they said. A
    client given up is kept (its request may still be answered) and a new one made beside it."""

    def __init__(self, name: str, node, service: str, transition: int, proc: subprocess.Popen | None):
        self.name, self.node, self.service, self.transition, self.proc = name, node, service, transition, proc
        self.clients: list = []
        self.changes: list = []  # every ChangeState future sent
        self.probe = None  # the GetState in flight
        self.change_client = self._client("change_state")
        self.probe_client = self._client("get_state")
        self.sent_s = 0.0  # when the last request was sent
        self.want = "change"  # what to send next: "change", "probe", or nothing (None: waiting)
        self.wait_s = 2 * RESEND_S  # how long the check in flight may go unanswered, doubled at each renewal

    def _client(self, kind: str):
        from lifecycle_msgs.srv import ChangeState, GetState
        client = self.node.create_client(ChangeState if kind == "change_state" else GetState,
                                         self.service.rsplit("/", 1)[0] + "/" + kind)
        self.clients.append(client)
        return client

    def close(self) -> None:
        for client in self.clients:
            self.node.destroy_client(client)

    def _renew(self, kind: str, why: str) -> None:
        service = self.service.rsplit("/", 1)[0] + "/" + kind
        print(f"warning: {service}: {why}; asking again with a new client", file=sys.stderr)
        if kind == "change_state":
            self.change_client = self._client(kind)
        else:
            self.probe_client = self._client(kind)

    def poll(self, now: float, goal: dict[int, int], start: dict[int, int]):
        """True/False once the transition is known to have succeeded or failed, else None."""
        from lifecycle_msgs.msg import State, Transition
        from lifecycle_msgs.srv import ChangeState, GetState
        if self.proc is not None and self.proc.poll() is not None:
            return NodeDied(self.name, self.proc.returncode)
        answers = [bool(f.result().success) for f in self.changes if f.done() and f.result() is not None]
        if any(answers):
            return True
        if answers and len(self.changes) == 1:
            return False  # refused, the only request sent
        if self.probe is not None and self.probe.done() and self.probe.result() is not None:
            state = self.probe.result().current_state.id
            self.probe, self.wait_s = None, 2 * RESEND_S
            if state == goal.get(self.transition):
                return True
            if state >= State.TRANSITION_STATE_CONFIGURING:
                self.want, self.sent_s = None, now  # mid-transition: check again after RESEND_S
            elif state != start.get(self.transition) or answers:
                return False  # left its start state, not for the goal (failed); or a re-send refused
            else:  # still in its start state: the request never arrived
                self._renew("change_state", "the node never received the request")
                self.want = "change"
        if self.want == "change" and self.change_client.service_is_ready():
            self.changes.append(self.change_client.call_async(
                ChangeState.Request(transition=Transition(id=self.transition))))
            self.want, self.sent_s = None, now
        elif self.want == "probe" and self.probe_client.service_is_ready():
            self.probe = self.probe_client.call_async(GetState.Request())
            self.want, self.sent_s = None, now
        elif self.want is None and self.probe is None and now - self.sent_s > RESEND_S:
            self.want = "probe"  # a request unanswered: is the node busy with it, or did it never arrive?
        elif self.want is None and self.probe is not None and now - self.sent_s > self.wait_s:
            self._renew("get_state", f"no answer in {self.wait_s:g} s")  # (a busy node answers after its transition)
            self.probe, self.want, self.wait_s = None, "probe", 2 * self.wait_s
        return None


def lifecycle_calls(node, executor, calls: dict[str, tuple[str, int, subprocess.Popen | None]],
                    timeout_s: float) -> dict[str, bool | NodeDied]:
    """``lifecycle_msgs/srv/ChangeState`` calls to several nodes at once (name -> (service,
    transition id, process)): True/False per transition's success, or NodeDied for a node whose
    process is found dead while waiting. Concurrent, so that the nodes configure side by side. A
    request unanswered for ``RESEND_S`` is followed by ``get_state`` (asked again by a new client
    while unanswered, after 6, 12, 24 s ...): in the goal state, the transition succeeded;
    mid-transition, it is asked again; still in the state the transition starts from, the request
    never arrived (or failed back to it, its answer lost) and is sent again by a new client; in
    any other primary state it failed."""
    goal, start = _goal_states(), _start_states()
    pending = {name: _Call(name, node, service, transition, proc) for name, (service, transition, proc) in calls.items()}
    results: dict[str, bool | NodeDied] = {}
    try:
        deadline = time.monotonic() + timeout_s
        while len(results) < len(calls):
            now = time.monotonic()
            for name, call in pending.items():
                if name not in results and (result := call.poll(now, goal, start)) is not None:
                    results[name] = result
            if len(results) == len(calls):
                break
            if time.monotonic() > deadline:
                late = [calls[n][0] for n in calls if n not in results]
                raise TimeoutError(f"lifecycle service {', '.join(late)} did not answer within {timeout_s:.0f} s")
            executor.spin_once(timeout_sec=0.02)
        return results
    finally:
        for call in pending.values():
            call.close()


def lifecycle_call(node, executor, service: str, transition_id: int, timeout_s: float,
                   proc: subprocess.Popen | None = None, name: str = "") -> bool:
    """One ChangeState call; True when the transition succeeded (NodeDied if ``proc`` dies)."""
    result = lifecycle_calls(node, executor, {name or service: (service, transition_id, proc)}, timeout_s)
    value = next(iter(result.values()))
    if isinstance(value, NodeDied):
        raise value
    return value
