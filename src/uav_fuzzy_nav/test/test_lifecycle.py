"""Managed nodes driven by an external supervisor: a plain rclpy client calls the standard
lifecycle services (lifecycle_msgs/srv/ChangeState, GetState) of the controller, started as a
separate process with ``autostart:=false``, and checks what each state means on the wire."""
import os
import subprocess
import sys
import time

import pytest  # noqa: E402
import rclpy  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from lifecycle_msgs.msg import State, Transition  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from uav_fuzzy_nav.ros.lifecycle_client import lifecycle_change, lifecycle_state  # noqa: E402

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def client(lifecycle_client):
    return lifecycle_client


def _start(ns: str, *params: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "uav_fuzzy_nav.controller_node", "--ros-args", "-r", f"__ns:={ns}",
           "-p", "autostart:=false"]
    for p in params:
        cmd += ["-p", p]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _state(node, ns):
    return lifecycle_state(node, f"{ns}/fuzzy_controller")


def _change(node, ns, transition):
    return lifecycle_change(node, f"{ns}/fuzzy_controller", transition)


def _commands_within(node, box, seconds):
    n0 = len(box)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    return len(box) - n0


def test_a_plain_client_drives_every_transition(client):
    ns = f"/lc_{os.getpid()}"
    proc = _start(ns)
    cmds, modes = [], []
    client.create_subscription(Twist, f"{ns}/cmd_vel", cmds.append, 10)
    client.create_subscription(String, f"{ns}/nav_mode", lambda m: modes.append(m.data), LATCHED)
    try:
        assert _state(client, ns) == State.PRIMARY_STATE_UNCONFIGURED
        assert _commands_within(client, cmds, 1.0) == 0  # unconfigured: nothing on the wire

        assert _change(client, ns, Transition.TRANSITION_CONFIGURE)
        assert _state(client, ns) == State.PRIMARY_STATE_INACTIVE
        assert _commands_within(client, cmds, 1.0) == 0  # inactive: configured, silent

        assert _change(client, ns, Transition.TRANSITION_ACTIVATE)
        assert _state(client, ns) == State.PRIMARY_STATE_ACTIVE
        assert _commands_within(client, cmds, 1.5) >= 5  # active: the steady WAITING commands
        assert "WAITING" in modes

        assert _change(client, ns, Transition.TRANSITION_DEACTIVATE)
        assert _state(client, ns) == State.PRIMARY_STATE_INACTIVE
        _commands_within(client, cmds, 0.3)  # what was in flight
        assert _commands_within(client, cmds, 1.0) == 0

        assert _change(client, ns, Transition.TRANSITION_CLEANUP)
        assert _state(client, ns) == State.PRIMARY_STATE_UNCONFIGURED
        assert _change(client, ns, Transition.TRANSITION_CONFIGURE)  # configured again: parameters re-read
        assert _change(client, ns, Transition.TRANSITION_ACTIVATE)
        assert _commands_within(client, cmds, 1.5) >= 5

        assert _change(client, ns, Transition.TRANSITION_DEACTIVATE)
        assert _change(client, ns, Transition.TRANSITION_INACTIVE_SHUTDOWN)
        assert proc.wait(timeout=10) == 0  # finalized: the process ends by itself, exit 0
    finally:
        if proc.poll() is None:
            proc.kill()
        out = proc.communicate(timeout=10)[0]
    assert "Traceback" not in out, out


def test_a_transition_the_state_does_not_have_is_refused_and_the_node_lives_on(client):
    """A supervisor's mistake is an answer, not a crash: ``activate`` while unconfigured,
    ``configure`` twice and an id no state has are each refused (success false, the state kept),
    as rclcpp's lifecycle nodes answer. (rclpy 7.1.6 raises out of the service callback there,
    which ends the process with exit code 1.)"""
    ns = f"/lc_wrong_{os.getpid()}"
    proc = _start(ns)
    try:
        assert _state(client, ns) == State.PRIMARY_STATE_UNCONFIGURED
        assert not _change(client, ns, Transition.TRANSITION_ACTIVATE)
        assert _state(client, ns) == State.PRIMARY_STATE_UNCONFIGURED
        assert _change(client, ns, Transition.TRANSITION_CONFIGURE)
        assert not _change(client, ns, Transition.TRANSITION_CONFIGURE)
        assert not _change(client, ns, 250)
        assert _state(client, ns) == State.PRIMARY_STATE_INACTIVE
        assert proc.poll() is None
        assert _change(client, ns, Transition.TRANSITION_ACTIVATE)  # and it still works
        assert _state(client, ns) == State.PRIMARY_STATE_ACTIVE
        assert _change(client, ns, Transition.TRANSITION_DEACTIVATE)
        assert _change(client, ns, Transition.TRANSITION_INACTIVE_SHUTDOWN)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        out = proc.communicate(timeout=10)[0]
    assert "Traceback" not in out, out
    assert out.count("refused") == 3, out


def test_a_bad_parameter_fails_configure_and_the_node_stays_unconfigured(client):
    ns = f"/lc_bad_{os.getpid()}"
    proc = _start(ns, "profile:=no_such_profile")
    try:
        assert _state(client, ns) == State.PRIMARY_STATE_UNCONFIGURED
        assert not _change(client, ns, Transition.TRANSITION_CONFIGURE)
        assert _state(client, ns) == State.PRIMARY_STATE_UNCONFIGURED
        assert proc.poll() is None  # alive, waiting for a supervisor to fix it or shut it down
        assert _change(client, ns, Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        out = proc.communicate(timeout=10)[0]
    assert "configure failed" in out and "no_such_profile" in out, out


def test_autostart_with_a_bad_parameter_exits_2_naming_it():
    proc = subprocess.run([sys.executable, "-m", "uav_fuzzy_nav.controller_node", "--ros-args", "-r",
                           f"__ns:=/lc_auto_{os.getpid()}", "-p", "profile:=no_such_profile"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "no_such_profile" in proc.stderr, proc.stderr


def test_an_invalid_topic_name_fails_configure_and_autostart_exits_2():
    """Not a silent unconfigured node: an invalid topic name fails configure with the reason and
    the process exits 2 (autostart)."""
    proc = subprocess.run([sys.executable, "-m", "uav_fuzzy_nav.detector_node", "--ros-args", "-r",
                           f"__ns:=/lc_topic_{os.getpid()}", "-p", "intruder_topics:=['bad topic']"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "intruder_topics: 'bad topic' is not a valid topic name" in proc.stderr, \
        proc.stderr


def test_deactivate_and_activate_keep_the_mission_progress():
    """Re-activation receives the latched mission again: the same waypoints must not restart it."""
    import numpy as np
    from nav_msgs.msg import Path

    from uav_fuzzy_nav.controller_node import FuzzyController
    from uav_fuzzy_nav.ros import convert
    rclpy.init()
    try:
        ctl = FuzzyController().started()
        wps = np.array([[10.0, 0.0], [20.0, 0.0], [30.0, 0.0]])
        msg: Path = convert.path(convert.ns_to_stamp(0), wps)
        ctl._on_mission(msg)
        ctl.mission.active[:] = 2  # two waypoints reached
        ctl.trigger_deactivate()
        ctl.trigger_activate()
        ctl._on_mission(msg)  # what the new transient-local subscription receives
        assert int(ctl.mission.active[0]) == 2
        ctl._on_mission(convert.path(convert.ns_to_stamp(0), wps[::-1]))  # a new mission does restart
        assert int(ctl.mission.active[0]) == 0
        ctl.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_a_bug_in_a_transition_is_logged_and_start_raises_it():
    """An exception that is no configuration error (a bug) fails the transition with its traceback
    logged, releases what the transition created, and ``start()`` raises it (the process ends)."""
    from std_msgs.msg import String as Str

    from uav_fuzzy_nav.ros.managed import ManagedNode

    class Broken(ManagedNode):
        def configure(self):
            self.pub = self.create_publisher(Str, "broken_out", 10)

        def activate(self):
            self.create_subscription(Str, "broken_in", lambda m: None, 10)
            raise RuntimeError("a bug in activate")

    rclpy.init()
    try:
        node = Broken("broken_node")
        with pytest.raises(RuntimeError, match="a bug in activate"):
            node.start()
        assert not [s for s in node.subscriptions if s.topic_name.endswith("broken_in")]
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
