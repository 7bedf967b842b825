"""The graph as a ROS user embeds it: our two packages vendored alone into an empty workspace,
and the graph under a namespace, with REP 105 ``odom`` odometry and namespaced frames, its
parameters (``/**`` keys) read back by a plain client."""
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest  # noqa: E402
import rclpy  # noqa: E402
import yaml  # noqa: E402
from rcl_interfaces.srv import GetParameters  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from uav_fuzzy_nav.profile import profile_to_mapping  # noqa: E402
from uav_fuzzy_nav.ros import qos  # noqa: E402
from uav_fuzzy_sim.graph.supervisor import Graph  # noqa: E402
from uav_fuzzy_sim.sim.scenario import load_scenario  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _get_params(node, fqn: str, names: list[str]):
    cli = node.create_client(GetParameters, f"{fqn}/get_parameters")
    try:
        assert cli.wait_for_service(timeout_sec=30.0), f"{fqn}/get_parameters never came up"
        future = cli.call_async(GetParameters.Request(names=names))
        rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
        assert future.done()
        return [v for v in future.result().values]
    finally:
        node.destroy_client(cli)


def test_namespaced_graph_with_odom_frames_reads_its_params_and_completes(tmp_path):
    """``/**/node`` keys apply under the namespace (use_sim_time true, our rate_hz); the sim
    publishes in ``odom`` with ``uavx/base_link`` and the detector and controller, told only
    ``base_frame``, fly the mission in it; the conflicts come out in ``odom``."""
    sc = load_scenario("s6_fast_uav_intruder")
    prof = tmp_path / "profile.yaml"
    prof.write_text(yaml.safe_dump(profile_to_mapping(sc.profile), sort_keys=False))
    (tmp_path / "logs").mkdir()
    base = ["-p", "base_frame:=uavx/base_link"]
    graph = Graph("s6_fast_uav_intruder", prof, "lockstep", "uavx", tmp_path / "logs",
                  extra={"uav_sim": base + ["-p", "map_frame:=odom"], "conflict_detector": base,
                         "fuzzy_controller": base})
    rclpy.init()
    node = rclpy.create_node("ns_probe", namespace="/uavx")
    modes, frames = [], set()
    node.create_subscription(String, "nav_mode", lambda m: modes.append(m.data), qos.LATCHED)
    node.create_subscription(PointCloud2, "conflicts", lambda m: frames.add(m.header.frame_id), qos.SENSOR_IN)
    try:
        values = _get_params(node, "/uavx/fuzzy_controller", ["use_sim_time", "rate_hz", "odom_frame", "base_frame"])
        assert values[0].bool_value is True  # from the params file, keyed /**/fuzzy_controller
        assert values[1].double_value == 20.0
        assert (values[2].string_value, values[3].string_value) == ("odom", "uavx/base_link")
        assert _get_params(node, "/uavx/conflict_detector", ["use_sim_time"])[0].bool_value is True
        deadline = time.monotonic() + 120.0
        while "DONE" not in modes and time.monotonic() < deadline and graph.dead() is None:
            rclpy.spin_once(node, timeout_sec=0.05)
        assert graph.dead() is None, graph.dead()
        assert "DONE" in modes and "FAILSAFE" not in modes, modes
        assert frames == {"odom"}, frames
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        pids = [p.pid for p in graph.procs.values()]
        codes = graph.stop()
    assert all(code == 0 for code in codes.values()), codes
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def _clean_env(venv_bin: Path) -> dict[str, str]:
    """The environment of a shell that has sourced nothing of this repository's workspace."""
    keep = {k: v for k, v in os.environ.items() if k in ("HOME", "LANG", "TMPDIR", "ROS_DOMAIN_ID",
                                                            "ROS_AUTOMATIC_DISCOVERY_RANGE", "NUMBA_CACHE_DIR")}
    keep["PATH"] = f"{venv_bin}:/usr/local/bin:/usr/bin:/bin"
    return keep


def test_the_two_packages_vendored_alone_into_an_empty_workspace_build_and_run(tmp_path):
    """Copy only ``src/uav_fuzzy_nav`` and ``src/uav_fuzzy_sim``, ``colcon build`` (no symlinks),
    and run one scenario through the graph: configuration comes from the new workspace's share
    directories through the ament index."""
    ws = tmp_path / "ws"
    for pkg in ("uav_fuzzy_nav", "uav_fuzzy_sim"):
        shutil.copytree(REPO / "src" / pkg, ws / "src" / pkg, symlinks=False,
                        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    venv_bin = Path(sys.executable).parent
    env = _clean_env(venv_bin)
    build = subprocess.run(["colcon", "build", "--event-handlers", "console_cohesion-", "summary-"], cwd=ws, env=env,
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr

    def sh(script: str, timeout: float) -> subprocess.CompletedProcess:
        return subprocess.run(["bash", "-c", f"source install/setup.bash && {script}"], cwd=ws, env=env,
                              capture_output=True, text=True, timeout=timeout)

    where = sh("python -c 'import uav_fuzzy_nav, uav_fuzzy_sim.scenario as s; from uav_fuzzy_nav.configio import "
               "kind_dir, params_file; print(uav_fuzzy_nav.__file__); print(kind_dir(\"profiles\")); "
               "print(s.kind_dir(\"scenarios\")); print(params_file(\"uav_sim\"))'", 120)
    assert where.returncode == 0, where.stderr
    lines = where.stdout.split()
    assert all(line.startswith(str(ws / "install")) for line in lines), lines  # nothing from this repository
    assert "share/uav_fuzzy_nav/config/profiles" in lines[1] and "share/uav_fuzzy_sim/config/scenarios" in lines[2]
    run = sh(f"python -m uav_fuzzy_sim.compiled && python -m uav_fuzzy_sim.bringup --scenario s6_fast_uav_intruder "
             f"--out {tmp_path / 'out'}", 600)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "s6_fast_uav_intruder: goal=True" in run.stdout and "collided=False" in run.stdout, run.stdout


def test_bringup_names_a_node_that_refuses_to_configure(tmp_path):
    """A bad value in a node's params file fails that node's configure transition: bringup stops
    the graph, exits 1 naming the node and the parameter, and leaves no process behind."""
    cfg = tmp_path / "config"
    shutil.copytree(REPO / "config", cfg, symlinks=False)  # UAV_FUZZY_NAV_CONFIG: both packages' folders
    path = cfg / "params" / "conflict_detector.yaml"
    path.write_text(path.read_text().replace("markers_period_s: 0.1", "markers_period_s: -1.0"))
    env = {**os.environ, "UAV_FUZZY_NAV_CONFIG": str(cfg)}
    proc = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", "s1_straight",
                           "--out", str(tmp_path / "out")], env=env, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "conflict_detector refused to configure" in proc.stderr and "markers_period_s" in proc.stderr, proc.stderr
    left = subprocess.run(["pgrep", "-f", f"truth_file:={tmp_path}"], capture_output=True, text=True).stdout
    assert not left.strip(), left
