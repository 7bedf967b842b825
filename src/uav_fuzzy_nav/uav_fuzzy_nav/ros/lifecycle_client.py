"""A lifecycle supervisor's calls from a plain rclpy node: ``get_state`` and ``change_state`` of
any managed node by its fully qualified name, spun until answered (what the lifecycle and
container tests drive our nodes with, as a foreign supervisor would)."""
from __future__ import annotations

import time

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState


def call_service(node, srv_type, name: str, request, timeout_s: float = 30.0, resend_s: float | None = None):
    """One service call from ``node``, spun until it answers (an assertion names a service that
    never comes up or does not answer within ``timeout_s``). ``resend_s``: for an idempotent
    request, send it again when no answer came within that long: a request sent just after
    ``wait_for_service`` can be lost while the server has not yet matched the client's reply
    reader (seen twice on loaded fresh clones: get_state unanswered for 30 s)."""
    cli = node.create_client(srv_type, name)
    try:
        assert cli.wait_for_service(timeout_sec=timeout_s), f"{name} never came up"
        deadline = time.monotonic() + timeout_s
        while True:
            future = cli.call_async(request)
            left = deadline - time.monotonic()
            rclpy.spin_until_future_complete(node, future, timeout_sec=min(left, resend_s or left))
            if future.done() or time.monotonic() >= deadline:
                break
        assert future.done(), f"{name} did not answer within {timeout_s} s"
        return future.result()
    finally:
        node.destroy_client(cli)


def lifecycle_state(node, fq_name: str) -> int:
    """The lifecycle state id of the node ``fq_name`` (``/ns/name``)."""
    return call_service(node, GetState, f"{fq_name}/get_state", GetState.Request(), resend_s=5.0).current_state.id


def lifecycle_change(node, fq_name: str, transition: int) -> bool:
    """Ask the node ``fq_name`` for ``transition``; whether it succeeded."""
    return call_service(node, ChangeState, f"{fq_name}/change_state",
                        ChangeState.Request(transition=Transition(id=transition))).success
