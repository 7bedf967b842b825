"""Shared fixtures of the top-level tests."""
import subprocess
import sys

import pytest

# one leased ROS domain per pytest process (and ``lease_domain`` for more): uav_fuzzy_nav.testing
from uav_fuzzy_nav.testing import *  # noqa: F401,F403


#: A CPU hog that keeps the cores busy without piling on: it spins (in 5 ms slices) while fewer
#: other tasks than there are cores are runnable (``procs_running`` of /proc/stat, which counts
#: the reader too), and sleeps while they fill the cores. On an idle machine the two of them are
#: two plain spinners; beside other work (``make test``'s other workers) they fill only what that
#: work leaves, so every core stays busy with work at their priority, and a test's load never
#: takes CPU from the suite's other tests beyond that.
TOP_UP = """
import os, time
cores = len(os.sched_getaffinity(0))
def others():
    with open("/proc/stat") as f:
        for line in f:
            if line.startswith("procs_running"):
                return int(line.split()[1]) - 1
    return 0
while True:
    if others() < cores:
        end = time.perf_counter() + 0.005
        while time.perf_counter() < end:
            pass
    else:
        time.sleep(0.005)
"""


def _spinners(nice: int):
    procs = [subprocess.Popen(["nice", "-n", str(nice), sys.executable, "-c", TOP_UP]) for _ in range(2)]
    yield procs
    for p in procs:
        p.kill()
    for p in procs:
        p.wait(timeout=10)


#: The files in the order the xdist workers should take them (``--dist loadfile`` hands files
#: out in collection order as workers free up): the longest first, so that no long file starts
#: last and leaves one worker busy while the other idles (measured on fresh clones: the
#: determinism file 280-390 s, test_graph about 250 s, the tour, the multi-UAV graph and the
#: ecosystem files about 100 s each). Unlisted files follow in their usual order.
LONGEST_FIRST = ("test_determinism.py", "test_graph.py", "test_paper_claims.py", "test_multi_graph.py",
                 "test_docs.py", "test_ecosystem.py", "test_bench_smoke.py", "test_dask_cluster.py")


def pytest_collection_modifyitems(config, items):
    longest_first(items, LONGEST_FIRST)


@pytest.fixture
def busy_machine():
    """Both cores kept busy by two spinning processes at the nodes' own priority (``TOP_UP``):
    nothing the wall clock does may change a lockstep result."""
    yield from _spinners(0)


@pytest.fixture
def background_load():
    """Both cores kept busy by two spinning background processes (nice 10, ``TOP_UP``): a loaded machine on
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


@pytest.fixture
def foreign_status_reader(foreign_rclpy):
    """``read(domain) -> (executor, statuses)``: a foreign rclpy node reading ``nav_status``
    (reliable, depth 500), each message as a dict of its key-values appended to ``statuses``."""
    def read(domain: int):
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        node, executor = foreign_rclpy("foreign_status_reader", domain)
        statuses: list[dict[str, str]] = []
        node.create_subscription(DiagnosticStatus, "nav_status", lambda s: statuses.append(
            {kv.key: kv.value for kv in s.values}), QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE))
        return executor, statuses
    return read
