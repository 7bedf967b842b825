"""``python -m uav_fuzzy_sim.bringup``: bring the node graph up, record a run, bring it down.

Starts ``uav_sim``, ``conflict_detector`` and ``fuzzy_controller`` as separate processes (params
files from config/params, the scenario's effective profile, namespace, remappings), has the
sim log the ground truth of every step (``truth.csv``), and writes ``metrics.json``
(``runner: ros_graph``) from that truth (the controller's ``nav_status`` adds the modes and
resolutions), ``trajectory.png`` and ``summary.md`` like the in-process runner. Watches the children: when a
node dies the run stops and the exit code is 1 with the node named (``--respawn``: the node is
started again and the run carries on). Ctrl-C / SIGTERM stop
every child; no process is left behind. Discovery is limited to this host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless ``--network`` is given.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from uav_fuzzy_nav.configio import ConfigError, config_dir
from uav_fuzzy_nav.profile import profile_to_mapping

from .metrics import StepRow, build_metrics, write_trajectory_csv
from .run import summary_table
from .scenario import Scenario, load_scenario, scenario_names
from .truth import TruthRow, TruthTail, read_truth

NODES = (("uav_sim", "uav_fuzzy_sim.sim_node", "uav_sim.yaml"),
         ("conflict_detector", "uav_fuzzy_nav.detector_node", "conflict_detector.yaml"),
         ("fuzzy_controller", "uav_fuzzy_nav.controller_node", "fuzzy_controller.yaml"))


class Stalled(RuntimeError):
    """The run made no progress (no new truth step) for too long."""


class NodeDied(RuntimeError):
    def __init__(self, name: str, code: int):
        super().__init__(f"node {name} exited with code {code}")
        self.name, self.code = name, code


class Graph:
    """The three node processes of one run."""

    def __init__(self, scenario: str, profile_path: Path, clock: str, namespace: str, log_dir: Path,
                 extra: dict[str, list[str]] | None = None, only: tuple[str, ...] | None = None,
                 truth: Path | None = None, wait_for: tuple[str, ...] = ()):
        self.procs: dict[str, subprocess.Popen] = {}
        self.cmds: dict[str, list[str]] = {}
        self.respawns: dict[str, int] = {}
        self.log_dir = log_dir
        self.logs = []
        params = config_dir() / "params"
        for name, module, params_file in NODES:
            if only is not None and name not in only:
                continue
            cmd = [sys.executable, "-m", module, "--ros-args", "--params-file", str(params / params_file),
                   "-p", f"profile:={profile_path}"]
            if namespace:
                ns = namespace.strip("/")
                # /clock is absolute: each namespaced graph gets its own, so that graphs side by side
                # in one domain do not share a time base
                cmd += ["-r", f"__ns:=/{ns}", "-r", f"/clock:=/{ns}/clock"]
            if name == "uav_sim":
                waits = ",".join(("conflict_detector", "fuzzy_controller") + tuple(wait_for))
                cmd += ["-p", f"scenario:={scenario}", "-p", f"clock_mode:={clock}", "-p", f"wait_for_nodes:=[{waits}]"]
                if truth is not None:
                    cmd += ["-p", f"truth_file:={truth}"]
            if clock == "lockstep":
                # No wall clock decides a lockstep step: the nodes wait for each stamp's inputs,
                # and commands carry the stamp of the state they answer.
                if name != "uav_sim":
                    cmd += ["-p", "lockstep:=true"]
                if name != "conflict_detector":
                    cmd += ["-p", "cmd_vel_stamped:=true"]
            cmd += (extra or {}).get(name, [])
            self.cmds[name] = cmd
            self._start(name, "w")

    def _start(self, name: str, mode: str) -> None:
        log = open(self.log_dir / f"{name}.log", mode)  # noqa: SIM115 - closed in stop()
        self.logs.append(log)
        self.procs[name] = subprocess.Popen(self.cmds[name], stdout=log, stderr=subprocess.STDOUT,
                                            start_new_session=True)

    def respawn(self, name: str) -> None:
        """Start ``name`` again (same command line; its log is appended to)."""
        self.respawns[name] = self.respawns.get(name, 0) + 1
        self._start(name, "a")

    def dead(self) -> NodeDied | None:
        for name, p in self.procs.items():
            code = p.poll()
            if code is not None:
                return NodeDied(name, code)
        return None

    def stop(self, grace_s: float = 5.0) -> dict[str, int]:
        """SIGINT, then SIGTERM, then SIGKILL to whole process groups; returns exit codes."""
        for sig, wait in ((signal.SIGINT, grace_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            alive = [p for p in self.procs.values() if p.poll() is None]
            if not alive:
                break
            for p in alive:
                try:
                    if sig == signal.SIGKILL:  # last resort: leave the hung node's stacks in its log
                        os.kill(p.pid, signal.SIGUSR1)
                        time.sleep(0.2)
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            for p in alive:
                try:
                    p.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for log in self.logs:
            log.close()
        return {name: p.returncode for name, p in self.procs.items()}


def make_recorder(namespace: str):
    """A node recording nav_status by the stamp it answers, and the mode. It subscribes to odom
    only so that the sim (which waits for it) cannot start before it is listening."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from std_msgs.msg import String

    from uav_fuzzy_nav.ros import qos

    class Recorder(Node):
        def __init__(self):
            super().__init__("bringup_recorder", namespace=namespace or "")
            self.status: dict[int, dict[str, str]] = {}
            self.mode = ""
            self.received = 0  # messages taken (the drain loop stops when this stops growing)
            self.done_ns: int | None = None  # stamp of the first DONE status
            self.status_sub = self.create_subscription(DiagnosticStatus, "nav_status", self._on_status, qos.RECORD)
            self.create_subscription(String, "nav_mode", self._on_mode, qos.LATCHED)
            self.odom_sub = None

        def arm(self) -> bool:
            """Subscribe to odom (which the sim counts before its first step) only once nav_status
            is matched to the controller, so that no step's status can be missed."""
            if self.odom_sub is None and self.status_sub.get_publisher_count() >= 1:
                self.odom_sub = self.create_subscription(Odometry, "odom", self._on_odom, qos.RECORD)
            return self.odom_sub is not None

        def _on_odom(self, msg):
            self.received += 1

        def _on_status(self, msg):
            self.received += 1
            values = {kv.key: kv.value for kv in msg.values}
            if values.get("stamp_ns"):  # commands from the timer (hold, loiter, waiting) answer no stamp
                ns = int(values["stamp_ns"])
                self.status.setdefault(ns, values)
                if values.get("mode") == "DONE" and (self.done_ns is None or ns < self.done_ns):
                    self.done_ns = ns

        def done_step(self, dt_s: float) -> int | None:
            """The step of the first DONE status, or None."""
            return None if self.done_ns is None else int(round(self.done_ns / (dt_s * 1e9)))

        def drain(self, executor, wait_s: float, max_calls: int = 1000) -> None:
            """Take every message waiting (one spin_once takes one): a recorder that falls behind
            the graph must not lose the statuses still queued when the run ends."""
            executor.spin_once(timeout_sec=wait_s)
            for _ in range(max_calls):
                before = self.received
                executor.spin_once(timeout_sec=0.0)
                if self.received == before:
                    break

        def _on_mode(self, msg):
            self.mode = msg.data

    return Recorder()


def rows_from_truth(truth: list[TruthRow], status: dict[int, dict[str, str]], dt_s: float) -> list[StepRow]:
    """One StepRow per truth step (state and applied command from the sim); mode, critical
    object and waypoint statuses from the controller's nav_status of that stamp (``NO_STATUS``
    where it sent none)."""
    rows = []
    last: dict[str, str] = {}
    for r in truth:
        s = status.get(int(round(r.k * dt_s * 1e9)))
        if s is None:  # no status for this step: the waypoint progress carries over, the mode is unknown
            s = {"reached": last.get("reached", ""), "aborted": last.get("aborted", "")}
        else:
            last = s
        ints = lambda key: tuple(int(i) for i in s.get(key, "").split(",") if i)  # noqa: E731
        point = (float(s["critical_x"]), float(s["critical_y"])) if s.get("critical_x") else None
        rows.append(StepRow(t=r.t_s, x=r.x_m, y=r.y_m, psi=r.psi_rad, v=r.v_m_s, mode=s.get("mode", "NO_STATUS"),
                            critical=s.get("critical", "none"), critical_xy=point, direction=s.get("direction", "none"),
                            cmd_v=r.cmd_v_m_s, cmd_omega=r.cmd_omega_rad_s, reached=ints("reached"),
                            aborted=ints("aborted")))
    return rows


def run_graph(scenario: Scenario, scenario_ref: str, clock: str, out: Path, namespace: str,
              timeout_s: float, rclpy_mod, respawn: bool = False, stall_s: float = 30.0) -> dict:
    """One scenario through the graph; returns its metrics (and writes its files)."""
    wall0 = time.perf_counter()
    d = out / scenario.name
    (d / "logs").mkdir(parents=True, exist_ok=True)
    profile_path = d / "profile.yaml"
    profile_path.write_text(yaml.safe_dump(profile_to_mapping(scenario.profile), sort_keys=False))
    truth_path = (d / "truth.csv").resolve()
    truth_path.unlink(missing_ok=True)
    recorder = make_recorder(namespace)
    graph = Graph(scenario_ref, profile_path.resolve(), clock, namespace, d / "logs", truth=truth_path,
                  wait_for=("bringup_recorder",))
    dt = scenario.profile.vehicle.dt_s
    n_max = int(round(scenario.duration_s / dt))
    tail = TruthTail(truth_path)
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor()
    executor.add_node(recorder)
    try:
        deadline = time.monotonic() + timeout_s
        progress_at = time.monotonic()
        while True:
            recorder.drain(executor, 0.02)
            recorder.arm()
            restarts = tail.restarts
            if tail.poll():
                progress_at = time.monotonic()
            if tail.restarts != restarts:  # a respawned sim: the run starts over, so do its statuses
                recorder.status.clear()
            died = graph.dead()
            if died and respawn:
                print(f"warning: {died}; respawning it ({graph.respawns.get(died.name, 0) + 1})", file=sys.stderr)
                graph.respawn(died.name)
            elif died:
                raise died
            rows = tail.rows
            if rows and (rows[-1].collided or len(rows) >= n_max):
                break
            k_done = recorder.done_step(dt)
            if k_done is not None and len(rows) > k_done:
                break
            if rows and time.monotonic() - progress_at > stall_s:
                raise Stalled(f"{scenario.name}: no step for {stall_s:.0f} s after step {len(rows) - 1} "
                              f"(see {d / 'logs'})")
            if time.monotonic() > deadline:
                raise TimeoutError(f"{scenario.name}: no end within {timeout_s:.0f} s of wall time")
        # let the last statuses in: until the status of the last step has come (or 5 s)
        # (or until nothing more arrives for 0.2 s, at most 5 s)
        last_ns = int(round((len(tail.rows) - 1) * dt * 1e9)) if tail.rows else 0
        start = now = time.monotonic()
        heard_at, count = now, recorder.received
        while now < start + 5.0 and now < heard_at + 0.2 and not (last_ns in recorder.status and now > start + 0.2):
            recorder.drain(executor, 0.02)
            now = time.monotonic()
            if recorder.received != count:
                heard_at, count = now, recorder.received
    finally:
        codes = graph.stop()
        executor.remove_node(recorder)
        executor.shutdown(timeout_sec=1.0)
        recorder.destroy_node()
    truth = read_truth(truth_path)  # every step the sim took, checked contiguous
    k_done = recorder.done_step(dt)
    cut = len(truth) if k_done is None else min(len(truth), k_done + 1)
    truth = truth[:cut]
    rows = rows_from_truth(truth, recorder.status, dt)
    metrics, trace = build_metrics(scenario, rows, "ros_graph", time.perf_counter() - wall0,
                                   truth=(np.array([r.min_separation_m for r in truth]),
                                          np.array([r.collided for r in truth])))
    metrics["clock"] = clock
    metrics["node_exit_codes"] = codes
    metrics["respawns"] = graph.respawns
    metrics["steps_without_status"] = sum(r.mode == "NO_STATUS" for r in rows)
    metrics["steps_without_fresh_command"] = sum(r.cmd_age_steps > 0 or r.cmd_source != "controller" for r in truth)
    (d / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    write_trajectory_csv(trace, d / "trajectory.csv")
    from .plots import plot_trajectory
    plot_trajectory(scenario, trace, metrics, d / "trajectory.png")
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.bringup", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", required=True, help="scenario name, a YAML path, or 'all'")
    parser.add_argument("--clock", choices=["lockstep", "realtime"], default="lockstep")
    parser.add_argument("--out", default="results")
    parser.add_argument("--namespace", default="", help="ROS namespace of the graph (default: none)")
    parser.add_argument("--network", action="store_true", help="allow DDS discovery beyond this host")
    parser.add_argument("--timeout-s", type=float, default=600.0, help="wall-time limit per scenario")
    parser.add_argument("--respawn", action="store_true",
                        help="restart a node that dies instead of stopping the run (a respawned controller "
                             "restarts the mission from its first waypoint; a respawned sim restarts the scenario)")
    parser.add_argument("--foxglove", nargs="?", type=int, const=8765, default=None, metavar="PORT",
                        help="serve a live Foxglove view on ws://127.0.0.1:PORT (default 8765) during the run "
                             "(uav_fuzzy_sim.liveview, its own process; log in OUT/liveview.log)")
    args = parser.parse_args(argv)
    try:
        refs = scenario_names() if args.scenario == "all" else [args.scenario]
        scenarios = [(load_scenario(r), r) for r in refs]
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not args.network:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    import rclpy

    def on_signal(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(args=[], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    out = Path(args.out)
    all_metrics = []
    view = None
    if args.foxglove is not None:  # live Foxglove view (README "Live view (Foxglove)")
        from . import liveview
        out.mkdir(parents=True, exist_ok=True)
        view = liveview.spawn(args.foxglove, args.namespace, out / "liveview.log")
    try:
        for sc, ref in scenarios:
            m = run_graph(sc, ref, args.clock, out, args.namespace, args.timeout_s, rclpy, args.respawn)
            all_metrics.append(m)
            print(f"{sc.name}: goal={m['goal_reached']} min_sep={m['min_separation_m']:.2f} m "
                  f"collided={m['collided']} steps={m['steps']} wall={m['wall_time_s']:.1f} s -> {out / sc.name}")
    except NodeDied as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except (TimeoutError, Stalled) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted: graph stopped", file=sys.stderr)
        return 130
    finally:
        if view is not None:
            liveview.stop(view)
        rclpy.try_shutdown()
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.md").write_text(f"# Scenario summary (ROS graph, {args.clock})\n\n" + summary_table(all_metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
