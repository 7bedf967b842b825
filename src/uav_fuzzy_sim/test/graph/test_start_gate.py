"""The sim's start gate as a pure state machine: connection, the awaited nodes' ``ready``, the
give-up after READY_WAIT_S and the start delay."""
from types import SimpleNamespace

from uav_fuzzy_sim.graph.start_gate import READY_WAIT_S, Gate, StartGate


def test_the_gate_waits_for_ready_then_the_start_delay():
    g = StartGate(("conflict_detector",))
    assert g.check(False, False, 0.0, 2.0) == (Gate.WAIT, False)
    assert g.check(True, False, 1.0, 2.0) == (Gate.WAIT, False)  # connected, not yet ready
    assert g.check(True, True, 1.5, 2.0) == (Gate.SETTLE, False)  # ready: the delay runs from here
    assert g.check(True, True, 3.4, 2.0) == (Gate.SETTLE, False)
    assert g.check(True, True, 3.5, 2.0) == (Gate.START, False)


def test_a_lost_connection_starts_the_gate_over():
    g = StartGate(())
    assert g.check(True, True, 0.0, 1.0)[0] is Gate.SETTLE
    assert g.check(False, True, 0.5, 1.0)[0] is Gate.WAIT
    assert g.check(True, True, 1.2, 1.0)[0] is Gate.SETTLE  # not START: the delay restarted at 1.2
    assert g.check(True, True, 2.2, 1.0)[0] is Gate.START


def test_the_gate_gives_up_on_ready_once_after_the_wait():
    g = StartGate(("fuzzy_controller",))
    assert g.check(True, False, 0.0, 0.0) == (Gate.WAIT, False)
    assert g.check(True, False, READY_WAIT_S - 0.01, 0.0) == (Gate.WAIT, False)
    assert g.check(True, False, READY_WAIT_S, 0.0) == (Gate.START, True)  # says so once
    assert g.check(True, False, READY_WAIT_S + 1, 0.0) == (Gate.START, False)


def test_ready_is_read_from_diagnostics_and_awaited_names_resolve_per_vehicle():
    g = StartGate(("recorder", "uav1/conflict_detector"))
    kv = SimpleNamespace(key="ready", value="True")
    g.on_diagnostics(SimpleNamespace(status=[SimpleNamespace(name="ns/uav1/conflict_detector", values=[kv])]))
    assert g.node_ready == {"ns/uav1/conflict_detector": "True"}
    a, b = (SimpleNamespace(vehicle=SimpleNamespace(name=n)) for n in ("uav1", "uav2"))
    got = g.awaited("/ns", [a, b])
    assert [(n, ns, [c.vehicle.name for c in cs]) for n, ns, cs in got] == [
        ("recorder", "/ns", ["uav1", "uav2"]), ("conflict_detector", "/ns/uav1", ["uav1"])]
