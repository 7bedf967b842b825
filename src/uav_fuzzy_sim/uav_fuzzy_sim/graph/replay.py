"""``python -m uav_fuzzy_sim.replay BAG``: feed a recorded run to fresh nodes and compare their outputs.

Reads a bag written by ``bringup --record`` (the directory or its .mcap file), starts
``conflict_detector`` and ``fuzzy_controller`` as bringup does (its params files, the profile
the bag's run info recorded, its namespace, lockstep), but no sim.
It then plays the sim's part of lockstep with the recorded inputs: the mission (latched) once,
then for every recorded step (odometry stamp, in recorded order) ``/clock``, ``intruders``,
``scan`` and ``odom`` of that stamp, in the sim's order, and it waits until the nodes have
answered the step with every output the recording has for it (``conflicts``, ``cmd_vel``,
``nav_status``) before the next, re-sending the step as the sim does (the first one every
0.25 s until answered, any other after 2 s).

The outputs are compared per step on their **decoded values, exactly** (every field; floats bit
for bit, NaN equal to NaN; a point cloud by its fields' values per point): in lockstep no wall
clock decides anything a step computes, so the same inputs must give the same values, and no
tolerance is needed (a changed reason text, a counter or the last bit of a float is a
mismatch). Not the CDR bytes: the serializer leaves alignment padding uninitialised, so the
same message serialized twice can differ in its padding bytes (seen on nav_status: 1,101 and
1,104 bytes for equal values). A mismatch is described field by field in the report. A step is
compared on the set of distinct messages of each output topic with its stamp (a re-sent step is
answered again with the same values); ``conflict_markers`` (throttled by wall time), ``nav_mode`` and
``/diagnostics`` are not compared. A final step whose outputs the recording did not catch
completely (the graph was stopped while it answered) is not fed, and reported.

Exit codes: 0 every compared output matches; 1 a mismatch (or a node died, or the nodes never
became ready); 2 a bad file or flag (named).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from uav_fuzzy_nav.ros import domain

from .bag import params_files
from .bagread import BagContents, BagError, read_bag
from .messages import cdr_stamp_ns, msg_class
from .msgcompare import canonical, describe
from .supervisor import LAYOUTS, Graph

INPUTS = ("clock", "intruders", "scan", "odom")     # what the sim publishes per step, in its order
OUTPUTS = ("conflicts", "cmd_vel", "nav_status")   # what is compared
HANDSHAKE_S, RESEND_S = 0.25, 2.0                   # as the sim's lockstep
NODES = ("conflict_detector", "fuzzy_controller")


@dataclass
class Plan:
    """What a bag asks of a replay."""

    info: dict
    topics: dict[str, str]                      # role -> absolute topic
    types: dict[str, str]                       # role -> type name
    steps: list[int]                            # odometry stamps fed, in recorded order
    inputs: dict[str, dict[int, bytes]]         # role -> stamp -> message
    expected: dict[str, dict[int, set[bytes]]]  # role -> stamp -> distinct messages
    mission: bytes | None
    dropped: list[int] = field(default_factory=list)  # trailing steps not fed (outputs incomplete)
    incomplete: list[int] = field(default_factory=list)  # steps from the first with an input missing
    missing: str = ""                                     # the topic that step lacks


def output_stamp(role: str, raw: bytes) -> int | None:
    from uav_fuzzy_nav.ros.diagnostics import answered_stamp, status_values
    return answered_stamp(status_values(raw)) if role == "nav_status" else cdr_stamp_ns(raw)


def make_plan(contents: BagContents) -> Plan:
    from uav_fuzzy_nav.ros.diagnostics import status_values
    info, where = contents.run_info, contents.path
    if not info:
        raise BagError(f"{where}: no run info (custom_data {'uav_fuzzy_nav.run_info'!r}): not recorded by "
                       "bringup --record")
    for key in ("scenario", "clock", "namespace", "profile_yaml", "dt_s"):
        if key not in info:
            raise BagError(f"{where}: run info lacks {key!r}")
    if info["clock"] != "lockstep":
        raise BagError(f"{where}: recorded with --clock {info['clock']}: replay needs a lockstep recording")
    ns = info["namespace"].strip("/")
    pre = f"/{ns}" if ns else ""
    topics = {r: f"{pre}/{r}" for r in INPUTS + OUTPUTS + ("mission",)}
    types: dict[str, str] = {}
    inputs: dict[str, dict[int, bytes]] = {r: {} for r in INPUTS}
    expected: dict[str, dict[int, set[bytes]]] = {r: {} for r in OUTPUTS}
    by_topic = {t: r for r, t in topics.items()}
    steps: list[int] = []
    seen: set[int] = set()
    mission = None
    for m in contents.messages:
        role = by_topic.get(m.topic)
        if role is None:
            continue
        types.setdefault(role, m.type_name)
        if role == "mission":
            mission = m.data
        elif role in INPUTS:
            ns_ = cdr_stamp_ns(m.data)
            inputs[role].setdefault(ns_, m.data)
            if role == "odom" and ns_ not in seen:
                seen.add(ns_)
                steps.append(ns_)
        else:
            if role == "cmd_vel" and m.type_name != "geometry_msgs/msg/TwistStamped":
                raise BagError(f"{where}: cmd_vel is {m.type_name}, expected geometry_msgs/msg/TwistStamped "
                               "(lockstep commands are stamped)")
            st = output_stamp(role, m.data)
            if st is not None:
                expected[role].setdefault(st, set()).add(m.data)
    if not steps:
        raise BagError(f"{where}: no odometry on {topics['odom']}: nothing to replay")
    if mission is None:
        raise BagError(f"{where}: no mission on {topics['mission']}")
    # The graph is stopped while the sim still steps: the recording may end raggedly after the
    # run's end (the controller's DONE). The steps are then fed up to the first one whose inputs are
    # incomplete, the rest reported, not fed; an incomplete step before DONE is refused.
    gap = next(((i, role) for i, s in enumerate(steps) for role in INPUTS if s not in inputs[role]), None)
    if gap is not None:
        done = min((st for st, raws in expected["nav_status"].items()
                    if any(status_values(r).get("mode") == "DONE" for r in raws)), default=None)
        at = steps[gap[0]]
        if gap[0] == 0 or done is None or at <= done:
            end = "the run never reached DONE" if done is None else f"before the run's end (DONE at {done / 1e9:.3f} s)"
            raise BagError(f"{where}: step at {at / 1e9:.3f} s has no {topics[gap[1]]} message, {end}: the "
                           "recording is incomplete")
    plan = Plan(info, topics, types, steps[:gap[0]] if gap else steps, inputs, expected, mission)
    if gap is not None:
        plan.incomplete = steps[gap[0]:]
        plan.missing = topics[gap[1]]
    # only the step being answered when the graph stopped may lack outputs: not fed
    if not all(plan.steps[-1] in expected[r] for r in OUTPUTS):
        plan.dropped.append(plan.steps.pop())
    return plan


# --- running -----------------------------------------------------------------------------------
class ReplayError(RuntimeError):
    pass


def make_node(plan: Plan):
    from rclpy.node import Node

    from uav_fuzzy_nav.ros import qos

    class Replayer(Node):
        def __init__(self):
            super().__init__("uav_replay")
            t = plan.topics
            profiles = {"clock": qos.CLOCK, "odom": qos.STREAM, "scan": qos.STREAM, "intruders": qos.STREAM}
            self.pubs = {r: self.create_publisher(msg_class(plan.types[r]), t[r], profiles[r]) for r in INPUTS}
            self.pub_mission = self.create_publisher(msg_class(plan.types["mission"]), t["mission"], qos.LATCHED)
            self.got: dict[str, dict[int, set[bytes]]] = {r: {} for r in OUTPUTS}
            self.received = 0
            self.subs = {r: self.create_subscription(msg_class(plan.types.get(r) or _DEFAULT_TYPES[r]), t[r],
                                                     lambda raw, r=r: self._on(r, raw), qos.RECORD, raw=True)
                         for r in OUTPUTS}
            from diagnostic_msgs.msg import DiagnosticArray
            self.node_ready: dict[str, str] = {}
            self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, qos.DIAGNOSTICS)
            self.pub_mission.publish(plan.mission)

        def _on(self, role: str, raw: bytes) -> None:
            self.received += 1
            st = output_stamp(role, raw)
            if st is not None:
                self.got[role].setdefault(st, set()).add(raw)

        def _on_diag(self, msg) -> None:
            for st in msg.status:
                for kv in st.values:
                    if kv.key == "ready":
                        self.node_ready[st.name] = kv.value

        def connected(self) -> bool:
            ns = "/" + plan.info["namespace"].strip("/")
            subs = {(i.node_name, i.node_namespace) for i in self.get_subscriptions_info_by_topic(plan.topics["odom"])}
            if not all((n, ns) in subs for n in NODES):
                return False
            # as the sim: every subscription the graph knows of on our streams is matched (a node
            # without use_sim_time has none on the clock)
            if not all(p.get_subscription_count() >= len(self.get_subscriptions_info_by_topic(p.topic_name))
                       for p in self.pubs.values()):
                return False
            return all(s.get_publisher_count() >= 1 for s in self.subs.values())

        def nodes_ready(self) -> bool:
            prefix = plan.info["namespace"].strip("/")
            return all(self.node_ready.get(f"{prefix}/{n}" if prefix else n) in ("1", "True") for n in NODES)

        def send(self, stamp: int) -> None:
            for r in INPUTS:
                self.pubs[r].publish(plan.inputs[r][stamp])

    return Replayer()


_DEFAULT_TYPES = {"conflicts": "sensor_msgs/msg/PointCloud2", "cmd_vel": "geometry_msgs/msg/TwistStamped",
                  "nav_status": "diagnostic_msgs/msg/DiagnosticStatus"}


def run_replay(plan: Plan, log_dir: Path, step_timeout_s: float, ready_timeout_s: float,
               layout: str = "process") -> tuple[dict, dict]:
    """Feed the plan to fresh nodes (``layout``: ``supervisor.LAYOUTS``); returns (the outputs
    they sent, run facts)."""
    from uav_fuzzy_nav.ros.spin import make_executor

    prof = log_dir / "profile.yaml"
    prof.write_text(plan.info["profile_yaml"])
    node = make_node(plan)
    executor = make_executor(os.environ.get("UAV_FUZZY_EXECUTOR", "events"))  # the nodes' executor
    executor.add_node(node)
    graph = Graph(plan.info.get("scenario_ref", plan.info["scenario"]), prof.resolve(), "lockstep",
                  plan.info["namespace"], log_dir, only=NODES, layout=layout)
    recorded = plan.info.get("params", {})
    for name, path in params_files(graph).items():
        if name in recorded and path.read_text() != recorded[name]:
            print(f"warning: the params file of {name} ({path}) differs from the one recorded; replaying with "
                  "the current one", file=sys.stderr)
    facts = {"stalls": 0, "unanswered": []}

    def spin(t: float) -> None:
        executor.spin_once(timeout_sec=t)
        for _ in range(1000):  # one spin_once takes one message: take all that wait
            before = node.received
            executor.spin_once(timeout_sec=0.0)
            if node.received == before:
                break
        died = graph.dead()
        if died:
            raise ReplayError(f"{died} (log: {log_dir / (died.name.replace('/', '.') + '.log')})")

    try:
        deadline = time.monotonic() + ready_timeout_s
        connected_at = None
        while True:  # as the sim: the nodes subscribed, every link matched, both say ready
            spin(0.02)
            now = time.monotonic()
            if node.connected():
                connected_at = connected_at or now
                if node.nodes_ready() or now - connected_at > 10.0:
                    break
            else:
                connected_at = None
            if now > deadline:
                raise ReplayError(f"the nodes did not connect within {ready_timeout_s:.0f} s (logs: {log_dir})")
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle:
            spin(0.02)
        wall0 = time.perf_counter()
        for i, s in enumerate(plan.steps):
            want = [r for r in OUTPUTS if s in plan.expected[r]]
            node.send(s)
            start = sent = time.monotonic()
            while not all(s in node.got[r] for r in want):
                spin(0.005)
                now = time.monotonic()
                if now - start > step_timeout_s:
                    facts["unanswered"].append(s)
                    break
                answered = s in node.got["cmd_vel"]
                if (i == 0 and not answered and now - sent > HANDSHAKE_S) or now - sent > RESEND_S:
                    facts["stalls"] += int(i > 0 or answered)
                    node.send(s)  # the same state again: the nodes answer a re-sent stamp again
                    sent = now
        facts["wall_s"] = time.perf_counter() - wall0
        quiet = time.monotonic()
        count = node.received
        while time.monotonic() - quiet < 0.3:  # late or extra outputs
            spin(0.02)
            if node.received != count:
                quiet, count = time.monotonic(), node.received
    finally:
        codes = graph.stop()
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    facts["exit_codes"] = codes
    return node.got, facts


def compare(plan: Plan, got: dict[str, dict[int, set[bytes]]]) -> tuple[int, list[str]]:
    """(outputs compared, mismatch descriptions in step order)."""
    index = {s: i for i, s in enumerate(plan.steps)}
    compared, bad = 0, []
    for s in plan.steps:
        for r in OUTPUTS:
            rec_raw, rep_raw = plan.expected[r].get(s, set()), got[r].get(s, set())
            if not rec_raw and not rep_raw:
                continue
            compared += 1
            rec = {canonical(plan.types[r], x): x for x in rec_raw}
            rep = {canonical(plan.types[r], x): x for x in rep_raw}
            if rec.keys() == rep.keys():
                continue
            where = f"step {index[s]} (t={s / 1e9:.3f} s) {plan.topics[r]}"
            if not rep:
                bad.append(f"{where}: recorded, not sent by the replayed nodes")
            elif not rec:
                bad.append(f"{where}: sent by the replayed nodes, not in the recording")
            elif len(rec) == 1 and len(rep) == 1:
                a, b = next(iter(rec.values())), next(iter(rep.values()))
                bad.append(f"{where}: differs: {describe(plan.types[r], a, b)}")
            else:
                bad.append(f"{where}: {len(rec)} distinct recorded, {len(rep)} replayed, not the same")
    fed = set(plan.steps)
    for r in OUTPUTS:
        for s in sorted(set(got[r]) - fed):
            bad.append(f"{plan.topics[r]} at t={s / 1e9:.3f} s: sent by the replayed nodes for a step not fed")
    return compared, bad


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.replay", description=__doc__.splitlines()[0])
    parser.add_argument("bag", help="a bag written by bringup --record: its directory or its .mcap file")
    parser.add_argument("--log-dir", help="keep the nodes' logs here (default: a temporary directory)")
    parser.add_argument("--step-timeout-s", type=float, default=10.0,
                        help="wall time a step may wait for its outputs before it is counted unanswered")
    parser.add_argument("--ready-timeout-s", type=float, default=60.0, help="wall time for the nodes to connect")
    parser.add_argument("--show", type=int, default=5, help="mismatches listed in the report")
    parser.add_argument("--network", action="store_true", help="allow DDS discovery beyond this host")
    parser.add_argument("--layout", choices=LAYOUTS, default="process",
                        help="the replayed nodes as separate processes (default) or composed into one (vehicle, "
                             "single); the same outputs either way")
    args = parser.parse_args(argv)
    for flag in ("step_timeout_s", "ready_timeout_s"):
        if not getattr(args, flag) > 0:
            parser.error(f"--{flag.replace('_', '-')} must be positive")
    try:
        domain.check_environment()
        contents = read_bag(args.bag)
        plan = make_plan(contents)
    except (BagError, domain.DomainIdError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    info = plan.info
    if not args.network:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    import rclpy
    rclpy.init(args=[])
    tmp = None
    if args.log_dir:
        log_dir = Path(args.log_dir)
        log_dir.mkdir(parents=True, exist_ok=True)
    else:
        tmp = tempfile.TemporaryDirectory(prefix="uav_replay_")
        log_dir = Path(tmp.name)
    try:
        got, facts = run_replay(plan, log_dir, args.step_timeout_s, args.ready_timeout_s, args.layout)
    except ReplayError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted: nodes stopped", file=sys.stderr)
        return 130
    finally:
        rclpy.try_shutdown()
        if tmp is not None:
            tmp.cleanup()
    compared, bad = compare(plan, got)
    if facts["unanswered"]:
        bad.insert(0, f"{len(facts['unanswered'])} steps not answered within {args.step_timeout_s} s "
                      f"(first at t={facts['unanswered'][0] / 1e9:.3f} s)")
    if any(c != 0 for c in facts["exit_codes"].values()):
        bad.append(f"node exit codes {facts['exit_codes']}")
    per_topic = {r: sum(1 for s in plan.steps if s in plan.expected[r]) for r in OUTPUTS}
    print(f"replay {contents.path}: scenario {info['scenario']} (profile {info.get('profile_name', '?')}, lockstep, "
          f"namespace {info['namespace'] or '/'})")
    topics = ", ".join(f"{plan.topics[r]} {n}" for r, n in per_topic.items())
    print(f"  {len(plan.steps)} steps fed ({facts.get('wall_s', 0.0):.1f} s, {facts['stalls']} re-sent), "
          f"{compared} outputs compared, values exact ({topics})")
    if plan.steps:
        print(f"  fed t={plan.steps[0] / 1e9:.3f}..{plan.steps[-1] / 1e9:.3f} s")
    if plan.incomplete:
        print(f"  {len(plan.incomplete)} steps after the run's end not fed: the recording has no {plan.missing} "
              f"message at t={plan.incomplete[0] / 1e9:.3f} s (it ends raggedly there)")
    if plan.dropped:
        print(f"  {len(plan.dropped)} trailing step not fed: the recording stopped while it was answered "
              f"(t={plan.dropped[0] / 1e9:.3f} s)")
    if not bad:
        print("  result: MATCH (every output equal to the recorded one)")
        return 0
    print(f"  result: MISMATCH ({len(bad)}); first {min(args.show, len(bad))}:")
    for line in bad[:args.show]:
        print(f"    {line}")
    return 1


if __name__ == "__main__":
    sys.exit(main())
