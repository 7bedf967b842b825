"""Composition: ``python -m uav_fuzzy_nav.container`` runs several of our nodes in one process.
Each keeps its own name, namespace, arguments and lifecycle, which a plain rclpy supervisor
drives node by node; the process ends when every node has been shut down, or on SIGINT."""
import os
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from geometry_msgs.msg import Twist
from lifecycle_msgs.msg import State, Transition

from uav_fuzzy_nav.container import UsageError, parse
from uav_fuzzy_nav.ros.lifecycle_client import lifecycle_change, lifecycle_state

CONTAINER = [sys.executable, "-m", "uav_fuzzy_nav.container"]


def test_the_command_line_is_split_into_one_group_per_node():
    assert parse(["--node", "a.b", "--ros-args", "-r", "__ns:=/x", "--node", "c"]) == [
        ("a.b", ["--ros-args", "-r", "__ns:=/x"]), ("c", [])]
    for argv, words in (([], "no --node"), (["a.b"], "expected --node"), (["--node"], "module"),
                        (["--node", "--ros-args"], "module name"), (["--node", "a", "-p", "x:=1"], "--ros-args")):
        with pytest.raises(UsageError, match=words):
            parse(argv)


@pytest.mark.parametrize("argv,words", [([], "no --node given"), (["--node", "no_such.module"], "cannot import"),
                                        (["--node", "uav_fuzzy_nav.wire"], "not a node module")])
def test_a_bad_command_line_exits_2_naming_what_is_wrong(argv, words):
    r = subprocess.run(CONTAINER + argv, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and words in r.stderr and "usage:" in r.stderr, r.stderr


def test_help_exits_0_with_the_usage():
    r = subprocess.run(CONTAINER + ["--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.startswith("usage:") and "--node MODULE" in r.stdout, r.stdout


def test_two_nodes_in_one_process_keep_their_own_namespace_and_lifecycle(lifecycle_client):
    client = lifecycle_client
    a, b = f"/ca_{os.getpid()}", f"/cb_{os.getpid()}"
    proc = subprocess.Popen(CONTAINER + [
        "--node", "uav_fuzzy_nav.detector_node", "--ros-args", "-r", f"__ns:={a}", "-p", "autostart:=false",
        "--node", "uav_fuzzy_nav.controller_node", "--ros-args", "-r", f"__ns:={b}", "-p", "autostart:=false"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    det, ctl = f"{a}/conflict_detector", f"{b}/fuzzy_controller"
    cmds = []
    client.create_subscription(Twist, f"{b}/cmd_vel", cmds.append, 10)
    try:
        assert lifecycle_state(client, det) == State.PRIMARY_STATE_UNCONFIGURED == lifecycle_state(client, ctl)
        # the node names travel on their own discovery topic (ros_discovery_info): they can reach
        # the graph after the services answered (seen on a loaded fresh clone), so wait for them
        end = time.monotonic() + 10.0
        while not {("conflict_detector", a), ("fuzzy_controller", b)} <= set(
                names := client.get_node_names_and_namespaces()) and time.monotonic() < end:
            rclpy.spin_once(client, timeout_sec=0.1)
        assert ("conflict_detector", a) in names and ("fuzzy_controller", b) in names, names
        assert lifecycle_change(client, det, Transition.TRANSITION_CONFIGURE)  # one node moves, the other does not
        assert lifecycle_state(client, det) == State.PRIMARY_STATE_INACTIVE
        assert lifecycle_state(client, ctl) == State.PRIMARY_STATE_UNCONFIGURED
        assert lifecycle_change(client, det, Transition.TRANSITION_ACTIVATE)
        assert lifecycle_change(client, ctl, Transition.TRANSITION_CONFIGURE) and lifecycle_change(client, ctl, Transition.TRANSITION_ACTIVATE)
        end = time.monotonic() + 3.0
        while time.monotonic() < end and len(cmds) < 5:  # the active controller's steady WAITING commands
            rclpy.spin_once(client, timeout_sec=0.05)
        assert len(cmds) >= 5
        assert lifecycle_change(client, det, Transition.TRANSITION_DEACTIVATE)
        assert lifecycle_change(client, det, Transition.TRANSITION_INACTIVE_SHUTDOWN)
        time.sleep(0.5)
        assert proc.poll() is None  # one node finalized: the process serves the other
        assert lifecycle_change(client, ctl, Transition.TRANSITION_DEACTIVATE)
        assert lifecycle_change(client, ctl, Transition.TRANSITION_INACTIVE_SHUTDOWN)
        assert proc.wait(timeout=10) == 0  # every node finalized: the process ends by itself, exit 0
    finally:
        if proc.poll() is None:
            proc.kill()
        out = proc.communicate(timeout=10)[0]
    assert "Traceback" not in out, out
    assert f"[{a[1:]}.conflict_detector]" in out and f"[{b[1:]}.fuzzy_controller]" in out, out  # each logs as itself


def test_sigint_stops_a_container_of_started_nodes_with_exit_0():
    ns = f"/cs_{os.getpid()}"
    proc = subprocess.Popen(CONTAINER + ["--node", "uav_fuzzy_nav.detector_node", "--ros-args", "-r", f"__ns:={ns}",
                                         "--node", "uav_fuzzy_nav.controller_node", "--ros-args", "-r", f"__ns:={ns}"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and sum("]: active" in ln for ln in lines) < 2:  # both autostarted
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
    assert sum("]: active" in ln for ln in lines) == 2, lines
    proc.send_signal(signal.SIGINT)
    out = proc.communicate(timeout=10)[0]
    assert proc.returncode == 0, "".join(lines) + out
    assert "Traceback" not in out, out
