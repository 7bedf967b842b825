"""The graph's processes and their lifecycle: what bringup, replay and the fault campaign share.

``Graph`` starts the sim, the detector and the controller (one detector and controller per
equipped vehicle in a multi-UAV scenario) with their params files, profile, namespace and
remappings, as separate processes or composed (``LAYOUTS``: several nodes in one
``uav_fuzzy_nav.container`` process), and stops them by process group (SIGINT, SIGTERM,
SIGKILL). ``bring_up`` / ``bring_down`` drive their ``lifecycle_msgs`` services as a supervisor
does, node by node, whatever the layout.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from uav_fuzzy_nav.configio import ConfigError, load_yaml, params_file
from uav_fuzzy_nav.mavlink_link import free_udp_port  # noqa: F401  (re-exported: tests use it from here)

from .lifecycle_calls import NodeDied, lifecycle_call, lifecycle_calls  # noqa: F401  (re-exported)

NODES = (("uav_sim", "uav_fuzzy_sim.sim_node"),
         ("conflict_detector", "uav_fuzzy_nav.detector_node"),
         ("fuzzy_controller", "uav_fuzzy_nav.controller_node"))
#: ``Graph(bridge=...)``: the autopilot bridge and the traffic node beside the stack, the sim as that autopilot
BRIDGES = {"ardupilot": ("ardupilot_bridge", "uav_fuzzy_nav.ardupilot_node"),
           "mavlink": ("mavlink_bridge", "uav_fuzzy_nav.mavlink_node")}
TRAFFIC_NODE = ("traffic", "uav_fuzzy_nav.traffic_node")
#: ``Graph(standby=True)``: a hot standby controller beside each controller, always in its own
#: process (what it stands by for is the primary's process dying): the controller node with
#: ``standby:=true``, its status and mode on their own topics, the primary's status as its
#: ``primary_status`` (``controller_node``)
STANDBY = "fuzzy_controller_standby"
STANDBY_ARGS = ["-r", f"__node:={STANDBY}", "-p", "standby:=true", "-r", "primary_status:=nav_status",
                "-r", "nav_status:=nav_status_standby", "-r", "nav_mode:=nav_mode_standby"]
#: how the nodes share processes: ``process`` one each (isolation, both cores); ``vehicle`` the
#: sim alone and each vehicle's detector and controller in one; ``single`` the sim and every
#: stack in one. The bridges and the traffic node keep their own processes (their links and
#: threads stay apart from the control loop's executor).
LAYOUTS = ("process", "vehicle", "single")
CONTAINER = "uav_fuzzy_nav.container"
#: the logger of an rcutils console line: ``[LEVEL] [stamp] [logger]: message``
_LOG_LINE = re.compile(r"^\[\w+\] \[[0-9.]+\] \[([^\]]+)\]")
#: wall time between "the bridge is connected" and the first step: the detector and the controller
#: read the bridge's odometry, which the sim cannot see them subscribe to
BRIDGE_START_DELAY_S = 2.0


def bridge_arguments(bridge: str, intruder_radius_m: float) -> dict[str, list[str]]:
    """The extra arguments of each process when the sim is the autopilot behind ``bridge``, as on
    a real vehicle: the sim speaks ArduPilot's DDS topics (and a stand-alone ADS-B receiver over
    MAVLink) or a PX4-like MAVLink vehicle (ADS-B on the same link); the bridge turns that into
    odometry and takes our commands; the traffic node turns the ADS-B reports, about the bridge's
    ``origin``, into ``traffic/intruders``, which the detector and the controller read instead of
    the sim's own cloud. The scan stays the sim's ROS topic (a lidar beside the autopilot). ADS-B
    carries no size: every traffic intruder gets ``intruder_radius_m``."""
    sim_time = ["-p", "use_sim_time:=true"]  # the sim publishes /clock in real time too: one time base
    traffic_in = ["-p", "intruder_topics:=[traffic/intruders]"]
    traffic = sim_time + ["-p", "origin_source:=topic", "-r", "fix:=origin", "-p",
                          f"intruder_radius_m:={float(intruder_radius_m)}"]
    sim = ["-p", f"vehicle_interface:={bridge}", "-p", f"start_delay_s:={BRIDGE_START_DELAY_S}"]
    port = free_udp_port()
    if bridge == "ardupilot":
        sim += ["-p", "wait_for_nodes:=[ardupilot_bridge]", "-p", f"adsb_url:=udpout:127.0.0.1:{port}"]
        traffic += ["-p", f"mavlink_url:=udpin:127.0.0.1:{port}"]
        node = sim_time
    elif bridge == "mavlink":
        sim += ["-p", "wait_for_nodes:=[conflict_detector]", "-p", f"mavlink_url:=udpout:127.0.0.1:{port}"]
        # a setpoint per control period (20 Hz; the bridge's default 10 Hz would fly every other step on the
        # previous step's command), stamped with the vehicle's boot time, the sim's step time (arrival
        # stamps in 50 ms sim time would give two steps one stamp)
        node = sim_time + ["-p", f"url:=udpin:127.0.0.1:{port}", "-p", "setpoint_rate_hz:=20.0",
                           "-p", "stamp_source:=time_boot_ms"]
    else:
        raise ValueError(f"bridge {bridge!r}: one of {', '.join(BRIDGES)}")
    return {"uav_sim": sim, "conflict_detector": traffic_in, "fuzzy_controller": traffic_in,
            BRIDGES[bridge][0]: node, TRAFFIC_NODE[0]: traffic}


def standby_params(log_dir: Path) -> Path:
    """The controller's params file for the standby (its node name, ``STANDBY``, is not the one
    the file is keyed by): the same file, re-keyed, written once into ``log_dir``."""
    source = params_file("fuzzy_controller")
    data = load_yaml(source)

    def rekey(key: str) -> str:  # only the node name, the last part of the key
        head, sep, last = str(key).rstrip("/").rpartition("/")
        return f"{head}{sep}{STANDBY}" if last == "fuzzy_controller" else key
    out = log_dir / f"{STANDBY}.yaml"
    log_dir.mkdir(parents=True, exist_ok=True)
    out.write_text(f"# {source}, keyed for {STANDBY}\n" + yaml.safe_dump({rekey(k): v for k, v in data.items()},
                                                                         sort_keys=False))
    return out


def die_with_parent() -> None:
    """``preexec_fn`` of a child in its own session: Linux sends it SIGTERM when the process that
    started it dies (PR_SET_PDEATHSIG), so that a supervisor killed outright (SIGKILL, a test's
    timeout) leaves no node or view behind. Elsewhere a no-op."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


class Graph:
    """The node processes of one run (``nodes``: node -> the process that runs it)."""

    def __init__(self, scenario: str, profile_path: Path, clock: str, namespace: str, log_dir: Path,
                 extra: dict[str, list[str]] | None = None, only: tuple[str, ...] | None = None,
                 truth: Path | None = None, wait_for: tuple[str, ...] = (), managed: bool = False,
                 vehicles: dict[str, Path] | None = None, bridge: str | None = None, intruder_radius_m: float = 5.0,
                 layout: str = "process", standby: bool = False):
        """``managed``: start the nodes unconfigured (``autostart:=false``) for a lifecycle
        supervisor (:func:`bring_up`) to configure and activate; else they autostart.
        ``vehicles`` (a multi-UAV scenario): vehicle name -> its profile file; each gets its own
        detector and controller in namespace ``<namespace>/<vehicle>`` (process names
        ``<vehicle>/conflict_detector``, ...), the sim one process for all. ``bridge`` (ardupilot
        or mavlink, one vehicle, real time): the sim is that autopilot, and the bridge and the
        traffic node run beside the stack (:func:`bridge_arguments`). ``layout`` (``LAYOUTS``):
        which nodes share a process; each keeps its name, arguments, lifecycle and log.
        ``standby``: a hot standby controller per controller (``STANDBY``), in its own process."""
        if layout not in LAYOUTS:
            raise ValueError(f"layout {layout!r}: one of {', '.join(LAYOUTS)}")
        if standby and clock != "realtime":
            raise ValueError("a hot standby is for real time (--clock realtime): in lockstep nothing stops")
        self.procs: dict[str, subprocess.Popen] = {}
        self.cmds: dict[str, list[str]] = {}
        self.node_args: dict[str, list[str]] = {}  # node -> its ROS arguments (after --ros-args)
        self.nodes: dict[str, str] = {}  # node -> the process that runs it
        self.loggers: dict[str, str] = {}  # node -> its logger's name (how its console lines begin)
        self.respawns: dict[str, int] = {}
        self.log_dir = log_dir
        self.logs = []
        ns = namespace.strip("/")
        stacks = [("", profile_path)] if vehicles is None else list(vehicles.items())
        plan = [("uav_sim", NODES[0][1], "", profile_path)] + [
            (f"{v}/{name}" if v else name, module, v, prof) for v, prof in stacks
            for name, module in NODES[1:] + ((STANDBY, NODES[2][1]),) * standby]
        bridged = {}
        if bridge is not None:
            if vehicles is not None or clock != "realtime":
                raise ValueError("a bridge flies one vehicle in real time")
            bridged = bridge_arguments(bridge, intruder_radius_m)
            plan += [(name, module, "", None) for name, module in (BRIDGES[bridge], TRAFFIC_NODE)]
        modules: dict[str, str] = {}
        groups: dict[str, list[str]] = {}  # process -> its nodes
        for proc_name, module, vehicle, prof in plan:
            name = proc_name.rpartition("/")[2]
            if only is not None and name not in only:
                continue
            cmd = ["--ros-args"]
            if prof is not None:  # one of our three (the bridges and the traffic node have no file: their defaults)
                file = params_file(name) if name != STANDBY else standby_params(log_dir)
                cmd += ["--params-file", str(file), "-p", f"profile:={prof}"]
                cmd += STANDBY_ARGS if name == STANDBY else []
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
                own = ("conflict_detector", "fuzzy_controller") + (STANDBY,) * standby
                stack_nodes = own if vehicles is None else tuple(f"{v}/{n}" for v, _ in stacks for n in own)
                waits = ",".join(stack_nodes + tuple(wait_for))
                cmd += ["-p", f"scenario:={scenario}", "-p", f"clock_mode:={clock}"]
                if bridge is None:  # else the bridge's (bridge_arguments)
                    cmd += ["-p", f"wait_for_nodes:=[{waits}]"]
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
            role = "fuzzy_controller" if name == STANDBY else name  # the standby takes the controller's inputs
            cmd += bridged.get(role, []) + (extra or {}).get(role, [])
            self.node_args[proc_name], modules[proc_name] = cmd, module
            self.loggers[proc_name] = ".".join(x for x in (ns, vehicle, name) if x)
            groups.setdefault(_process_of(proc_name, vehicle, prof is None or name == STANDBY, layout),
                              []).append(proc_name)
        for process, members in groups.items():
            if len(members) == 1 and process == members[0]:
                self.cmds[process] = [sys.executable, "-m", modules[process], *self.node_args[process]]
            else:
                self.cmds[process] = [sys.executable, "-m", CONTAINER] + [
                    a for m in members for a in ("--node", modules[m], *self.node_args[m])]
            self.nodes.update({m: process for m in members})
            self._start(process, "w")

    def members(self, process: str) -> tuple[str, ...]:
        """The nodes ``process`` runs."""
        return tuple(n for n, p in self.nodes.items() if p == process)

    def node_log(self, node: str) -> Path:
        """The log of ``node``: its process's, or (composed) ``<node>.log``, its own lines taken
        out of its container's log (``split_log``)."""
        process = self.nodes[node]
        if self.members(process) == (process,):
            return self.log_dir / f"{process.replace('/', '.')}.log"
        self.split_log(process)
        return self.log_dir / f"{node.replace('/', '.')}.log"

    def split_log(self, process: str) -> None:
        """Write each node of the container ``process`` its own ``<node>.log``: the lines of its
        logger (a line that names no logger, a traceback's, goes with the line before it)."""
        out = {m: [] for m in self.members(process)}
        owner = None
        try:
            lines = (self.log_dir / f"{process.replace('/', '.')}.log").read_text(errors="replace").splitlines(keepends=True)
        except OSError:
            lines = []
        for line in lines:
            m = _LOG_LINE.match(line)
            if m:
                owner = next((n for n in out if m.group(1) == self.loggers[n]
                              or m.group(1).startswith(self.loggers[n] + ".")), None)
            if owner is not None:
                out[owner].append(line)
        for n, kept in out.items():
            (self.log_dir / f"{n.replace('/', '.')}.log").write_text("".join(kept))

    def _start(self, name: str, mode: str) -> None:
        log = open(self.log_dir / f"{name.replace('/', '.')}.log", mode)  # noqa: SIM115 - closed in stop()
        self.logs.append(log)
        self.procs[name] = subprocess.Popen(self.cmds[name], stdout=log, stderr=subprocess.STDOUT,
                                            start_new_session=True, preexec_fn=die_with_parent)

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
                return NodeDied(name, code, self.members(name))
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
        for process in {p for n, p in self.nodes.items() if n != p}:  # composed: each node's own lines
            self.split_log(process)  # beside its container's log
        return {name: p.returncode for name, p in self.procs.items()}


def _process_of(node: str, vehicle: str, foreign: bool, layout: str) -> str:
    """The process that runs ``node`` in ``layout`` (``foreign``: a bridge or the traffic node, always its own)."""
    if layout == "process" or foreign:
        return node
    if node == "uav_sim":
        return "uav_sim" if layout == "vehicle" else "graph"
    if layout == "vehicle":
        return f"{vehicle}/stack" if vehicle else "stack"
    return "graph"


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


#: how long bring_up waits for the nodes of one transition (process start included). A first
#: configure on a fresh clone, at nice 10 beside the suite's real-time track at nice 0, took more
#: than 60 s in three fresh clones in a row (the sim's; 11-13 s here, beside two spinners too)
LIFECYCLE_TIMEOUT_S = 180.0


def bring_up(graph: Graph, node, executor, namespace: str, respawn: bool = False,
             timeout_s: float = LIFECYCLE_TIMEOUT_S) -> None:
    """Drive the graph's lifecycle as a supervisor does: configure every node (side by side),
    then activate the detector and the controller, then the sim (which starts stepping once
    they are active). A process that dies meanwhile ends the run (NodeDied) or, with ``respawn``,
    is started again with autostart (no supervisor steps in for its nodes mid-run)."""
    from lifecycle_msgs.msg import Transition

    prefix = f"/{namespace.strip('/')}" if namespace.strip("/") else ""
    names = list(graph.nodes)  # the sim first (Graph plans it first)
    respawned: set[str] = set()  # processes
    for transition, label, groups in ((Transition.TRANSITION_CONFIGURE, "configure", [names]),
                                      (Transition.TRANSITION_ACTIVATE, "activate", [names[1:], names[:1]])):
        for group in groups:
            calls = {n: (f"{prefix}/{n}/change_state", transition, graph.procs[graph.nodes[n]])
                     for n in group if graph.nodes[n] not in respawned}
            for name, result in lifecycle_calls(node, executor, calls, timeout_s).items():
                process = graph.nodes[name]
                if isinstance(result, NodeDied):
                    if process in respawned:
                        continue
                    died = NodeDied(process, result.code, graph.members(process))
                    if not respawn:
                        raise died
                    print(f"warning: {died}; respawning it ({graph.respawns.get(process, 0) + 1})", file=sys.stderr)
                    graph.respawn(process)
                    respawned.add(process)
                elif not result:
                    reason = _last_error(graph.node_log(name))
                    raise ConfigureFailed(f"node {name} refused to {label}" + (f": {reason}" if reason else ""))


def bring_down(graph: Graph, node, executor, namespace: str, timeout_s: float = 3.0) -> None:
    """Deactivate, then shut down every node through its lifecycle services (a process whose
    nodes are all shut down exits 0); ``Graph.stop`` after it signals whatever did not stop."""
    from lifecycle_msgs.msg import Transition

    prefix = f"/{namespace.strip('/')}" if namespace.strip("/") else ""
    finalized: set[str] = set()
    for name in list(graph.nodes):  # the sim first: no step is taken by a half-stopped graph
        process = graph.nodes[name]
        proc = graph.procs.get(process)
        if proc is None or proc.poll() is not None:
            continue
        service = f"{prefix}/{name}/change_state"
        try:
            lifecycle_call(node, executor, service, Transition.TRANSITION_DEACTIVATE, timeout_s)
            if lifecycle_call(node, executor, service, Transition.TRANSITION_INACTIVE_SHUTDOWN, timeout_s):
                finalized.add(name)
                if set(graph.members(process)) <= finalized:
                    proc.wait(timeout=timeout_s)  # every node of it finalized: the process exits by itself
        except (TimeoutError, subprocess.TimeoutExpired):
            continue
