"""The Monte Carlo on a real Dask cluster: ``dask scheduler`` and two ``dask worker`` processes
started from the distributed CLI, as a user runs them (on one host here; the docs say how on
several), ``montecarlo --scheduler`` against it. One worker is SIGKILLed while it holds tasks:
no encounter is lost and every per-encounter result is the in-process run's, bit for bit."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

MC = [sys.executable, "-m", "uav_fuzzy_sim.montecarlo", "--generate", "160", "--seed", "5", "--controller", "fuzzy",
      "--chunk", "6", "--no-plot", "--quiet"]


@pytest.fixture
def cluster():
    """A scheduler and two single-threaded workers without nannies (a killed worker stays dead),
    each its own CLI process (``cluster.local_cli_cluster``); all stopped at teardown."""
    from uav_fuzzy_sim.evaluation.montecarlo.cluster import local_cli_cluster
    with local_cli_cluster(2) as (address, workers):
        yield address, workers


def _per_encounter(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "agile_per_encounter.npz") as d:
        return {k: d[k] for k in d.files}


def test_a_cluster_of_cli_processes_gives_the_in_process_results_and_survives_a_killed_worker(cluster, tmp_path):
    address, workers = cluster
    from distributed import Client
    run = subprocess.Popen(MC + ["--scheduler", address, "--out", str(tmp_path / "cluster")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = 0  # tasks w0 held when it was killed
    with Client(address, timeout=60) as client:
        deadline = time.monotonic() + 180
        while run.poll() is None and time.monotonic() < deadline:  # kill w0 once both hold tasks
            busy = {client.scheduler_info()["workers"][w]["name"]: len(t) for w, t in client.processing().items()
                    if w in client.scheduler_info()["workers"]}
            if busy.get("w0") and busy.get("w1"):
                os.kill(workers[0].pid, signal.SIGKILL)
                killed = busy["w0"]
                break
            time.sleep(0.02)
    out, err = run.communicate(timeout=600)
    assert killed, "the run ended before both workers held tasks"
    assert run.returncode == 0, err[-3000:]
    assert workers[0].wait(timeout=10) == -signal.SIGKILL and workers[1].poll() is None
    local = subprocess.run(MC + ["--workers", "2", "--out", str(tmp_path / "local")], capture_output=True, text=True)
    assert local.returncode == 0, local.stderr[-3000:]
    a, b = _per_encounter(tmp_path / "cluster"), _per_encounter(tmp_path / "local")
    assert a.keys() == b.keys() and all(len(a[k]) == 160 for k in a)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k
    ra, rb = (json.loads((tmp_path / d / "montecarlo.json").read_text()) for d in ("cluster", "local"))
    assert ra["results"] == rb["results"]
    # the report says how many tasks ran again: at least those w0 held (each is started anew);
    # 160 encounters in chunks of 6 are 27 tasks per controller (none and fuzzy), plus one classification
    c = ra["cluster"]
    assert rb["cluster"] is None and c["scheduler"] == address and c["tasks"] == 2 * 27 + 1, c
    assert killed <= c["tasks_rerun"] <= c["reruns"] < c["tasks"] and c["workers_removed"] == 1, (killed, c)
    assert c["task_starts"] == c["tasks"] + c["reruns"], c
    assert f"{c['tasks_rerun']} of them run again" in (tmp_path / "cluster" / "report.md").read_text()
