"""The core imports no ROS: every algorithm module runs without rclpy or message packages."""
import subprocess
import sys

CORE = ["uav_fuzzy_nav.configio", "uav_fuzzy_nav.fuzzy", "uav_fuzzy_nav.fuzzy.fll", "uav_fuzzy_nav.conflict",
        "uav_fuzzy_nav.perception", "uav_fuzzy_nav.guidance", "uav_fuzzy_nav.mission", "uav_fuzzy_nav.profile",
        "uav_fuzzy_nav.fis", "uav_fuzzy_sim.dynamics", "uav_fuzzy_sim.world", "uav_fuzzy_sim.scenario",
        "uav_fuzzy_sim.loop", "uav_fuzzy_sim.run", "uav_fuzzy_sim.plots", "uav_fuzzy_nav.bands",
        "uav_fuzzy_nav.traffic", "uav_fuzzy_nav.traffic.adsb_vehicle", "uav_fuzzy_nav.traffic.link",
        "uav_fuzzy_nav.bridges.ardupilot"]


def test_core_modules_import_no_ros():
    code = ("import sys\n" + "".join(f"import {m}\n" for m in CORE)
            + "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
              "('rclpy', 'std_msgs', 'geometry_msgs', 'nav_msgs', 'sensor_msgs', 'rosgraph_msgs'))\n"
              "assert not bad, bad\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
