"""A Dask cluster as the Monte Carlo uses it: one client per scheduler address for the whole
command, and, on the scheduler, a count of how often each of our tasks was started.

A task runs again when the worker that ran it, or held its result unread, died (the scheduler
reschedules it): every start after a task's first is a rerun. The count is the scheduler's own
(a ``SchedulerPlugin`` watching each task go to ``processing``), not something the workers
report, so a worker killed before it could say anything is still counted. The plugin is sent by
value (``cloudpickle.register_pickle_by_value``): the scheduler needs ``distributed``, not our
packages.
"""
from __future__ import annotations

import sys
from contextlib import contextmanager
from typing import Any

from distributed.diagnostics.plugin import SchedulerPlugin


class TaskStarts(SchedulerPlugin):
    """On the scheduler: how many times each task went to ``processing``, and how many workers
    left while the plugin was registered."""

    def __init__(self, name: str):
        self.name = name
        self.starts: dict[Any, int] = {}
        self.workers_removed = 0

    def transition(self, key, start, finish, *args, **kwargs):
        if finish == "processing":
            self.starts[key] = self.starts.get(key, 0) + 1

    def remove_worker(self, scheduler, worker, **kwargs):
        self.workers_removed += 1


def _tally(dask_scheduler, name: str, keys: list) -> dict:
    """Runs on the scheduler (``Client.run_on_scheduler``): the plugin's counts for ``keys``."""
    plugin = dask_scheduler.plugins[name]
    starts = [plugin.starts.get(k, 0) for k in keys]
    return {"tasks": len(keys), "task_starts": sum(starts),
            "tasks_rerun": sum(1 for s in starts if s > 1), "reruns": sum(max(0, s - 1) for s in starts),
            "workers_removed": plugin.workers_removed}


class Cluster:
    """A connected client, the plugin registered under a name of its own, and the keys of every
    task this command submitted."""

    def __init__(self, address: str):
        import cloudpickle
        from distributed import Client
        cloudpickle.register_pickle_by_value(sys.modules[__name__])
        self.address = address
        self.client = Client(address)
        self.plugin_name = f"uav-fuzzy-task-starts-{self.client.id}"
        self.client.register_plugin(TaskStarts(self.plugin_name))
        self.keys: list = []

    def submit(self, fn, task):
        future = self.client.submit(fn, task, pure=False)
        self.keys.append(future.key)
        return future

    def threads(self) -> int:
        return max(1, sum(self.client.nthreads().values()))

    def report(self) -> dict:
        """What the scheduler saw of this command's tasks (``_tally``), with the address."""
        return {"scheduler": self.address, **self.client.run_on_scheduler(_tally, name=self.plugin_name,
                                                                          keys=self.keys)}

    def close(self) -> None:
        try:
            self.client.unregister_scheduler_plugin(self.plugin_name)
        finally:
            self.client.close()


_SESSIONS: dict[str, Cluster] = {}


@contextmanager
def session(address: str):
    """One client (and one plugin) at ``address`` for everything flown inside the block (every
    set, profile and sweep of a command), so that its report covers them all."""
    c = _SESSIONS[address] = Cluster(address)
    try:
        yield c
    finally:
        del _SESSIONS[address]
        c.close()


@contextmanager
def use(address: str):
    """The session's cluster at ``address``, or a client for the block alone (a library call
    outside a session)."""
    if address in _SESSIONS:
        yield _SESSIONS[address]
        return
    c = Cluster(address)
    try:
        yield c
    finally:
        c.close()


@contextmanager
def local_cli_cluster(n_workers: int, env: dict | None = None, workdir: str | None = None):
    """A cluster on this host as a user starts one: ``dask scheduler`` and ``n_workers`` ``dask
    worker --nthreads 1 --no-nanny`` processes from the distributed CLI (a killed worker stays
    dead). Yields (address, worker processes); every process is stopped at the end, the workers
    first (a worker whose scheduler is gone waits for it before it exits). For the bench and the
    tests; on several hosts, start the same commands by hand (docs/performance.md)."""
    import json
    import os
    import shutil
    import signal
    import subprocess
    import tempfile
    import time
    from pathlib import Path

    dask = shutil.which("dask") or str(Path(sys.executable).with_name("dask"))
    env = {**(env or os.environ), "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs: list[subprocess.Popen] = []
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env, "start_new_session": True}
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        f = Path(tmp) / "scheduler.json"
        try:
            procs.append(subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                           "--scheduler-file", str(f)], **quiet))
            deadline = time.monotonic() + 60
            while not f.exists() and time.monotonic() < deadline:
                time.sleep(0.1)
            if not f.exists():
                raise RuntimeError("dask scheduler wrote no scheduler file within 60 s")
            address = json.loads(f.read_text())["address"]
            workers = [subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                         "--name", f"w{i}"], **quiet) for i in range(n_workers)]
            procs += workers
            from distributed import Client
            with Client(address, timeout=60) as client:
                client.wait_for_workers(n_workers, timeout=60)
            yield address, workers
        finally:
            for p in reversed(procs):
                if p.poll() is None:
                    os.killpg(p.pid, signal.SIGTERM)
                    try:
                        p.wait(timeout=5)
                    except subprocess.TimeoutExpired:
                        os.killpg(p.pid, signal.SIGKILL)
                        p.wait()
