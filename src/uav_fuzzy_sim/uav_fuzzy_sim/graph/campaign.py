"""``python -m uav_fuzzy_sim.campaign``: the real-time fault campaign (``make faults``).

The graph (three node processes, **real time**, 20 Hz) flies the head-on encounter of
``config/faults/head_on.yaml`` while one fault is injected at the worst moment, just before
the resolution starts (``--at-s``, sim time): a node killed (SIGKILL; detector and controller
are started again, as ``bringup --respawn`` does) or stopped for 2 s (SIGSTOP/SIGCONT), every
conflicts message made unreadable, a second intruder publisher reusing the sim's id, malformed
clouds at 1 kHz, a second odometry source, a best-effort scan publisher, odometry at 10 and
5 Hz. For each run it measures, from the sim's truth file and a probe on the topics:

* the longest gap between two ``cmd_vel`` messages from the answer to the first step to the
  end, at the probe (the middleware's reception times) and at the vehicle (the truth: the most
  steps the sim flew on one command);
* the FAILSAFE entry latency after the fault (where an input goes stale);
* the true minimum separation and whether the UAV collided (the sim's truth, every step);
* truth steps with no controller status, non-finite or out-of-limit commands, exit codes.

Writes ``OUT/faults.json`` and ``OUT/faults.md``; exit code 0 when every run completed
(whatever it measured: the table is the result), 1 when a run could not be carried out.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import yaml

from uav_fuzzy_nav.configio import kind_dir
from uav_fuzzy_nav.profile import profile_to_mapping
from uav_fuzzy_nav.ros import domain
from uav_fuzzy_nav.ros.diagnostics import answered_stamp

from .supervisor import Graph
from ..sim.scenario import load_scenario
from .truth import read_truth

FAULTS = ("none", "kill:conflict_detector", "kill:fuzzy_controller", "kill:uav_sim", "stop:conflict_detector",
          "stop:fuzzy_controller", "stop:uav_sim", "conflicts_rejected", "intruder_id_reuse", "malformed_1khz",
          "second_odometry", "frozen_odometry", "scan_best_effort", "odom_10hz", "odom_5hz")
#: the short set run inside `make test` (test/test_realtime_faults.py)
SHORT = ("stop:conflict_detector", "conflicts_rejected", "intruder_id_reuse", "second_odometry", "scan_best_effort",
         "odom_10hz")
STOP_S = 2.0
#: the deadline of the input each fault makes stale (periods): conflicts 2 (+ the half-period
#: wait), odometry 2.5 (fuzzy_controller.yaml)
STALE_DEADLINE_PERIODS = {"kill:conflict_detector": 2.5, "stop:conflict_detector": 2.5, "conflicts_rejected": 2.5,
                          "kill:uav_sim": 2.5, "stop:uav_sim": 2.5, "frozen_odometry": 2.5}


@dataclass
class FaultResult:
    fault: str
    completed: bool
    sim_time_s: float
    steps: int
    steps_without_status: int
    min_separation_m: float
    collided: bool
    loss_of_separation: bool
    commands: int
    longest_cmd_gap_s: float
    longest_cmd_gap_periods: float
    longest_cmd_gap_after_injection_s: float | None  # where it began (negative: before the fault)
    longest_cmd_age_periods: int        # the vehicle's view (truth): most steps flown on one command
    bad_commands: int
    failsafe_entry_s: float | None      # wall time from the injection to the first FAILSAFE command
    failsafe_after_stale_periods: float | None  # the same, less the stale input's deadline, in periods
    failsafe_commands: int
    respawns: int
    exit_codes: dict[str, int]
    diagnostics_errors: dict[str, int] = field(default_factory=dict)  # node -> ERROR on /diagnostics after the fault
    rejected: dict[str, str] = field(default_factory=dict)
    note: str = ""
    #: the controller's reason and stale inputs at the first FAILSAFE after the injection (why it fell back)
    failsafe_reason: str = ""
    #: steps the vehicle flew its own failsafe (loiter: no command for cmd_timeout_s), from the truth
    vehicle_failsafe_steps: int = 0
    standby: bool = False


def _scenario_path() -> Path:
    return kind_dir("faults") / "head_on.yaml"


class Probe:
    """The campaign's own node: records commands and statuses, and injects the topic faults."""

    def __init__(self, rclpy_mod, fault: str):
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import PointCloud2

        from uav_fuzzy_nav.ros import convert, qos
        self.convert, self.rclpy = convert, rclpy_mod
        self.node = rclpy_mod.create_node("fault_probe")
        self.fault = fault
        self.cmd: list[tuple[float, float, float]] = []
        self.status: list[tuple[float, dict[str, str]]] = []
        self.clock_ns = -1
        n = self.node
        # times are the middleware's reception times (system clock, s), taken in the DDS thread:
        # a busy probe cannot make a gap appear, nor hide one
        self._subs = [
            n.create_subscription(Twist, "cmd_vel", lambda m, info: self.cmd.append(
                (info["received_timestamp"] / 1e9, m.linear.x, m.angular.z)), qos.RECORD),
            n.create_subscription(DiagnosticStatus, "nav_status", lambda m, info: self.status.append(
                (info["received_timestamp"] / 1e9, {kv.key: kv.value for kv in m.values})), qos.RECORD)]
        n.create_subscription(Clock, "/clock", self._on_clock, qos.CLOCK)
        self.diagnostics: list[tuple[float, str, int, str]] = []  # (time, node, level, message)
        n.create_subscription(DiagnosticArray, "/diagnostics", lambda m, info: self.diagnostics.extend(
            (info["received_timestamp"] / 1e9, st.name, int.from_bytes(st.level, "little") if isinstance(st.level, bytes)
             else int(st.level), st.message) for st in m.status), qos.DIAGNOSTICS)
        self._odom_type, self._qos_in = Odometry, qos.SENSOR_IN
        self._armed = False
        self.active = False
        self.pub_intruders = n.create_publisher(PointCloud2, "intruders", qos.STREAM)
        self.pub_conflicts = n.create_publisher(PointCloud2, "conflicts", qos.STREAM)
        self.pub_odom = n.create_publisher(Odometry, "odom", qos.STREAM)
        self.pub_relay = None
        if fault == "conflicts_rejected":  # the controller listens to our relay of the detector's conflicts
            self.pub_relay = n.create_publisher(PointCloud2, "conflicts_relay", qos.STREAM)
            n.create_subscription(PointCloud2, "conflicts", self._relay, qos.STREAM)
        self.sent_spam = 0
        self.spam_t0 = 0.0
        self.last_odom = None
        self.next_replay = 0.0

    def _on_clock(self, msg) -> None:
        ns = self.convert.stamp_to_ns(msg.clock)
        if ns == self.clock_ns:
            return
        self.clock_ns = ns
        if self.active and self.fault == "intruder_id_reuse":  # id 0, 25 m east, with the sim's own stamps
            self.pub_intruders.publish(self.convert.intruder_cloud(msg.clock, np.array([[25.0, 10.0]]),
                                                                   np.array([[0.0, 0.0]]), np.array([0.5]),
                                                                   np.zeros(1)))
        if self.active and self.fault == "second_odometry":  # a ghost 20 m away, with the sim's stamps
            self.pub_odom.publish(self.convert.odometry(msg.clock, 20.0, 5.0, 0.0, 1.0, 0.0))

    def _on_odom(self, msg) -> None:
        if not self.active:
            self.last_odom = msg

    def _replay_frozen(self) -> None:
        """The sim stopped, its last odometry sent again at 25 Hz (a frozen driver)."""
        if self.last_odom is not None and time.monotonic() >= self.next_replay:
            self.pub_odom.publish(self.last_odom)
            self.next_replay = time.monotonic() + 0.04

    def _relay(self, msg) -> None:
        if self.active:
            next(f for f in msg.fields if f.name == "vx").datatype = 2  # uint8 over float64: rejected whole
        self.pub_relay.publish(msg)

    def arm(self) -> None:
        """Subscribe to odom (the sim waits for that) once our recording links are matched, so
        that no command or status of the run is missed."""
        if not self._armed and all(s.get_publisher_count() >= 1 for s in self._subs):
            self.node.create_subscription(self._odom_type, "odom", self._on_odom, self._qos_in)
            self._armed = True

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.arm()
            self.rclpy.spin_once(self.node, timeout_sec=0.001 if self.fault == "malformed_1khz" else 0.01)
            if self.active and self.fault == "malformed_1khz":
                self._spam()
            if self.active and self.fault == "frozen_odometry":
                self._replay_frozen()

    def _spam(self) -> None:
        due = int((time.monotonic() - self.spam_t0) * 1000) - self.sent_spam
        stamp = self.convert.ns_to_stamp(max(self.clock_ns, 0))
        for i in range(max(0, min(due, 50))):
            cloud = self.convert.intruder_cloud(stamp, np.array([[1.0, 1.0]]), np.zeros((1, 2)), np.array([0.5]),
                                                np.array([3.0]))
            if i % 2:
                cloud.data = bytes(cloud.data)[:20]  # truncated
            else:
                for f in cloud.fields:
                    f.datatype = 7  # float32 fields over float64 data
            (self.pub_intruders if i % 3 else self.pub_conflicts).publish(cloud)
            self.sent_spam += 1

    def destroy(self) -> None:
        self.node.destroy_node()


def run_fault(fault: str, out: Path, rclpy_mod, at_s: float = 3.8, timeout_s: float = 90.0,
              standby: bool = False, run: int | None = None) -> FaultResult:
    """One real-time run of the head-on encounter with ``fault`` injected at sim time ``at_s``
    (``standby``: with a hot standby controller beside the controller, ``Graph(standby=True)``;
    ``run``: the repetition, its own directory ``<fault>_<run>``)."""
    scenario = load_scenario(str(_scenario_path()))
    prof = scenario.profile
    lim = prof.vehicle
    d = out / (fault.replace(":", "_") + ("" if run is None else f"_{run}"))
    (d / "logs").mkdir(parents=True, exist_ok=True)
    profile_path = d / "profile.yaml"
    profile_path.write_text(yaml.safe_dump(profile_to_mapping(prof), sort_keys=False))
    truth_path = (d / "truth.csv").resolve()
    truth_path.unlink(missing_ok=True)
    extra: dict[str, list[str]] = {}
    if fault == "conflicts_rejected":
        extra["fuzzy_controller"] = ["-r", "conflicts:=conflicts_relay"]
    if fault == "scan_best_effort":
        extra["uav_sim"] = ["-p", "fault_scan_best_effort:=true"]
    if fault in ("odom_10hz", "odom_5hz"):
        extra["uav_sim"] = ["-p", f"fault_odom_every_steps:={2 if fault == 'odom_10hz' else 4}"]
    probe = Probe(rclpy_mod, fault)
    graph = Graph(str(_scenario_path()), profile_path.resolve(), "realtime", "", d / "logs", extra=extra,
                  truth=truth_path, wait_for=("fault_probe",), standby=standby)
    injected_at = None
    stopped: str | None = None
    killed_sim = False
    note = ""
    n_max = int(round(scenario.duration_s / lim.dt_s))
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            probe.spin(0.01)
            if injected_at is None and probe.clock_ns >= at_s * 1e9:
                injected_at = time.time()  # the clock of the reception times
                kind, _, node = fault.partition(":")
                if kind == "kill":
                    os.kill(graph.procs[node].pid, signal.SIGKILL)
                    killed_sim = node == "uav_sim"
                elif kind == "stop" or fault == "frozen_odometry":
                    node = node or "uav_sim"
                    os.killpg(graph.procs[node].pid, signal.SIGSTOP)
                    stopped = node
                probe.active = True
                probe.spam_t0 = time.monotonic()
            if stopped and time.time() - injected_at >= STOP_S:
                os.killpg(graph.procs[stopped].pid, signal.SIGCONT)
                stopped = None
                if fault == "frozen_odometry":
                    probe.active = False
            died = graph.dead()
            if died and died.name != "uav_sim":
                graph.respawn(died.name)
            if killed_sim and time.time() - injected_at > 3.0:
                note = "the sim is the world: the run ends with it"
                break
            if died and died.name == "uav_sim" and not killed_sim:
                note = f"the sim exited with code {died.code}"
                break
            if graph.procs["uav_sim"].poll() is None and truth_path.exists():
                done = any(s.get("mode") == "DONE" for _, s in probe.status[-5:])
                if done or _finished(truth_path, n_max):
                    probe.spin(0.3)
                    break
        else:
            note = f"no end within {timeout_s:.0f} s"
        ended_at = time.time()
    finally:
        if stopped:
            os.killpg(graph.procs[stopped].pid, signal.SIGCONT)
        codes = graph.stop()
        probe.destroy()
    res = _measure(fault, truth_path, probe, injected_at, codes, graph.respawns, lim, note, d, ended_at)
    res.standby = standby
    (d / "result.json").write_text(json.dumps(asdict(res), indent=2) + "\n")
    return res


def _finished(truth_path: Path, n_max: int) -> bool:
    with open(truth_path, "rb") as f:
        f.seek(0, 2)
        size = f.tell()
        f.seek(max(0, size - 400))
        tail = f.read().decode("utf-8", "replace").splitlines()
    if len(tail) < 2:
        return False
    last = tail[-1].split(",")
    try:
        return last[12] == "1" or int(last[0]) >= n_max - 1
    except (IndexError, ValueError):
        return False


def _measure(fault, truth_path, probe, injected_at, codes, respawns, lim, note, d, ended_at) -> FaultResult:
    truth = read_truth(truth_path) if truth_path.exists() else []
    answered = {ns for _, s in probe.status if (ns := answered_stamp(s)) is not None}
    dt_ns = lim.dt_s * 1e9
    every = {"odom_10hz": 2, "odom_5hz": 4}.get(fault, 1)  # steps with no odometry have nothing to answer
    asked = [r for r in truth if r.k % every == 0]
    no_status = sum(int(round(r.k * dt_ns)) not in answered for r in asked)
    cmd = np.array(probe.cmd).reshape(-1, 3)
    t_end = ended_at  # a silence at the end of the run counts too
    # the run starts with the controller's answer to the first step (before it, WAITING)
    t_first = min((t for t, s in probe.status if answered_stamp(s) is not None), default=t_end)
    times = cmd[cmd[:, 0] >= t_first, 0]
    gaps = np.diff(times) if len(times) > 1 else np.zeros(1)
    tail_gap = t_end - times[-1] if len(times) else 0.0
    longest = float(max(gaps.max(initial=0.0), tail_gap))
    at = float(times[int(np.argmax(gaps))]) if len(times) > 1 and gaps.max() >= tail_gap else (
        float(times[-1]) if len(times) else 0.0)
    bad = int((~np.isfinite(cmd[:, 1:]).all(axis=1) | (cmd[:, 1] < lim.v_min_m_s - 1e-9) | (cmd[:, 1] > lim.v_max_m_s + 1e-9)
               | (np.abs(cmd[:, 2]) > lim.omega_max_rad_s + 1e-9)).sum()) if len(cmd) else 0
    fs_status = [(t, s) for t, s in probe.status if s.get("mode") == "FAILSAFE" and injected_at is not None
                 and t >= injected_at]
    fs = [t for t, _ in fs_status]
    last = probe.status[-1][1] if probe.status else {}
    sep = [r.min_separation_m for r in truth]
    res = FaultResult(
        fault=fault, completed=bool(truth) and not note.startswith("no end"), sim_time_s=round(len(truth) * lim.dt_s, 3),
        steps=len(truth), steps_without_status=no_status,
        min_separation_m=round(min(sep), 4) if sep else math.inf, collided=any(r.collided for r in truth),
        loss_of_separation=bool(sep) and min(sep) < 1.7, commands=len(cmd),
        longest_cmd_gap_s=round(longest, 4), longest_cmd_gap_periods=round(longest / lim.dt_s, 2),
        longest_cmd_gap_after_injection_s=round(at - injected_at, 3) if injected_at else None,
        longest_cmd_age_periods=max((r.cmd_age_steps for r in truth if r.cmd_source != "initial"), default=0),
        bad_commands=bad,
        failsafe_entry_s=round(fs[0] - injected_at, 4) if fs else None,
        failsafe_after_stale_periods=(round((fs[0] - injected_at) / lim.dt_s - STALE_DEADLINE_PERIODS[fault], 2)
                                      if fs and fault in STALE_DEADLINE_PERIODS else None),
        failsafe_commands=sum(1 for _, s in probe.status if s.get("mode") == "FAILSAFE"),
        respawns=sum(respawns.values()), exit_codes=codes,
        diagnostics_errors={n: sum(1 for t, name, lv, _ in probe.diagnostics
                                   if name == n and lv == 2 and injected_at is not None and t >= injected_at)
                            for n in {name for _, name, _, _ in probe.diagnostics}},
        rejected={k: v for k, v in last.items() if k.startswith(("rejected_", "rows_dropped", "odom_", "commands_",
                                                                  "skipped"))}, note=note,
        failsafe_reason=(f"{fs_status[0][1].get('reason', '')} (stale: {fs_status[0][1].get('stale', '')})"
                         if fs_status else ""),
        vehicle_failsafe_steps=sum(r.cmd_source == "vehicle_failsafe" for r in truth))
    res.rejected["missing_status_steps"] = ",".join(str(r.k) for r in asked if int(round(r.k * dt_ns)) not in answered)
    return res


def table(results: list[FaultResult]) -> str:
    lines = ["| fault | longest cmd gap at the probe s (periods) / at the vehicle (periods) | "
             "FAILSAFE after injection s (periods after stale) | "
             "true min sep (m) | LOS | collided | steps / odometry steps without a received status | bad cmds | "
             "respawns | vehicle failsafe steps | "
             "exit codes | note |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        fs = "-" if r.failsafe_entry_s is None else f"{r.failsafe_entry_s:.3f}"
        if r.failsafe_after_stale_periods is not None:
            fs += f" ({r.failsafe_after_stale_periods:.1f})"
        codes = ", ".join(f"{k.split('_')[-1]} {v}" for k, v in r.exit_codes.items())
        lines.append(f"| {r.fault}{' (standby)' if r.standby else ''} | {r.longest_cmd_gap_s:.3f} s ({r.longest_cmd_gap_periods:.1f}) / "
                     f"{r.longest_cmd_age_periods} | {fs} | "
                     f"{r.min_separation_m:.2f} | {'yes' if r.loss_of_separation else 'no'} | "
                     f"{'**yes**' if r.collided else 'no'} | {r.steps} / {r.steps_without_status} | {r.bad_commands} | "
                     f"{r.respawns} | {r.vehicle_failsafe_steps} | {codes} | {r.note} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.campaign", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/faults")
    parser.add_argument("--faults", nargs="+", default=list(FAULTS), help=f"any of: {' '.join(FAULTS)}; or 'short'")
    parser.add_argument("--at-s", type=float, default=3.8, help="sim time of the injection (s)")
    parser.add_argument("--load", choices=("none", "background", "hog"), default="none",
                        help="keep both cores busy during the runs: two spinning processes at nice 10 "
                             "(background) or at the nodes' own priority (hog)")
    parser.add_argument("--standby", action="store_true",
                        help="a hot standby controller beside the controller (bringup --standby)")
    parser.add_argument("--repeat", type=int, default=1, metavar="N", help="run each fault N times")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        print(f"error: --repeat must be >= 1, got {args.repeat}", file=sys.stderr)
        return 2
    faults = list(SHORT) if args.faults == ["short"] else args.faults
    unknown = [f for f in faults if f not in FAULTS]
    if unknown:
        print(f"error: unknown fault {unknown[0]!r} (known: {', '.join(FAULTS)})", file=sys.stderr)
        return 2
    try:
        domain.check_environment()
    except domain.DomainIdError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    rclpy.init(args=[], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    out = Path(args.out)
    results = []
    spinners = [] if args.load == "none" else [
        subprocess.Popen(["nice", "-n", "10" if args.load == "background" else "0", sys.executable, "-c",
                          "while True: pass"]) for _ in range(2)]
    try:
        for fault, run in [(f, i if args.repeat > 1 else None) for f in faults for i in range(args.repeat)]:
            r = run_fault(fault, out, rclpy, args.at_s, standby=args.standby, run=run)
            results.append(r)
            print(f"{fault}: gap {r.longest_cmd_gap_periods:.1f} periods, failsafe after {r.failsafe_entry_s} s, "
                  f"min sep {r.min_separation_m:.2f} m, collided {r.collided}, steps {r.steps} "
                  f"({r.steps_without_status} without status), {r.note}", flush=True)
    finally:
        for p in spinners:
            p.kill()
            p.wait()
        rclpy.try_shutdown()
    out.mkdir(parents=True, exist_ok=True)
    (out / "faults.json").write_text(json.dumps([asdict(r) for r in results], indent=2) + "\n")
    (out / "faults.md").write_text("# Real-time fault campaign (head-on encounter, fault at "
                                   f"t = {args.at_s} s, load: {args.load})\n\n" + table(results))
    print(table(results))
    return 0 if all(r.completed for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
