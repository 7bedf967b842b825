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

``--bridge ardupilot|mavlink`` (real time, one vehicle) flies the scenario as on an autopilot:
the sim speaks ArduPilot's DDS topics or MAVLink, the bridge and the traffic node run beside the
stack (``supervisor.bridge_arguments``), the intruders arrive as ADS-B, and ``metrics.json``
adds the flown path against the in-process run (``path_vs_in_process_m``). ``--check`` exits 1
when a scenario misses its expectations (or, bridged, strays more than ``PATH_TOLERANCE_M``).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from uav_fuzzy_nav.configio import ConfigError, params_file
from uav_fuzzy_nav.profile import profile_to_mapping
from uav_fuzzy_nav.ros import domain

from .bagread import BagError
from .mavlink_vehicle import ADSB_ADDRESS_BASE
from ..evaluation.metrics import StepRow, build_metrics
from ..evaluation.run import summary_table, write_outputs
from ..sim.scenario import Scenario, expand, load_scenario
from .supervisor import (LAYOUTS, ConfigureFailed, Graph, NodeDied, bring_down, bring_up,  # noqa: F401
                         check_shared_parameters)  # (re-exported)
from .truth import TruthRow, TruthTail, read_truth, truth_path_of


#: bridged: the real-time path against the in-process one, step by step (m). The real-time graph
#: steers on whichever step's inputs arrive, so it differs from the lockstep path by centimetres to
#: decimetres, never by a different manoeuvre (measured at most 0.68 m, docs/ardupilot.md)
PATH_TOLERANCE_M = 2.0


class Stalled(RuntimeError):
    """The run made no progress (no new truth step) for too long."""


class RecordingIncomplete(RuntimeError):
    """The bag lacks the odometry of a step the sim took (``--record``)."""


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
              record: Path | None = None, bridge: str | None = None, layout: str = "process",
              standby: bool = False) -> dict:
    """One scenario through the graph; returns its metrics (and writes its files); ``record``:
    also a bag of every topic (``bag.BagRecorder``), checked against the truth afterwards. A
    multi-UAV scenario runs one sim and a detector and a controller per equipped vehicle;
    ``bridge``: the sim is that autopilot (``Graph(bridge=...)``); ``layout``: ``supervisor.LAYOUTS``;
    ``standby``: a hot standby controller beside each controller (``Graph(standby=True)``)."""
    from uav_fuzzy_nav.ros.spin import make_executor

    from .recorder import StatusRecorder
    wall0 = time.perf_counter()
    d = out / scenario.name
    (d / "logs").mkdir(parents=True, exist_ok=True)
    profile_path, vehicles = _write_profiles(scenario, d)
    truth_path = (d / "truth.csv").resolve()
    names = [v.name for v in scenario.vehicles]
    truth_paths = {n: truth_path_of(truth_path, n) for n in names}
    for p in truth_paths.values():
        p.unlink(missing_ok=True)
    recorder = StatusRecorder(namespace, tuple(vehicles) if vehicles is not None else ("",),
                              tuple(n for n in names if vehicles is not None and n not in vehicles))
    bag = None
    if record is not None:  # the bag's readers exist before the nodes (bag "Readers before writers"),
        from .bag import BagRecorder, expected_types  # and the sim cannot start before they are matched
        bag = BagRecorder(recorder, record, on_message=recorder.heard, expect=expected_types(clock == "lockstep"))
        recorder.gate = bag.ready
    radii = [i.radius_m for i in scenario.world.intruders]
    graph = Graph(scenario_ref, profile_path.resolve(), clock, namespace, d / "logs", truth=truth_path,
                  wait_for=("bringup_recorder",), managed=True, vehicles=vehicles, bridge=bridge,
                  intruder_radius_m=max(radii, default=5.0), layout=layout, standby=standby)
    if bag is not None:
        bag.set_run_info(run_info(scenario, scenario_ref, clock, namespace, profile_path, graph))
    dt = scenario.profile.vehicle.dt_s
    tails = {n: TruthTail(p) for n, p in truth_paths.items()}
    executor = make_executor(os.environ.get("UAV_FUZZY_EXECUTOR", "events"))  # the nodes' executor: half the
    executor.add_node(recorder)  # single-threaded one's cost per message, and the recorder takes two per step
    try:
        bring_up(graph, recorder, executor, namespace, respawn)
        _fly(scenario, graph, recorder, executor, tails, respawn, stall_s, timeout_s, d / "logs")
        n = min(len(t.rows) for t in tails.values())
        _take_last_statuses(recorder, executor, int(round((n - 1) * dt * 1e9)) if n else 0)
    finally:
        bring_down(graph, recorder, executor, namespace)
        codes = graph.stop()
        if bag is not None:  # what the graph sent before it stopped is still queued: take it all
            _drain_until_quiet(recorder, executor, 0.3)
            bag.close()
        executor.remove_node(recorder)
        executor.shutdown(timeout_sec=1.0)
        recorder.destroy_node()
    truths = {n: read_truth(p) for n, p in truth_paths.items()}  # every step the sim took, checked contiguous
    k_done = recorder.done_step(dt)
    cut = min(len(t) for t in truths.values())
    cut = cut if k_done is None else min(cut, k_done + 1)
    ids = None if bridge is None else [ADSB_ADDRESS_BASE + i for i in range(len(scenario.world.intruders))]
    metrics, trace = _graph_metrics(scenario, truths, recorder, cut, time.perf_counter() - wall0, ids)
    metrics["clock"] = clock
    metrics["node_exit_codes"] = codes
    metrics["respawns"] = graph.respawns
    metrics["layout"] = layout
    if bridge is not None:
        metrics["bridge"] = bridge
        metrics["path_vs_in_process_m"] = path_against_in_process(scenario, trace)
    write_outputs(scenario, metrics, trace, d, plot=True)
    if bag is not None:
        _check_bag(scenario, bag, truth_path, dt, cut, metrics, d)
    return metrics


def path_against_in_process(scenario: Scenario, trace) -> dict:
    """The flown path beside the in-process run of the same scenario, step by step (m). A
    scenario that says it is mirror symmetric about the x axis (``expected:
    mirror_symmetric_about_x_axis``, scenario 4: the UAV flies at a symmetric cluster) has two
    equal ways out, and which one a run takes is a tie that a microsecond decides: it is compared
    with the nearer of the in-process path and its mirror image (``mirrored`` says which)."""
    from ..evaluation.run import run_scenario
    _, ref = run_scenario(scenario)
    n = min(len(ref.xy), len(trace.xy))
    flown, ref_xy = np.asarray(trace.xy[:n]), np.asarray(ref.xy[:n])
    dev = np.hypot(*(flown - ref_xy).T)
    mirrored = False
    if scenario.expected.get("mirror_symmetric_about_x_axis"):
        dev_m = np.hypot(*(flown - ref_xy * [1.0, -1.0]).T)
        if dev_m.max() < dev.max():
            dev, mirrored = dev_m, True
    return {"median": float(np.median(dev)), "max": float(dev.max()), "steps": int(n), "mirrored": mirrored}


def misses(metrics: dict) -> list[str]:
    """What ``--check`` fails on: the scenario's expectations; bridged, the path tolerance."""
    from ..evaluation.fleet import check_expected_multi
    from ..evaluation.metrics import check_expected
    out = check_expected_multi(metrics) if metrics.get("multi") else check_expected(metrics)
    path = metrics.get("path_vs_in_process_m")
    if path and path["max"] > PATH_TOLERANCE_M:
        out.append(f"path {path['max']:.2f} m from the in-process run, tolerance {PATH_TOLERANCE_M} m")
    return out


def _write_profiles(scenario: Scenario, d: Path) -> tuple[Path, dict[str, Path] | None]:
    """The scenario's effective profile (and, multi-UAV, each equipped vehicle's) as files for the nodes."""
    profile_path = d / "profile.yaml"
    profile_path.write_text(yaml.safe_dump(profile_to_mapping(scenario.profile), sort_keys=False))
    if not scenario.multi:
        return profile_path, None
    vehicles = {}
    for v in scenario.vehicles:
        if v.equipped:
            vehicles[v.name] = (d / f"profile_{v.name}.yaml").resolve()
            vehicles[v.name].write_text(yaml.safe_dump(profile_to_mapping(v.profile), sort_keys=False))
    return profile_path, vehicles


def _fly(scenario: Scenario, graph: Graph, recorder, executor, tails: dict[str, TruthTail], respawn: bool,
         stall_s: float, timeout_s: float, logs: Path) -> None:
    """Spin the recorder until the run ends: a collision, the scenario's duration, or every
    vehicle DONE. A node that dies ends it (NodeDied) or is respawned; no new truth step for
    ``stall_s`` raises Stalled, no end within ``timeout_s`` of wall time TimeoutError."""
    dt = scenario.profile.vehicle.dt_s
    n_max = int(round(scenario.duration_s / dt))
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
        n = min(len(t.rows) for t in tails.values())  # steps every vehicle's truth has
        if n and (any(t.rows[n - 1].collided for t in tails.values()) or n >= n_max):
            return
        k_done = recorder.done_step(dt)
        if k_done is not None and n > k_done:
            return
        if n and time.monotonic() - progress_at > stall_s:
            raise Stalled(f"{scenario.name}: no step for {stall_s:.0f} s after step {n - 1} (see {logs})")
        if time.monotonic() > deadline:
            raise TimeoutError(f"{scenario.name}: no end within {timeout_s:.0f} s of wall time")


def _take_last_statuses(recorder, executor, last_ns: int) -> None:
    """Let the last statuses in: until every vehicle's status of the last step has come (at
    least 0.2 s), or nothing more arrives for 0.2 s, at most 5 s."""
    start = now = time.monotonic()
    heard_at, count = now, recorder.received
    while now < start + 5.0 and now < heard_at + 0.2 and not (
            all(last_ns in st for st in recorder.statuses.values()) and now > start + 0.2):
        recorder.drain(executor, 0.02)
        now = time.monotonic()
        if recorder.received != count:
            heard_at, count = now, recorder.received


def _drain_until_quiet(recorder, executor, quiet_s: float) -> None:
    """Take messages until none has come for ``quiet_s``."""
    quiet_at = time.monotonic()
    count = recorder.received
    while time.monotonic() - quiet_at < quiet_s:
        recorder.drain(executor, 0.02)
        if recorder.received != count:
            quiet_at, count = time.monotonic(), recorder.received


def _graph_metrics(scenario: Scenario, truths: dict[str, list[TruthRow]], recorder, cut: int,
                   wall_s: float, intruder_ids: list[int] | None = None) -> tuple[dict, object]:
    """metrics.json from the sim's truth of the first ``cut`` steps; modes from nav_status;
    ``intruder_ids``: the intruders' track ids on the wire (bridged: their ADS-B addresses)."""
    dt = scenario.profile.vehicle.dt_s
    if scenario.multi:
        from ..evaluation.fleet import fleet_metrics
        rows = {n: rows_from_truth(t[:cut], recorder.statuses.get(n, {}), dt) for n, t in truths.items()}
        metrics, trace = fleet_metrics(scenario, rows, "ros_graph", wall_s)
        for n, t in truths.items():
            m = metrics["vehicles"][n]
            m["steps_without_fresh_command"] = sum(r.cmd_age_steps > 0 or r.cmd_source != "controller" for r in t[:cut])
            m["steps_without_status"] = sum(r.mode == "NO_STATUS" for r in rows[n]) if n in recorder.statuses else None
        return metrics, trace
    truth = truths[""][:cut]
    rows = rows_from_truth(truth, recorder.status, dt)
    metrics, trace = build_metrics(scenario, rows, "ros_graph", wall_s,
                                   truth=(np.array([r.min_separation_m for r in truth]),
                                          np.array([r.collided for r in truth])), intruder_ids=intruder_ids)
    metrics["steps_without_status"] = sum(r.mode == "NO_STATUS" for r in rows)
    metrics["steps_without_fresh_command"] = sum(r.cmd_age_steps > 0 or r.cmd_source != "controller" for r in truth)
    return metrics, trace


def _check_bag(scenario: Scenario, bag, truth_path: Path, dt: float, cut: int, metrics: dict, d: Path) -> None:
    """The bag against the truth (every step's odometry); the result into metrics.json."""
    from .bagread import check_against_truth, read_bag
    check = check_against_truth(read_bag(bag.path), read_truth(truth_path), dt, bag.odom_topic, run_steps=cut)
    metrics["bag"] = {"path": str(bag.mcap), "messages": dict(bag.counts), **check, "warnings": bag.warnings}
    (d / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    if not check["ok"]:
        raise RecordingIncomplete(f"{scenario.name}: bag {bag.mcap} does not match the truth: {check}")
    print(f"{scenario.name}: bag {bag.mcap}: odometry of all {check['truth_steps']} truth steps "
          f"({check['odom_messages']} messages, {check['resent']} re-sent), {check['tf_messages']} /tf")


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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.bringup", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", required=True, help="scenario name (config/scenarios or config/multi), a YAML "
                        "path, 'all' (the six paper scenarios), 'multi' (the multi-UAV ones), 'vertical' (config/vertical: "
                        "with altitude) or 'manoeuvring' (config/manoeuvring: intruders that turn or change speed)")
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
    parser.add_argument("--bridge", choices=["ardupilot", "mavlink"],
                        help="fly through an autopilot bridge (real time, single-UAV scenarios): the sim speaks "
                             "ArduPilot's ROS 2 topics or MAVLink, the bridge and the traffic node run beside the "
                             "stack, the intruders come as ADS-B (docs/ardupilot.md, docs/mavlink.md)")
    parser.add_argument("--layout", choices=LAYOUTS, default="process",
                        help="how the nodes share processes: process (default: one each), vehicle (the sim "
                             "alone, each vehicle's detector and controller in one), single (the whole graph in "
                             "one); composed nodes keep their names, parameters, lifecycle and logs "
                             "(docs/ros-interface.md \"Composition\")")
    parser.add_argument("--standby", action="store_true",
                        help="a hot standby controller beside each controller, in its own process: it computes "
                             "every step and takes over cmd_vel when the controller falls silent "
                             "(docs/fault-campaign.md \"Hot standby\")")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 when a scenario misses its expectations (bridged: or strays more than "
                             f"{PATH_TOLERANCE_M} m from the in-process path)")
    parser.add_argument("--foxglove", nargs="?", type=int, const=8765, default=None, metavar="PORT",
                        help="serve a live Foxglove view on ws://127.0.0.1:PORT (default 8765) during the run "
                             "(uav_fuzzy_sim.liveview, its own process; log in OUT/liveview.log)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        refs = expand(args.scenario)
        scenarios = [(load_scenario(r), r) for r in refs]
        multi = [sc.name for sc, _ in scenarios if sc.multi]
        if multi and (args.record or args.foxglove is not None):
            raise ConfigError(f"{', '.join(multi)}: --record and --foxglove are for single-UAV scenarios (not yet "
                              f"for multi-UAV ones)")
        if args.bridge and (args.clock != "realtime" or multi or args.record):
            raise ConfigError(f"--bridge {args.bridge}: needs --clock realtime and single-UAV scenarios, without "
                              "--record (an autopilot's interface carries no step stamp)")
        if args.standby and args.clock != "realtime":
            raise ConfigError("--standby: needs --clock realtime (in lockstep nothing stops: the standby would "
                              "answer every step beside the controller)")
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
                          record=bags[sc.name], bridge=args.bridge, layout=args.layout, standby=args.standby)
            all_metrics.append(m)
            path = m.get("path_vs_in_process_m")
            print(f"{sc.name}: goal={m['goal_reached']} min_sep={m['min_separation_m']:.2f} m "
                  f"collided={m['collided']} steps={m['steps']} wall={m['wall_time_s']:.1f} s"
                  + (f" path vs in-process: median {path['median']:.3f} m, max {path['max']:.3f} m" if path else "")
                  + f" -> {out / sc.name}")
    except (NodeDied, ConfigureFailed, TimeoutError, Stalled, RecordingIncomplete) as exc:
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
    how = f"{args.clock}, through the {args.bridge} bridge" if args.bridge else args.clock
    table = summary_table(all_metrics)
    if args.bridge:
        table += "\n| scenario | path vs in-process: median m | max m |\n|---|---|---|\n" + "".join(
            f"| {m['scenario']}{' (against its mirror image)' if p['mirrored'] else ''} | {p['median']:.3f} "
            f"| {p['max']:.3f} |\n" for m in all_metrics for p in [m["path_vs_in_process_m"]])
    (out / "summary.md").write_text(f"# Scenario summary (ROS graph, {how})\n\n" + table)
    failed = {m["scenario"]: misses(m) for m in all_metrics} if args.check else {}
    failed = {k: v for k, v in failed.items() if v}
    for name, why in failed.items():
        print(f"error: {name}: {'; '.join(why)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
