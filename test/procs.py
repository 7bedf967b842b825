"""Process bookkeeping for the tests that start node processes: who is alive, who a process
started (so that teardown can check that nothing is left behind)."""
import csv
import os
import subprocess
import sys


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def children(pid: int) -> list[int]:
    """The direct children of ``pid``."""
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def descendants(pid: int) -> list[int]:
    """Every process below ``pid``, children first."""
    kids = children(pid)
    return kids + [g for k in kids for g in descendants(k)]


def bringup(*args, **kw) -> subprocess.Popen:
    """``python -m uav_fuzzy_sim.bringup ARGS`` with its output piped (text)."""
    return subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.bringup", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def read_csv(path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))
