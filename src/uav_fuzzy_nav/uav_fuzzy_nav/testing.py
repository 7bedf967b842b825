"""pytest support for tests that start ROS nodes or processes (imported by each conftest).

Every pytest process -- a plain run, or each pytest-xdist worker -- leases one free domain id in
the safe ranges (``ros.domain``) before any test module is imported, and puts it with localhost
discovery into its environment, so that every node the tests create in-process and every
process they start inherits it. An id inherited from the caller's shell is not used: it is not
leased, and may be one that Fast DDS cannot map (above 232, a silent exit 1 at the first node).
A test that needs more domains at once asks ``lease_domain``; a test that changes
``ROS_DOMAIN_ID`` by itself fails.
"""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys

import pytest

from .ros import domain

__all__ = ["pytest_configure", "pytest_report_header", "lease_domain", "domain_id_is_the_leased_one",
           "node_process", "longest_first"]

_session: domain.Lease | None = None
_inherited: str | None = None


def pytest_configure(config) -> None:
    global _session, _inherited
    if _session is not None:  # imported by several conftests of one run
        return
    _inherited = os.environ.get("ROS_DOMAIN_ID")
    _session = domain.lease()
    os.environ.update(_session.env())


def pytest_report_header(config) -> str:
    was = f" (ROS_DOMAIN_ID={_inherited} in the environment is not used)" if _inherited is not None else ""
    return f"ROS domain: {_session.domain_id}, leased for this process, localhost discovery{was}"


@pytest.fixture
def lease_domain():
    """``lease_domain() -> int``: one more free safe domain id, held until the test ends."""
    held: list[domain.Lease] = []

    def make() -> int:
        held.append(domain.lease())
        return held[-1].domain_id

    yield make
    for lease in held:
        lease.release()


@pytest.fixture(autouse=True)
def domain_id_is_the_leased_one():
    """Every test starts and ends in this process's leased domain (``monkeypatch`` inside a test
    is undone before this check)."""
    expected = str(_session.domain_id)
    assert os.environ.get("ROS_DOMAIN_ID") == expected, "ROS_DOMAIN_ID changed outside the allocator"
    yield
    assert os.environ.get("ROS_DOMAIN_ID") == expected, "a test changed ROS_DOMAIN_ID outside the allocator"


def longest_first(items: list, names: tuple[str, ...]) -> None:
    """Put the test files ``names`` first, in that order, for a conftest's
    ``pytest_collection_modifyitems``: ``--dist loadfile`` hands files out in collection order as
    workers free up, so a long file that starts last leaves one worker busy while the other
    idles. Stable: a file's tests keep their order, unlisted files follow in theirs."""
    rank = {name: i for i, name in enumerate(names)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


@contextlib.contextmanager
def node_process(module: str, *ros_args: str, stop_timeout_s: float = 20.0):
    """One of our nodes (``python -m module --ros-args ...``) as a separate process for the
    block; on leaving it is stopped with SIGINT and must exit 0 (its output is in the failure),
    and a process that does not stop in time is killed, so none is left behind."""
    proc = subprocess.Popen([sys.executable, "-m", module, "--ros-args", *ros_args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=stop_timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
            raise AssertionError(f"{module} did not stop within {stop_timeout_s} s of SIGINT:\n{out[-3000:]}")
    assert proc.returncode == 0, f"{module} exited {proc.returncode}:\n{out[-3000:]}"

