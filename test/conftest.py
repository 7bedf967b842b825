"""Shared fixtures of the top-level tests."""
import subprocess
import sys

import pytest

# one leased ROS domain per pytest process (and ``lease_domain`` for more): uav_fuzzy_nav.testing
from uav_fuzzy_nav.testing import *  # noqa: F401,F403


def _spinners(nice: int):
    procs = [subprocess.Popen(["nice", "-n", str(nice), sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield procs
    for p in procs:
        p.kill()
    for p in procs:
        p.wait(timeout=10)


@pytest.fixture
def busy_machine():
    """Both cores kept busy by two spinning processes at the nodes' own priority: nothing the
    wall clock does may change a lockstep result."""
    yield from _spinners(0)


@pytest.fixture
def background_load():
    """Both cores kept busy by two spinning background processes (nice 10): a loaded machine on
    which the control stack still gets the CPU it asks for (with equal-priority CPU hogs no
    process on a general-purpose OS is promised its period; docs/fault-campaign.md "Fault campaign")."""
    yield from _spinners(10)


@pytest.fixture
def foreign_rclpy(monkeypatch):
    """``make(name, domain) -> (node, executor)``: a plain rclpy node in its own context, in that
    domain on localhost (set before init; the environment restored after), shut down at teardown."""
    made = []

    def make(name: str, domain: int):
        import os

        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        node = rclpy.create_node(f"{name}_{os.getpid()}", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        made.append((ctx, node, executor))
        return node, executor

    yield make
    import rclpy
    for ctx, node, executor in made:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
