"""Shared fixtures of the top-level tests."""
import subprocess
import sys

import pytest


@pytest.fixture
def busy_machine():
    """Both cores kept busy by two spinning processes for the duration of the test."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield procs
    for p in procs:
        p.kill()
    for p in procs:
        p.wait(timeout=10)
