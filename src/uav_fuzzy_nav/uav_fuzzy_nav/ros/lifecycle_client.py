"""A lifecycle supervisor's calls from a plain rclpy node: ``get_state`` and ``change_state`` of
any managed node by its fully qualified name, spun until answered (what the lifecycle and
container tests drive our nodes with, as a foreign supervisor would)."""
from __future__ import annotations

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState


def call_service(node, srv_type, name: str, request, timeout_s: float = 30.0):
    """One service call from ``node``, spun until it answers (an assertion names a service that
    never comes up or does not answer within ``timeout_s``)."""
    cli = node.create_client(srv_type, name)
    try:
        assert cli.wait_for_service(timeout_sec=timeout_s), f"{name} never came up"
        future = cli.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout_s)
        assert future.done(), f"{name} did not answer within {timeout_s} s"
        return future.result()
    finally:
        node.destroy_client(cli)


def lifecycle_state(node, fq_name: str) -> int:
    """The lifecycle state id of the node ``fq_name`` (``/ns/name``)."""
    return call_service(node, GetState, f"{fq_name}/get_state", GetState.Request()).current_state.id


def lifecycle_change(node, fq_name: str, transition: int) -> bool:
    """Ask the node ``fq_name`` for ``transition``; whether it succeeded."""
    return call_service(node, ChangeState, f"{fq_name}/change_state",
                        ChangeState.Request(transition=Transition(id=transition))).success
