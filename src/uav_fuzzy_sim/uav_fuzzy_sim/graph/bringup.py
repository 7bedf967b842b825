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

from uav_fuzzy_nav.configio import ConfigError, load_yaml, params_file
from uav_fuzzy_nav.profile import profile_to_mapping
from uav_fuzzy_nav.ros import domain

from .bag import BagError
from ..evaluation.metrics import StepRow, build_metrics
from ..evaluation.run import summary_table, write_outputs
from ..sim.scenario import Scenario, expand, load_scenario
from .truth import TruthRow, TruthTail, read_truth, truth_path_of

NODES = (("uav_sim", "uav_fuzzy_sim.sim_node"),
         ("conflict_detector", "uav_fuzzy_nav.detector_node"),
         ("fuzzy_controller", "uav_fuzzy_nav.controller_node"))


class Stalled(RuntimeError):
    """The run made no progress (no new truth step) for too long."""


class RecordingIncomplete(RuntimeError):
    """The bag lacks the odometry of a step the sim took (``--record``)."""


class NodeDied(RuntimeError):
    def __init__(self, name: str, code: int):
        super().__init__(f"node {name} exited with code {code}")
        self.name, self.code = name, code


class Graph:
    """The three node processes of one run."""

    def __init__(self, scenario: str, profile_path: Path, clock: str, namespace: str, log_dir: Path,
                 extra: dict[str, list[str]] | None = None, only: tuple[str, ...] | None = None,
                 truth: Path | None = None, wait_for: tuple[str, ...] = (), managed: bool = False,
                 vehicles: dict[str, Path] | None = None):
        """``managed``: start the nodes unconfigured (``autostart:=false``) for a lifecycle
        supervisor (:func:`bring_up`) to configure and activate; else they autostart.
        ``vehicles`` (a multi-UAV scenario): vehicle name -> its profile file; each gets its own
        detector and controller in namespace ``<namespace>/<vehicle>`` (process names
        ``<vehicle>/conflict_detector``, ...), the sim one process for all."""
        self.procs: dict[str, subprocess.Popen] = {}
        self.cmds: dict[str, list[str]] = {}
        self.respawns: dict[str, int] = {}
        self.log_dir = log_dir
        self.logs = []
        ns = namespace.strip("/")
        stacks = [("", profile_path)] if vehicles is None else list(vehicles.items())
        plan = [("uav_sim", NODES[0][1], "", profile_path)] + [
            (f"{v}/{name}" if v else name, module, v, prof) for v, prof in stacks for name, module in NODES[1:]]
        for proc_name, module, vehicle, prof in plan:
            name = proc_name.rpartition("/")[2]
            if only is not None and name not in only:
                continue
            cmd = [sys.executable, "-m", module, "--ros-args", "--params-file", str(params_file(name)),
                   "-p", f"profile:={prof}"]
            node_ns = "/".join(x for x in (ns, vehicle) if x)
            if node_ns:
                cmd += ["-r", f"__ns:=/{node_ns}"]
            if ns:
                # /clock is absolute: each namespaced graph gets its own, so that graphs side by side
                # in one domain do not share a time base
                cmd += ["-r", f"/clock:=/{ns}/clock"]
            if vehicle:  # the sim publishes each vehicle's body frame under its name (REP 105 prefix)
                cmd += ["-p", f"base_frame:={vehicle}/base_link"]
            if name == "uav_sim":
                own = ("conflict_detector", "fuzzy_controller")
                stack_nodes = own if vehicles is None else tuple(f"{v}/{n}" for v, _ in stacks for n in own)
                waits = ",".join(stack_nodes + tuple(wait_for))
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
            cmd += ["-p", f"autostart:={'false' if managed else 'true'}"]
            cmd += (extra or {}).get(name, [])
            self.cmds[proc_name] = cmd
            self._start(proc_name, "w")

    def _start(self, name: str, mode: str) -> None:
        log = open(self.log_dir / f"{name.replace('/', '.')}.log", mode)  # noqa: SIM115 - closed in stop()
        self.logs.append(log)
        self.procs[name] = subprocess.Popen(self.cmds[name], stdout=log, stderr=subprocess.STDOUT,
                                            start_new_session=True)

    def respawn(self, name: str) -> None:
        """Start ``name`` again (same command line; its log is appended to)."""
        self.respawns[name] = self.respawns.get(name, 0) + 1
        cmd = self.cmds[name]
        if "autostart:=false" in cmd:  # no supervisor steps in mid-run: the new process starts itself
            self.cmds[name] = [("autostart:=true" if a == "autostart:=false" else a) for a in cmd]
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


#: parameters that mean one thing for the detector and the controller (``sync_inputs`` and the
#: deadlines do not: each node's own)
SHARED_PARAMETERS = ("use_sim_time", "profile", "rate_hz", "lockstep", "intruder_topics", "intruder_timeout_s",
                     "track_gate_m", "map_frame", "odom_frame", "base_frame")


def check_shared_parameters(files: dict[str, Path]) -> None:
    """A shared parameter (``SHARED_PARAMETERS``) that both the detector's and the controller's
    file set must have one value: raise ConfigError naming both files and the key if not."""
    values = {}
    for name, path in files.items():
        data = load_yaml(path)
        section = next((v for k, v in data.items() if str(k).rstrip("/").split("/")[-1] == name), None)
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise ConfigError(f"{path}: no '/**/{name}: ros__parameters:' section")
        values[name] = section["ros__parameters"]
    (a, va), (b, vb) = values.items()
    for key in sorted(set(va) & set(vb) & set(SHARED_PARAMETERS)):
        if va[key] != vb[key]:
            raise ConfigError(f"{files[a]} and {files[b]}: {key}: {va[key]!r} and {vb[key]!r} differ; a value "
                              f"shared by the detector and the controller must be the same in both")


class ConfigureFailed(RuntimeError):
    """A node refused its configure transition (a bad parameter: the reason is in its log)."""


def _last_error(log: Path) -> str:
    try:
        lines = [ln for ln in log.read_text(errors="replace").splitlines() if "failed" in ln or "error" in ln]
    except OSError:
        return ""
    return lines[-1].strip() if lines else ""


def lifecycle_calls(node, executor, calls: dict[str, tuple[str, int, subprocess.Popen | None]],
                    timeout_s: float) -> dict[str, bool | NodeDied]:
    """``lifecycle_msgs/srv/ChangeState`` calls to several nodes at once (name -> (service,
    transition id, process)): True/False per transition's success, or NodeDied for a node whose
    process is found dead while waiting. Concurrent, so that the nodes configure side by side."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    clients = {name: node.create_client(ChangeState, service) for name, (service, _, _) in calls.items()}
    results: dict[str, bool | NodeDied] = {}
    futures = {}
    try:
        deadline = time.monotonic() + timeout_s
        while len(results) < len(calls):
            for name, (service, transition, proc) in calls.items():
                if name in results:
                    continue
                if proc is not None and proc.poll() is not None:
                    results[name] = NodeDied(name, proc.returncode)
                elif name not in futures and clients[name].service_is_ready():
                    futures[name] = clients[name].call_async(ChangeState.Request(transition=Transition(id=transition)))
                elif name in futures and futures[name].done():
                    results[name] = bool(futures[name].result().success)
            if len(results) == len(calls):
                break
            if time.monotonic() > deadline:
                late = [calls[n][0] for n in calls if n not in results]
                raise TimeoutError(f"lifecycle service {', '.join(late)} did not answer within {timeout_s:.0f} s")
            executor.spin_once(timeout_sec=0.02)
        return results
    finally:
        for client in clients.values():
            node.destroy_client(client)


def lifecycle_call(node, executor, service: str, transition_id: int, timeout_s: float,
                   proc: subprocess.Popen | None = None, name: str = "") -> bool:
    """One ChangeState call; True when the transition succeeded (NodeDied if ``proc`` dies)."""
    result = lifecycle_calls(node, executor, {name or service: (service, transition_id, proc)}, timeout_s)
    value = next(iter(result.values()))
    if isinstance(value, NodeDied):
        raise value
    return value


def bring_up(graph: Graph, node, executor, namespace: str, respawn: bool = False, timeout_s: float = 60.0) -> None:
    """Drive the graph's lifecycle as a supervisor does: configure every node (side by side),
    then activate the detector and the controller, then the sim (which starts stepping once
    they are active). A node that dies meanwhile ends the run (NodeDied) or, with ``respawn``,
    is started again with autostart (no supervisor steps in for it mid-run)."""
    from lifecycle_msgs.msg import Transition

    prefix = f"/{namespace.strip('/')}" if namespace.strip("/") else ""
    names = list(graph.procs)  # the sim first (Graph starts it first)
    respawned: set[str] = set()
    for transition, label, groups in ((Transition.TRANSITION_CONFIGURE, "configure", [names]),
                                      (Transition.TRANSITION_ACTIVATE, "activate", [names[1:], names[:1]])):
        for group in groups:
            calls = {n: (f"{prefix}/{n}/change_state", transition, graph.procs[n]) for n in group if n not in respawned}
            for name, result in lifecycle_calls(node, executor, calls, timeout_s).items():
                if isinstance(result, NodeDied):
                    if not respawn:
                        raise result
                    print(f"warning: {result}; respawning it ({graph.respawns.get(name, 0) + 1})", file=sys.stderr)
                    graph.respawn(name)
                    respawned.add(name)
                elif not result:
                    reason = _last_error(graph.log_dir / f"{name.replace('/', '.')}.log")
                    raise ConfigureFailed(f"node {name} refused to {label}" + (f": {reason}" if reason else ""))


def bring_down(graph: Graph, node, executor, namespace: str, timeout_s: float = 3.0) -> None:
    """Deactivate, then shut down every node through its lifecycle services (the process exits 0);
    ``Graph.stop`` after it signals whatever did not stop."""
    from lifecycle_msgs.msg import Transition

    prefix = f"/{namespace.strip('/')}" if namespace.strip("/") else ""
    for name in list(graph.procs):  # the sim first: no step is taken by a half-stopped graph
        proc = graph.procs.get(name)
        if proc is None or proc.poll() is not None:
            continue
        service = f"{prefix}/{name}/change_state"
        try:
            lifecycle_call(node, executor, service, Transition.TRANSITION_DEACTIVATE, timeout_s)
            if lifecycle_call(node, executor, service, Transition.TRANSITION_INACTIVE_SHUTDOWN, timeout_s):
                proc.wait(timeout=timeout_s)  # finalized: the process exits by itself
        except (TimeoutError, subprocess.TimeoutExpired):
            continue


def make_recorder(namespace: str, vehicles: tuple[str, ...] = ("",), others: tuple[str, ...] = ()):
    """A node recording nav_status by the stamp it answers, and the mode, of every equipped
    vehicle (``vehicles``: their names, '' for the single UAV; topics ``<vehicle>/nav_status``).
    It subscribes to odom (also of the ``others``: vehicles driven from outside) only so that the
    sim, which waits for it on every vehicle's odom, cannot start before it is listening."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from std_msgs.msg import String

    from uav_fuzzy_nav.ros import qos
    from uav_fuzzy_nav.ros.diagnostics import answered_stamp, status_values

    class Recorder(Node):
        def __init__(self):
            super().__init__("bringup_recorder", namespace=namespace or "")
            self.vehicles = vehicles
            self.statuses: dict[str, dict[int, dict[str, str]]] = {v: {} for v in vehicles}
            self.modes: dict[str, str] = {v: "" for v in vehicles}
            self.received = 0  # messages taken (the drain loop stops when this stops growing)
            self.done_ns: dict[str, int] = {}  # per vehicle: stamp of its first DONE status
            self.status_subs = [self.create_subscription(DiagnosticStatus, self._topic(v, "nav_status"),
                                                         lambda m, v=v: self._on_status(m, v), qos.RECORD)
                                for v in vehicles]
            for v in vehicles:
                self.create_subscription(String, self._topic(v, "nav_mode"), lambda m, v=v: self._on_mode(m, v),
                                         qos.LATCHED)
            self.odom_subs = None
            self.gate = None  # --record: the bag recorder's ready(now), which must hold too

        @staticmethod
        def _topic(vehicle: str, name: str) -> str:
            return f"{vehicle}/{name}" if vehicle else name

        @property
        def status(self) -> dict[int, dict[str, str]]:
            """The statuses of the (first) vehicle: the single UAV's."""
            return self.statuses[self.vehicles[0]]

        @property
        def mode(self) -> str:
            return self.modes[self.vehicles[0]]

        def heard(self) -> None:
            self.received += 1

        def arm(self) -> bool:
            """Subscribe to odom (which the sim counts before its first step) only once every
            nav_status is matched to its controller, so that no step's status can be missed."""
            if self.odom_subs is None and all(s.get_publisher_count() >= 1 for s in self.status_subs) and \
                    (self.gate is None or self.gate(time.monotonic())):
                self.odom_subs = [self.create_subscription(Odometry, self._topic(v, "odom"), self._on_odom, qos.RECORD)
                                  for v in self.vehicles + others]
            return self.odom_subs is not None

        def _on_odom(self, msg):
            self.received += 1

        def _on_status(self, msg, vehicle: str = ""):
            self.received += 1
            values = status_values(msg)
            ns = answered_stamp(values)
            if ns is not None:  # commands from the timer (hold, loiter, waiting) answer no step
                self.statuses[vehicle].setdefault(ns, values)
                if values.get("mode") == "DONE" and ns < self.done_ns.get(vehicle, ns + 1):
                    self.done_ns[vehicle] = ns

        def done_step(self, dt_s: float) -> int | None:
            """The step by which every vehicle had sent its first DONE status, or None."""
            if len(self.done_ns) < len(self.vehicles):
                return None
            return int(round(max(self.done_ns.values()) / (dt_s * 1e9)))

        def drain(self, executor, wait_s: float, max_calls: int = 1000) -> None:
            """Take every message waiting (one spin_once takes one): a recorder that falls behind
            the graph must not lose the statuses still queued when the run ends."""
            executor.spin_once(timeout_sec=wait_s)
            for _ in range(max_calls):
                before = self.received
                executor.spin_once(timeout_sec=0.0)
                if self.received == before:
                    break

        def _on_mode(self, msg, vehicle: str = ""):
            self.modes[vehicle] = msg.data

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
              timeout_s: float, rclpy_mod, respawn: bool = False, stall_s: float = 30.0,
              record: Path | None = None) -> dict:
    """One scenario through the graph; returns its metrics (and writes its files); ``record``:
    also a bag of every topic (``bag.BagRecorder``), checked against the truth afterwards. A
    multi-UAV scenario runs one sim and a detector and a controller per equipped vehicle."""
    wall0 = time.perf_counter()
    d = out / scenario.name
    (d / "logs").mkdir(parents=True, exist_ok=True)
    profile_path = d / "profile.yaml"
    profile_path.write_text(yaml.safe_dump(profile_to_mapping(scenario.profile), sort_keys=False))
    vehicles = None
    if scenario.multi:
        vehicles = {}
        for v in scenario.vehicles:
            if v.equipped:
                vehicles[v.name] = (d / f"profile_{v.name}.yaml").resolve()
                vehicles[v.name].write_text(yaml.safe_dump(profile_to_mapping(v.profile), sort_keys=False))
    truth_path = (d / "truth.csv").resolve()
    names = [v.name for v in scenario.vehicles]
    truth_paths = {n: truth_path_of(truth_path, n) for n in names}
    for p in truth_paths.values():
        p.unlink(missing_ok=True)
    recorder = make_recorder(namespace, tuple(vehicles) if vehicles is not None else ("",),
                             tuple(n for n in names if vehicles is not None and n not in vehicles))
    graph = Graph(scenario_ref, profile_path.resolve(), clock, namespace, d / "logs", truth=truth_path,
                  wait_for=("bringup_recorder",), managed=True, vehicles=vehicles)
    dt = scenario.profile.vehicle.dt_s
    n_max = int(round(scenario.duration_s / dt))
    tails = {n: TruthTail(p) for n, p in truth_paths.items()}
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor()
    executor.add_node(recorder)
    bag = None
    if record is not None:  # the sim cannot start before the bag's readers are matched (recorder.gate)
        from .bag import BagRecorder
        bag = BagRecorder(recorder, record, run_info(scenario, scenario_ref, clock, namespace, profile_path, graph),
                          on_message=recorder.heard)
        recorder.gate = bag.ready

    def steps() -> int:  # steps every vehicle's truth has
        return min(len(t.rows) for t in tails.values())

    try:
        bring_up(graph, recorder, executor, namespace, respawn)
        deadline = time.monotonic() + timeout_s
        progress_at = time.monotonic()
        while True:
            recorder.drain(executor, 0.02)
            recorder.arm()
            restarts = sum(t.restarts for t in tails.values())
            if any([t.poll() for t in tails.values()]):
                progress_at = time.monotonic()
            if sum(t.restarts for t in tails.values()) != restarts:  # a respawned sim: the run starts over
                for st in recorder.statuses.values():
                    st.clear()
            died = graph.dead()
            if died and respawn:
                print(f"warning: {died}; respawning it ({graph.respawns.get(died.name, 0) + 1})", file=sys.stderr)
                graph.respawn(died.name)
            elif died:
                raise died
            n = steps()
            if n and (any(t.rows[n - 1].collided for t in tails.values()) or n >= n_max):
                break
            k_done = recorder.done_step(dt)
            if k_done is not None and n > k_done:
                break
            if n and time.monotonic() - progress_at > stall_s:
                raise Stalled(f"{scenario.name}: no step for {stall_s:.0f} s after step {n - 1} "
                              f"(see {d / 'logs'})")
            if time.monotonic() > deadline:
                raise TimeoutError(f"{scenario.name}: no end within {timeout_s:.0f} s of wall time")
        # let the last statuses in: until the status of the last step has come (or 5 s)
        # (or until nothing more arrives for 0.2 s, at most 5 s)
        last_ns = int(round((steps() - 1) * dt * 1e9)) if steps() else 0
        start = now = time.monotonic()
        heard_at, count = now, recorder.received
        while now < start + 5.0 and now < heard_at + 0.2 and not (
                all(last_ns in st for st in recorder.statuses.values()) and now > start + 0.2):
            recorder.drain(executor, 0.02)
            now = time.monotonic()
            if recorder.received != count:
                heard_at, count = now, recorder.received
    finally:
        bring_down(graph, recorder, executor, namespace)
        codes = graph.stop()
        if bag is not None:  # what the graph sent before it stopped is still queued: take it all
            quiet_at = time.monotonic()
            count = recorder.received
            while time.monotonic() - quiet_at < 0.3:
                recorder.drain(executor, 0.02)
                if recorder.received != count:
                    quiet_at, count = time.monotonic(), recorder.received
            bag.close()
        executor.remove_node(recorder)
        executor.shutdown(timeout_sec=1.0)
        recorder.destroy_node()
    truths = {n: read_truth(p) for n, p in truth_paths.items()}  # every step the sim took, checked contiguous
    k_done = recorder.done_step(dt)
    cut = min(len(t) for t in truths.values())
    cut = cut if k_done is None else min(cut, k_done + 1)
    wall = time.perf_counter() - wall0
    if scenario.multi:
        from ..evaluation.fleet import fleet_metrics
        rows = {n: rows_from_truth(truths[n][:cut], recorder.statuses.get(n, {}), dt) for n in names}
        metrics, trace = fleet_metrics(scenario, rows, "ros_graph", wall)
        for n, t in truths.items():
            m = metrics["vehicles"][n]
            m["steps_without_fresh_command"] = sum(r.cmd_age_steps > 0 or r.cmd_source != "controller" for r in t[:cut])
            m["steps_without_status"] = sum(r.mode == "NO_STATUS" for r in rows[n]) if n in recorder.statuses else None
    else:
        truth = truths[""][:cut]
        rows = rows_from_truth(truth, recorder.status, dt)
        metrics, trace = build_metrics(scenario, rows, "ros_graph", wall,
                                       truth=(np.array([r.min_separation_m for r in truth]),
                                              np.array([r.collided for r in truth])))
        metrics["steps_without_status"] = sum(r.mode == "NO_STATUS" for r in rows)
        metrics["steps_without_fresh_command"] = sum(r.cmd_age_steps > 0 or r.cmd_source != "controller"
                                                     for r in truth)
    metrics["clock"] = clock
    metrics["node_exit_codes"] = codes
    metrics["respawns"] = graph.respawns
    write_outputs(scenario, metrics, trace, d, plot=True)
    if bag is not None:
        from .bag import check_against_truth, read_bag
        check = check_against_truth(read_bag(bag.path), read_truth(truth_path), dt, bag.odom_topic, run_steps=cut)
        metrics["bag"] = {"path": str(bag.mcap), "messages": dict(bag.counts), **check,
                          "warnings": bag.warnings}
        (d / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        if not check["ok"]:
            raise RecordingIncomplete(f"{scenario.name}: bag {bag.mcap} does not match the truth: {check}")
        print(f"{scenario.name}: bag {bag.mcap}: odometry of all {check['truth_steps']} truth steps "
              f"({check['odom_messages']} messages, {check['resent']} re-sent), {check['tf_messages']} /tf")
    return metrics


def run_info(scenario: Scenario, scenario_ref: str, clock: str, namespace: str, profile_path: Path,
             graph: Graph) -> dict:
    """What a bag records about its run (``replay`` starts the nodes from it)."""
    from .bag import params_files
    return {"scenario": scenario.name, "scenario_ref": scenario_ref, "clock": clock, "namespace": namespace,
            "dt_s": scenario.profile.vehicle.dt_s, "profile_name": scenario.profile.name,
            "profile_yaml": profile_path.read_text(),
            "params": {name: p.read_text() for name, p in params_files(graph).items()}, "stamps": "sim time"}


def record_paths(record: str | None, names: list[str]) -> dict[str, Path | None]:
    """``--record``: the bag of each scenario (earlier bags there removed), or None each."""
    if not record:
        return {n: None for n in names}
    from .bag import bag_path, prepare_path
    bags = {n: bag_path(record, n, len(names) > 1) for n in names}
    if len(set(bags.values())) < len(bags):
        raise BagError(f"--record {record}: one bag path for several scenarios (use {{scenario}})")
    for p in bags.values():
        prepare_path(p)
    return bags


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.bringup", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", required=True, help="scenario name (config/scenarios or config/multi), a YAML "
                        "path, 'all' (the single-UAV scenarios) or 'multi' (the multi-UAV ones)")
    parser.add_argument("--clock", choices=["lockstep", "realtime"], default="lockstep")
    parser.add_argument("--out", default="results")
    parser.add_argument("--namespace", default="", help="ROS namespace of the graph (default: none)")
    parser.add_argument("--network", action="store_true", help="allow DDS discovery beyond this host")
    parser.add_argument("--timeout-s", type=float, default=600.0, help="wall-time limit per scenario")
    parser.add_argument("--respawn", action="store_true",
                        help="restart a node that dies instead of stopping the run (a respawned controller "
                             "restarts the mission from its first waypoint; a respawned sim restarts the scenario)")
    parser.add_argument("--record", metavar="BAG",
                        help="also record every topic (and /tf from odometry) into a rosbag2 MCAP bag: the "
                             "directory BAG with metadata.yaml and BAG/<name>.mcap (a .mcap suffix on BAG is "
                             "dropped for the directory: --record out/s1.mcap writes out/s1/s1.mcap). With several "
                             "scenarios: one bag per scenario, BAG/<scenario>, or BAG as a template with "
                             "{scenario}. An earlier bag there is replaced. The run fails (exit 1) if the bag "
                             "lacks the odometry of a step the sim took")
    parser.add_argument("--foxglove", nargs="?", type=int, const=8765, default=None, metavar="PORT",
                        help="serve a live Foxglove view on ws://127.0.0.1:PORT (default 8765) during the run "
                             "(uav_fuzzy_sim.liveview, its own process; log in OUT/liveview.log)")
    args = parser.parse_args(argv)
    try:
        refs = expand(args.scenario)
        scenarios = [(load_scenario(r), r) for r in refs]
        multi = [sc.name for sc, _ in scenarios if sc.multi]
        if multi and (args.record or args.foxglove is not None):
            raise ConfigError(f"{', '.join(multi)}: --record and --foxglove are for single-UAV scenarios (not yet "
                              f"for multi-UAV ones)")
        check_shared_parameters({n: params_file(n) for n in ("conflict_detector", "fuzzy_controller")})
        domain_warning = domain.warning(domain.check_environment())
    except (ConfigError, domain.DomainIdError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        bags = record_paths(args.record, [sc.name for sc, _ in scenarios])
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if domain_warning:
        print(f"warning: {domain_warning}", file=sys.stderr)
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
    if args.foxglove is not None:  # live Foxglove view (docs/ros-interface.md "Live view (Foxglove)")
        from . import liveview
        out.mkdir(parents=True, exist_ok=True)
        view = liveview.spawn(args.foxglove, args.namespace, out / "liveview.log")
    try:
        for sc, ref in scenarios:
            m = run_graph(sc, ref, args.clock, out, args.namespace, args.timeout_s, rclpy, args.respawn,
                          record=bags[sc.name])
            all_metrics.append(m)
            print(f"{sc.name}: goal={m['goal_reached']} min_sep={m['min_separation_m']:.2f} m "
                  f"collided={m['collided']} steps={m['steps']} wall={m['wall_time_s']:.1f} s -> {out / sc.name}")
    except (NodeDied, ConfigureFailed) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except (TimeoutError, Stalled, RecordingIncomplete) as exc:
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
