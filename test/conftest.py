"""Shared fixtures of the top-level tests."""
import subprocess
import sys

import pytest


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
    process on a general-purpose OS is promised its period; README "Fault campaign")."""
    yield from _spinners(10)
