"""The Monte Carlo on a real Dask cluster: ``dask scheduler`` and two ``dask worker`` processes
started from the distributed CLI, as a user runs them (on one host here; the docs say how on
several), ``montecarlo --scheduler`` against it. One worker is SIGKILLed while it holds tasks:
no encounter is lost and every per-encounter result is the in-process run's, bit for bit."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

DASK = shutil.which("dask") or str(Path(sys.executable).with_name("dask"))
MC = [sys.executable, "-m", "uav_fuzzy_sim.montecarlo", "--generate", "160", "--seed", "5", "--controller", "fuzzy",
      "--chunk", "6", "--no-plot", "--quiet"]


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and two single-threaded workers without nannies (a killed worker stays dead),
    each its own process; all stopped at teardown."""
    f = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    sched = subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                              "--scheduler-file", str(f)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             env=env, start_new_session=True)
    procs = [sched]
    try:
        deadline = time.monotonic() + 60
        while not f.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert f.exists(), "the scheduler wrote no scheduler file within 60 s"
        address = json.loads(f.read_text())["address"]
        workers = [subprocess.Popen([DASK, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                     "--name", f"w{i}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                                    start_new_session=True) for i in range(2)]
        procs += workers
        from distributed import Client
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:  # the workers first (a worker whose scheduler is gone waits for it before it exits)
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)
                    p.wait()


def _per_encounter(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "agile_per_encounter.npz") as d:
        return {k: d[k] for k in d.files}


def test_a_cluster_of_cli_processes_gives_the_in_process_results_and_survives_a_killed_worker(cluster, tmp_path):
    address, workers = cluster
    from distributed import Client
    run = subprocess.Popen(MC + ["--scheduler", address, "--out", str(tmp_path / "cluster")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = False
    with Client(address, timeout=60) as client:
        deadline = time.monotonic() + 180
        while run.poll() is None and time.monotonic() < deadline:  # kill w0 once both hold tasks
            busy = {client.scheduler_info()["workers"][w]["name"]: len(t) for w, t in client.processing().items()
                    if w in client.scheduler_info()["workers"]}
            if busy.get("w0") and busy.get("w1"):
                os.kill(workers[0].pid, signal.SIGKILL)
                killed = True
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
    ra, rb = (json.loads((tmp_path / d / "montecarlo.json").read_text())["results"] for d in ("cluster", "local"))
    assert ra == rb
