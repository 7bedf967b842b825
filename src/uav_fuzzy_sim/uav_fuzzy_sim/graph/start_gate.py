"""When the sim takes its first step: once every awaited node subscribes to its vehicles' state,
every subscription on the sim's streams is matched, a command source exists, the awaited nodes
that report on /diagnostics say ``ready`` (or ``READY_WAIT_S`` passed), and then
``start_delay_s`` (the node's docstring). Asks the node's graph; holds no publisher."""
from __future__ import annotations

import enum

from .sim_vehicle import SimVehicle

READY_WAIT_S = 10.0  # longest wait for the awaited nodes to report their inputs matched


class Gate(enum.Enum):
    WAIT = "wait"      # not connected yet
    SETTLE = "settle"  # connected and ready, inside start_delay_s
    START = "start"    # the first step may come


class StartGate:
    def __init__(self, wait_for_nodes: tuple[str, ...]):
        self.wait_for_nodes = wait_for_nodes
        self.node_ready: dict[str, str] = {}  # node full name -> its 'ready' on /diagnostics
        self._connected_at: float | None = None
        self._ready_at: float | None = None
        self.gave_up = False  # the awaited nodes did not say ready within READY_WAIT_S

    def on_diagnostics(self, msg) -> None:
        for st in msg.status:
            for kv in st.values:
                if kv.key == "ready":
                    self.node_ready[st.name] = kv.value

    def awaited(self, namespace: str, crafts: list[SimVehicle]) -> list[tuple[str, str, list[SimVehicle]]]:
        """(node, namespace, the crafts whose odom it must subscribe to) of every awaited node: a
        plain name is a node of this namespace that reads every vehicle's odom (a recorder); in a
        multi-UAV scenario ``<vehicle>/<node>`` is that vehicle's node, in namespace ns/<vehicle>."""
        ns = namespace.rstrip("/")
        out = []
        for name in self.wait_for_nodes:
            sub, _, node = name.rpartition("/")
            mine = [c for c in crafts if c.vehicle.name == sub] if sub else crafts
            out.append((node, f"{ns}/{sub}" if sub else (ns or "/"), mine))
        return out

    def connected(self, node, crafts: list[SimVehicle], streams: list) -> tuple[bool, bool]:
        """(connected, said ready) as the node's graph shows them now."""
        awaited = self.awaited(node.get_namespace(), crafts)
        subs = {id(c): {(i.node_name, i.node_namespace) for i in node.get_subscriptions_info_by_topic(
            c.pub_odom.topic_name)} for c in crafts}
        # every subscription the graph knows of on our streams is matched (none would miss step 0)
        matched = all(pub.get_subscription_count() >= len(node.get_subscriptions_info_by_topic(pub.topic_name))
                      for pub in streams)
        # an awaited node that reports on /diagnostics must say its own inputs are matched
        reporting = {(i.node_name, i.node_namespace) for i in node.get_publishers_info_by_topic("/diagnostics")}
        said_ready = all(self.node_ready.get(f"{ns.strip('/')}/{n}".lstrip("/")) in ("1", "True")
                         for n, ns, _ in awaited if (n, ns) in reporting)
        commanded = all(c.mav.peer_heard if c.mav is not None else c.sub_cmd.get_publisher_count() >= 1
                        for c in crafts)  # a cmd_vel publisher, or the MAVLink peer's heartbeat
        connected = (all(mine and all((n, ns) in subs[id(c)] for c in mine) for n, ns, mine in awaited)
                     and matched and (not awaited or commanded))
        return connected, said_ready

    def check(self, connected: bool, said_ready: bool, now_s: float, start_delay_s: float) -> tuple[Gate, bool]:
        """The gate's state at ``now_s`` (monotonic; a lost connection starts it over), and whether
        it just gave up waiting for ``ready`` (once: the caller warns, e.g. a QoS-incompatible
        publisher that can never match)."""
        if not connected:
            self._connected_at = self._ready_at = None
            return Gate.WAIT, False
        if self._connected_at is None:
            self._connected_at = now_s
        gave_up = False
        if not said_ready:
            if now_s - self._connected_at < READY_WAIT_S:
                return Gate.WAIT, False
            gave_up, self.gave_up = not self.gave_up, True
        if self._ready_at is None:
            self._ready_at = now_s
        return (Gate.START if now_s - self._ready_at >= start_delay_s else Gate.SETTLE), gave_up
