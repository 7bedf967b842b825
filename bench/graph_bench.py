"""Rows 6, 7 and 9 of ``make bench``: the ROS graph as processes (and composed into one), against a trivial chain.

Row 6: steps per second of our three-node graph in lockstep, and of the trivial three-process
chain (bench/trivial_chain.py) measured in the same run. Row 7: the same two graphs in real
time at 20 Hz; a probe node (``Probe``) records when each odometry message and the cmd_vel carrying
its stamp (TwistStamped) arrive, so latency = t(cmd_vel) - t(odom) on one clock, and a period is
missed when no command for a stamp arrives within dt. Row 9: peak (VmHWM) and current (VmRSS)
memory of each node process, sampled early and at the end of the real-time run, and the peak
memory of a 10,000-encounter batch of the in-process core (a child process; reference: the same
process with everything imported and the controller built, before the batch).

Every run uses a private ROS_DOMAIN_ID (``domain.private_domain``) with LOCALHOST discovery and stops every process it
started (exit codes reported).
"""
from __future__ import annotations

import json
import subprocess
import sys
import struct
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import yaml

from uav_fuzzy_nav.ros import domain

BENCH = Path(__file__).resolve().parent
DOMAIN_LEASE = domain.private_domain()  # the caller's ROS_DOMAIN_ID if usable, else a leased one


def circuit_scenario(duration_s: float, path: Path) -> Path:
    """A long bench scenario: laps of a 40 m square past two circles, with crossing intruders,
    so that the run mixes cruise, static avoidance and intruder resolution."""
    laps = int(duration_s / 100) + 2
    square = [[40.0, 0.0], [40.0, 40.0], [0.0, 40.0], [0.0, 0.0]]
    # (meeting point on the first lap, time of arrival there, heading of the intruder in degrees)
    meets = [((20.0, 0.0), 13.3, 90.0), ((40.0, 15.0), 36.7, 180.0), ((25.0, 40.0), 63.0, -60.0)]
    intruders = []
    for i, ((x, y), t, deg) in enumerate(meets):
        vx, vy = 1.5 * np.cos(np.radians(deg)), 1.5 * np.sin(np.radians(deg))
        intruders.append({"name": f"intruder_{i}", "position": [float(x - vx * t), float(y - vy * t)],
                          "velocity": [float(vx), float(vy)], "radius_m": 0.5})
    doc = {"name": "bench_circuit", "description": "bench: laps of a square with obstacles and intruders",
           "profile": "agile", "duration_s": float(duration_s), "start": {"x_m": 0.0, "y_m": 0.0, "psi_deg": 0.0,
                                                                          "v_m_s": 1.5},
           "waypoints": square * laps,
           "obstacles": [{"name": "c_east", "shape": "circle", "center": [40.5, 20.0], "radius_m": 1.5},
                         {"name": "sq_north", "shape": "square", "center": [20.0, 40.5], "size_m": 2.0}],
           "intruders": intruders}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def memory_kib(pid: int) -> dict[str, int]:
    """VmHWM (peak resident) and VmRSS of a process, KiB, from /proc."""
    out = {}
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            key, _, value = line.partition(":")
            if key in ("VmHWM", "VmRSS"):
                out[key] = int(value.split()[0])
    except (FileNotFoundError, ProcessLookupError):
        pass
    return out


def stamp_ns_from_cdr(data: bytes) -> int:
    """header.stamp of a serialized message whose first field is a std_msgs/Header (Odometry,
    TwistStamped): after the 4-byte encapsulation, int32 sec and uint32 nanosec."""
    order = "<" if data[1] & 1 else ">"  # CDR_LE / CDR_BE
    sec, nanosec = struct.unpack_from(order + "iI", data, 4)
    return sec * 1_000_000_000 + nanosec


class Probe:
    """Records when odometry and command stamps first reached this process. The time is the
    middleware's reception time (``received_timestamp``, system clock), not the time a callback
    ran; the messages are taken raw (no deserialization) by an executor spinning in a thread.

    ``depth`` is the reader's queue (best effort, keep last). In real time (20 Hz) it is deep:
    the latency of every stamp is wanted. In lockstep the graph may run at thousands of steps
    per second, faster than a Python reader on a busy machine takes messages; a shallow queue
    keeps the probe on the newest ones (the rate is the stamps advanced over the time taken,
    so a sample of them measures it) instead of on a backlog that grows without end."""

    def __init__(self, rclpy, depth: int):
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile

        from uav_fuzzy_nav.ros import qos

        self.node = rclpy.create_node("bench_probe")
        self.t = {"odom": {}, "cmd": {}}
        self.last = {"odom": 0.0, "cmd": 0.0}  # reception time of the newest message taken
        profile = QoSProfile(depth=depth, history=qos.RECORD_BEST_EFFORT.history,
                             reliability=qos.RECORD_BEST_EFFORT.reliability,
                             durability=qos.RECORD_BEST_EFFORT.durability)
        for key, typ, topic in (("cmd", TwistStamped, "cmd_vel"), ("odom", Odometry, "odom")):
            self.node.create_subscription(typ, topic, self._taker(key), profile, raw=True)
        self.stopping = False
        self.wake = self.node.create_guard_condition(lambda: None)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _taker(self, key: str):
        def take(data: bytes, info) -> None:
            self.last[key] = info["received_timestamp"] * 1e-9
            self.t[key].setdefault(stamp_ns_from_cdr(data), self.last[key])
        return take

    def _spin(self) -> None:
        while not self.stopping:
            self.executor.spin_once()  # no timeout: woken by a message or by stop()'s guard condition

    def stop(self) -> None:
        self.stopping = True
        self.wake.trigger()
        self.thread.join(timeout=10.0)
        self.executor.shutdown()
        self.node.destroy_node()


class TrivialChain:
    """The three trivial processes, with the Graph interface that the bench uses."""

    def __init__(self, clock: str, log_dir: Path):
        self.procs, self.logs = {}, []
        for role in ("sim", "detector", "controller"):
            log = open(log_dir / f"trivial_{role}.log", "w")  # noqa: SIM115 - closed in stop()
            self.logs.append(log)
            self.procs[f"trivial_{role}"] = subprocess.Popen(
                [sys.executable, str(BENCH / "trivial_chain.py"), role, "--clock", clock], stdout=log,
                stderr=subprocess.STDOUT, start_new_session=True)
        self.nodes = {name: name for name in self.procs}  # one node per process

    def dead(self):
        from uav_fuzzy_sim.graph.supervisor import NodeDied
        for name, p in self.procs.items():
            if p.poll() is not None:
                return NodeDied(name, p.returncode)
        return None

    def stop(self):
        from uav_fuzzy_sim.graph.supervisor import Graph
        return Graph.stop(self)


def run_case(kind: str, clock: str, seconds: float, workdir: Path, rclpy) -> dict:
    """Run one graph for ``seconds`` of wall time after its first step; return the probe's record
    and memory samples of the node processes."""
    from uav_fuzzy_nav.profile import profile_to_mapping
    from uav_fuzzy_sim.graph.supervisor import Graph
    from uav_fuzzy_sim.sim.scenario import load_scenario

    log_dir = workdir / f"{kind}_{clock}"
    log_dir.mkdir(parents=True, exist_ok=True)
    probe = Probe(rclpy, depth=5 if clock == "lockstep" else 10000)  # before the graph: it hears the first step
    if kind in ("graph", "composed"):
        # long enough for the run: lockstep is at most a few hundred times real time
        sc_path = circuit_scenario(max(120.0, seconds * 400 if clock == "lockstep" else seconds + 60), log_dir / "s.yaml")
        sc = load_scenario(str(sc_path))
        prof = log_dir / "profile.yaml"
        prof.write_text(yaml.safe_dump(profile_to_mapping(sc.profile), sort_keys=False))
        stamped = ["-p", "cmd_vel_stamped:=true"]
        graph = Graph(str(sc_path), prof.resolve(), clock, "", log_dir,
                      extra={"uav_sim": stamped, "fuzzy_controller": stamped},
                      layout="single" if kind == "composed" else "process")
    else:
        graph = TrivialChain(clock, log_dir)
    early, late = {}, {}
    try:
        deadline = time.monotonic() + 60.0
        while not (probe.t["odom"] and probe.t["cmd"]):  # measure once the graph produces commands
            time.sleep(0.02)
            died = graph.dead()
            if died:
                raise died
            if time.monotonic() > deadline:
                raise TimeoutError(f"{kind} {clock}: no odometry and cmd_vel within 60 s")
        t_start = time.monotonic()
        while time.monotonic() - t_start < seconds:
            time.sleep(0.02)
            if not early and time.monotonic() - t_start > 0.2 * seconds:
                early = {n: memory_kib(p.pid) for n, p in graph.procs.items()}
            died = graph.dead()
            if died:
                raise died
        late = {n: memory_kib(p.pid) for n, p in graph.procs.items()}
        t_end = time.time()  # the system clock, as received_timestamp
        drain_until = time.monotonic() + max(2.0, seconds)  # let the probe take what arrived by t_end
        while time.monotonic() < drain_until and min(probe.last.values()) <= t_end:
            time.sleep(0.02)
    finally:
        codes = graph.stop()
        probe.stop()
    # a probe that still lags keeps only what it had taken in full on both topics
    t_cut = min(t_end, *probe.last.values())
    odom, cmd = ({k: v for k, v in probe.t[key].items() if v <= t_cut} for key in ("odom", "cmd"))
    # a process that did not stop cleanly: the end of its log (its stacks, dumped before SIGKILL)
    unclean = {name: log.read_text(errors="replace")[-3000:] for name, code in codes.items() if code != 0
               for log in [log_dir / f"{name}.log"] if log.is_file()}
    return {"t_odom": odom, "t_cmd": cmd, "memory_early_kib": early, "memory_end_kib": late, "exit_codes": codes,
            **({"unclean_logs": unclean} if unclean else {})}


def _unclean(records: dict) -> dict:
    """The log tails of the processes that did not stop cleanly, by graph (none: {})."""
    logs = {k: v["unclean_logs"] for k, v in records.items() if v.get("unclean_logs")}
    return {"unclean_logs": logs} if logs else {}


def lockstep_rate(rec: dict, dt: float, skip: int = 20) -> dict:
    """Steps per second from the odometry reception times, from ``skip`` steps after the first
    command on. The probe samples the stream (see Probe): the rate is the stamps advanced over
    the time taken, and the median step is taken over consecutive stamps received."""
    dt_ns = int(round(dt * 1e9))
    first = min(rec["t_cmd"]) + skip * dt_ns
    stamps = np.array([k for k in sorted(rec["t_odom"]) if k >= first], dtype=np.int64)
    if len(stamps) < 3:
        return {"steps": 0, "received": len(stamps), "ms_per_step": float("nan"), "x_real_time": float("nan")}
    t = np.array([rec["t_odom"][s] for s in stamps])
    k = np.rint((stamps - stamps[0]) / dt_ns)
    mean = (t[-1] - t[0]) / k[-1]
    out = {"steps": int(k[-1]) + 1, "received": len(stamps), "ms_per_step": mean * 1e3, "x_real_time": dt / mean}
    consecutive = np.diff(k) == 1
    if consecutive.any():
        out["median_ms_per_step"] = float(np.median(np.diff(t)[consecutive])) * 1e3
    return out


def latency(rec: dict, dt: float, skip: int = 10) -> dict:
    """odom -> cmd_vel latency percentiles (ms) and missed periods (no command within dt), from
    ``skip`` steps after the first command."""
    first = min(rec["t_cmd"])
    stamps = [k for k in sorted(rec["t_odom"]) if k >= first][skip:-2]
    lat = np.array([rec["t_cmd"][s] - rec["t_odom"][s] if s in rec["t_cmd"] else np.inf for s in stamps])
    finite = lat[np.isfinite(lat)]
    if len(finite) == 0:
        return {"periods": len(stamps), "missed": len(stamps)}
    return {"periods": len(stamps), "p50_ms": float(np.percentile(finite, 50) * 1e3),
            "p99_ms": float(np.percentile(finite, 99) * 1e3), "max_ms": float(finite.max() * 1e3),
            "missed": int(np.sum(lat > dt)), "no_command": int(np.sum(~np.isfinite(lat)))}


def batch_memory(n: int, steps: int) -> dict:
    """Memory of an ``n``-encounter batch in a child process: the peak of the allocations made
    while it runs (tracemalloc, which numpy reports to) and the process's peak resident set."""
    code = f"""
import json, resource, sys, tracemalloc
sys.path.insert(0, {str(BENCH)!r})
import run_bench as rb
from uav_fuzzy_nav.guidance import CascadeController
from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_sim.sim.world import World
ctrl = CascadeController.from_config(load_profile("agile"))
p0, vel = rb.encounters(8, seed=5)
rb.run_batch(p0, vel, World(), ctrl, 2)  # compile and warm up
p0, vel = rb.encounters({n}, seed=5)
tracemalloc.start()
rb.run_batch(p0, vel, World(), ctrl, {steps})
traced = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
print(json.dumps({{"batch_peak_bytes": traced, "process_peak_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}}))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=1800, check=True)
    d = json.loads(out.stdout.strip().splitlines()[-1])
    d.update(encounters=n, steps=steps, batch_mib=d["batch_peak_bytes"] / 2**20,
             per_encounter_kib=d["batch_peak_bytes"] / 1024 / n)
    return d


def graph_rows(s: dict) -> list[dict]:
    """Rows 6, 7 and 9."""
    import rclpy

    dt = 0.05
    rclpy.init(args=[])
    try:
        with tempfile.TemporaryDirectory(prefix="uav_bench_") as tmp:
            work = Path(tmp)
            kinds = ("graph", "composed", "trivial")  # composed: the same graph in one process (--layout single)
            lock = {k: run_case(k, "lockstep", s["lockstep_s"], work, rclpy) for k in kinds}
            real = {k: run_case(k, "realtime", s["realtime_s"], work, rclpy) for k in kinds}
    finally:
        rclpy.try_shutdown()
    rate = {k: lockstep_rate(v, dt) for k, v in lock.items()}
    row6 = {"row": 6, "what": "ROS graph in lockstep (three processes), steps/s", "ours": rate["graph"],
            "reference": rate["trivial"], "ratio_to_reference": rate["graph"]["x_real_time"] / rate["trivial"]["x_real_time"],
            "composed": rate["composed"],
            "composed_ratio_to_reference": rate["composed"]["x_real_time"] / rate["trivial"]["x_real_time"],
            "seconds": s["lockstep_s"], "exit_codes": {k: v["exit_codes"] for k, v in lock.items()},
            **_unclean(lock),
            "target": ">= 60x real time (floor about 100x)"}
    lat = {k: latency(v, dt) for k, v in real.items()}
    row7 = {"row": 7, "what": f"ROS graph in real time at 20 Hz for {s['realtime_s']:.0f} s: odom -> cmd_vel latency",
            "ours": lat["graph"], "composed": lat["composed"], "reference": lat["trivial"],
            "exit_codes": {k: v["exit_codes"] for k, v in real.items()},
            **_unclean(real),
            "target": "p50 <= 0.5 ms, p99 <= 2 ms, no missed period in 10 min (--long)"}
    nodes = {}
    for kind in ("graph", "composed", "trivial"):
        for name, end in real[kind]["memory_end_kib"].items():
            e = real[kind]["memory_early_kib"].get(name, {})
            nodes[name] = {"peak_mib": end.get("VmHWM", 0) / 1024, "rss_early_mib": e.get("VmRSS", 0) / 1024,
                           "rss_end_mib": end.get("VmRSS", 0) / 1024,
                           "growth_mib": (end.get("VmRSS", 0) - e.get("VmRSS", 0)) / 1024}
    row9 = {"row": 9, "what": "peak memory: node processes (real-time run) and a batch of encounters",
            "nodes": nodes, "batch": batch_memory(s["mem_batch"], s["mem_batch_steps"]),
            "target": "printed; no growth over a long real-time run"}
    return [row6, row7, row9]


def print_rows(rows: list[dict]) -> None:
    for r in rows:
        if r["row"] == 6:
            o, ref = r["ours"], r["reference"]
            print(f"{6:>3}  {r['what']:72} {o['ms_per_step']:8.2f} ms/step = {o['x_real_time']:5.0f}x real time "
                  f"({o['steps']} steps); trivial chain {ref['ms_per_step']:.2f} ms/step = {ref['x_real_time']:.0f}x; "
                  f"ratio {r['ratio_to_reference']:.2f}  [target {r['target']}]")
            c = r["composed"]
            print(f"       {'the same graph composed into one process (--layout single)':72} {c['ms_per_step']:8.2f} "
                  f"ms/step = {c['x_real_time']:5.0f}x real time; ratio to the trivial chain "
                  f"{r['composed_ratio_to_reference']:.2f}")
        elif r["row"] == 7:
            def fmt(d):
                if "p50_ms" not in d:
                    return f"no commands in {d['periods']} periods"
                return (f"p50 {d['p50_ms']:.2f} ms, p99 {d['p99_ms']:.2f} ms, max {d['max_ms']:.1f} ms, "
                        f"missed {d['missed']}/{d['periods']}")
            print(f"{7:>3}  {r['what']:72} ours: {fmt(r['ours'])}; trivial: {fmt(r['reference'])}  "
                  f"[target {r['target']}]")
            print(f"       {'composed (--layout single)':72} {fmt(r['composed'])}")
        elif r["row"] == 9:
            print(f"{9:>3}  {r['what']:72}  [target {r['target']}]")
            for name, m in r["nodes"].items():
                print(f"       {name:70} peak {m['peak_mib']:7.1f} MiB; RSS {m['rss_early_mib']:.1f} -> "
                      f"{m['rss_end_mib']:.1f} MiB ({m['growth_mib']:+.2f})")
            b = r["batch"]
            print(f"       {str(b['encounters']) + '-encounter batch, ' + str(b['steps']) + ' steps':70} peak "
                  f"{b['batch_mib']:7.1f} MiB allocated while stepping = {b['per_encounter_kib']:.2f} KiB/encounter; "
                  f"process peak {b['process_peak_kib'] / 1024:.1f} MiB")
