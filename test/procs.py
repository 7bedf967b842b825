"""Process bookkeeping for the tests that start node processes: who is alive, who a process
started (so that teardown can check that nothing is left behind)."""
import csv
import math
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


def fly_graph_and_inproc(scenario: str, out, *bringup_args: str, timeout_s: float = 400) -> None:
    """``scenario`` (a name or group) through the lockstep graph into ``out/graph`` and through
    the in-process runner into ``out/inproc``; both must exit 0."""
    proc = bringup("--scenario", scenario, "--out", str(out / "graph"), *bringup_args)
    _, err = proc.communicate(timeout=timeout_s)
    assert proc.returncode == 0, err[-2000:]
    inproc = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", "--scenario", scenario, "--out",
                             str(out / "inproc"), "--no-plot"], capture_output=True, text=True)
    assert inproc.returncode == 0, inproc.stderr


def path_deviation_m(a_csv, b_csv) -> tuple[int, int, float]:
    """(rows of a, rows of b, the largest horizontal distance between their positions row by row)
    of two ``trajectory.csv`` files."""
    a, b = read_csv(a_csv), read_csv(b_csv)
    dev = max((math.hypot(float(x["x_m"]) - float(y["x_m"]), float(x["y_m"]) - float(y["y_m"]))
               for x, y in zip(a, b)), default=0.0)
    return len(a), len(b), dev


def stop_graph(graph) -> tuple[dict[str, int], list[int]]:
    """Stop every process of a ``supervisor.Graph``: (exit codes, pids). For a ``finally`` block:
    check them with ``check_stopped`` after it, so that a failure of the test itself comes first."""
    pids = [p.pid for p in graph.procs.values()]
    return graph.stop(), pids


def check_stopped(codes: dict[str, int], pids: list[int]) -> None:
    """Every process exited 0 and none is left."""
    assert all(code == 0 for code in codes.values()), codes
    assert not any(alive(pid) for pid in pids)
