"""Scenario files, the batched closed loop, and the fast-time runner's CLI and outputs."""
import copy
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from uav_fuzzy_nav.configio import ConfigError, load_yaml, resolve
from uav_fuzzy_nav.guidance import CascadeController
from uav_fuzzy_sim.sim.dynamics import UAVState
from uav_fuzzy_sim.sim.loop import closed_loop_step, start_state
from uav_fuzzy_sim.sim.scenario import load_scenario, scenario_from_mapping, scenario_names

NAMES = ["s1_straight", "s2_zigzag", "s3_aligned_hazard", "s4_local_minimum",
         "s5_slow_uav_intruder", "s6_fast_uav_intruder"]


def test_the_six_paper_scenarios_load_with_expected_outcomes():
    assert scenario_names() == NAMES
    for name in NAMES:
        sc = load_scenario(name)
        assert sc.name == name and sc.expected and sc.paper.startswith("Section 4")
        assert sc.profile.name == "agile"


def test_scenario_errors_name_the_key():
    base = load_yaml(resolve("scenarios", "s1_straight"))
    cases = [(lambda d: d.pop("waypoints"), "waypoints: missing required key"),
             (lambda d: d["obstacles"][0].update(shape="hexagon"), r"obstacles\[0\].shape"),
             (lambda d: d["obstacles"][0].update(size_m=-1), r"obstacles\[0\].size_m: must be > 0"),
             (lambda d: d.update(profile="nope"), "no profiles named 'nope'"),
             (lambda d: d.update(profile_overrides={"vehicle": {"omega_max_deg_s": 0}}), "omega_max_deg_s"),
             (lambda d: d["start"].update(psi=1), r"start: unknown key 'psi'"),
             (lambda d: d.update(waypoints=[[1, "a"]]), r"waypoints\[0\]")]
    for mutate, message in cases:
        d = copy.deepcopy(base)
        mutate(d)
        with pytest.raises(ConfigError, match=message):
            scenario_from_mapping(d, "s1.yaml")


def test_batched_closed_loop_equals_one_at_a_time():
    """Eight vehicles advanced together for 300 steps equal the same eight advanced alone."""
    sc = load_scenario("s3_aligned_hazard")
    ctrl = CascadeController.from_config(sc.profile)
    rng = np.random.default_rng(4)
    b = 8
    uav = UAVState.make(rng.uniform(-2, 8, b), rng.uniform(-6, 6, b), rng.uniform(-0.5, 0.5, b), rng.uniform(1, 2, b))
    batch = start_state(uav, sc.waypoints, 0)
    singles = [start_state(uav.take(i), sc.waypoints, 0) for i in range(b)]
    for _ in range(300):
        batch, _ = closed_loop_step(batch, sc.world, ctrl)
        singles = [closed_loop_step(s, sc.world, ctrl)[0] for s in singles]
    for i, s in enumerate(singles):
        assert s.uav.x_m[0] == batch.uav.x_m[i] and s.uav.y_m[0] == batch.uav.y_m[i]
        assert s.uav.psi_rad[0] == batch.uav.psi_rad[i] and s.mission.active[0] == batch.mission.active[i]
    assert len({round(float(x), 6) for x in batch.uav.x_m}) == b  # they did not all do the same thing


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", *args], capture_output=True,
                          text=True, timeout=300)


def test_runner_writes_metrics_plot_and_summary_and_is_deterministic(tmp_path):
    for out in (tmp_path / "a", tmp_path / "b"):
        proc = run_cli("--scenario", "s5_slow_uav_intruder", "--out", str(out))
        assert proc.returncode == 0, proc.stderr
    m = json.loads((tmp_path / "a" / "s5_slow_uav_intruder" / "metrics.json").read_text())
    keys = {"scenario", "runner", "profile", "sim_time_s", "steps", "wall_time_s", "waypoints_total",
            "waypoints_reached", "waypoints_aborted", "goal_reached", "min_separation_m",
            "separation_violations", "collided", "path_length_m", "resolutions", "mode_switches"}
    assert keys <= set(m) and m["runner"] == "in_process"
    assert all(set(r) == {"t", "obstacle", "direction", "kind"} and r["direction"] in ("cw", "acw") for r in m["resolutions"])
    assert all(set(s) == {"t", "from", "to"} for s in m["mode_switches"])
    m2 = json.loads((tmp_path / "b" / "s5_slow_uav_intruder" / "metrics.json").read_text())
    m.pop("wall_time_s"), m2.pop("wall_time_s")
    assert m == m2
    png = (tmp_path / "a" / "s5_slow_uav_intruder" / "trajectory.png").read_bytes()
    assert png[:4] == b"\x89PNG"
    assert "s5_slow_uav_intruder" in (tmp_path / "a" / "summary.md").read_text()


def test_runner_bad_scenario_or_profile_exits_2(tmp_path):
    proc = run_cli("--scenario", "nope", "--out", str(tmp_path))
    assert proc.returncode == 2 and "no scenarios named 'nope'" in proc.stderr
    proc = run_cli("--scenario", "s1_straight", "--profile", "nope", "--out", str(tmp_path))
    assert proc.returncode == 2 and "no profiles named 'nope'" in proc.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nprofile: agile\nduration_s: -3\nstart: {}\nwaypoints: [[1, 1]]\n")
    proc = run_cli("--scenario", str(bad), "--out", str(tmp_path))
    assert proc.returncode == 2 and "duration_s: must be > 0" in proc.stderr


@pytest.mark.parametrize("kind,text,message", [
    ("profile", "name: t\nvehicle: {omega_max_deg_s: 30.0}\nbogus: 1\n", "bad.yaml: unknown key 'bogus'"),
    ("profile", "vehicle: {omega_max_deg_s: 30.0}\n", "bad.yaml.name: missing required key"),
    ("profile", "name: t\nvehicle: {omega_max_deg_s: fast}\n", "bad.yaml.vehicle.omega_max_deg_s: must be"),
    ("profile", "name: t\nvehicle: {omega_max_deg_s: -5}\n", "bad.yaml.vehicle.omega_max_deg_s: must be > 0"),
    ("scenario", "name: x\nprofile: agile\nduration_s: 10\nstart: {}\nwaypoints: [[1, 1]]\nweather: rain\n",
     "unknown key"),
    ("scenario", "name: x\nprofile: agile\nstart: {}\nwaypoints: [[1, 1]]\n", "duration_s: missing required key"),
    ("scenario", "name: x\nprofile: agile\nduration_s: 10\nstart: {}\nwaypoints: [[1, inf]]\n", "waypoints"),
])
def test_every_config_file_error_exits_2_naming_file_and_key(tmp_path, kind, text, message):
    """Through the command line (run) and through a node (--params-file profile), exit code 2."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    args = ["--scenario", str(bad)] if kind == "scenario" else ["--scenario", "s1_straight", "--profile", str(bad)]
    proc = run_cli(*args, "--out", str(tmp_path))
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "bad.yaml" in proc.stderr, proc.stderr
    if kind == "profile":
        node = subprocess.run([sys.executable, "-m", "uav_fuzzy_nav.controller_node", "--ros-args", "-p",
                               f"profile:={bad}"], capture_output=True, text=True, timeout=60,
                              env=os.environ)
        assert node.returncode == 2 and message in node.stderr, node.stderr[-800:]


def test_the_detector_and_controller_files_agree_on_every_shared_value(tmp_path):
    """One value per shared parameter: the shipped files agree; a differing one is refused at
    bringup naming both files and the key."""
    from uav_fuzzy_nav.configio import ConfigError, params_file
    from uav_fuzzy_sim.graph.bringup import check_shared_parameters
    files = {n: params_file(n) for n in ("conflict_detector", "fuzzy_controller")}
    check_shared_parameters(files)
    text = files["fuzzy_controller"].read_text().replace("intruder_timeout_s: 1.0", "intruder_timeout_s: 2.0")
    assert "intruder_timeout_s: 2.0" in text
    (tmp_path / "fuzzy_controller.yaml").write_text(text)
    with pytest.raises(ConfigError, match="intruder_timeout_s: 1.0 and 2.0 differ"):
        check_shared_parameters({**files, "fuzzy_controller": tmp_path / "fuzzy_controller.yaml"})


@pytest.mark.parametrize("module", ["uav_fuzzy_sim.bringup", "uav_fuzzy_sim.replay", "uav_fuzzy_sim.campaign"])
def test_a_graph_command_given_an_unmappable_domain_id_exits_2_naming_it(tmp_path, module):
    """Fast DDS would end every node of the graph with status 1 and no word (ros/domain.py)."""
    args = {"uav_fuzzy_sim.bringup": ["--scenario", "s1_straight", "--out", str(tmp_path)],
            "uav_fuzzy_sim.replay": [str(tmp_path)], "uav_fuzzy_sim.campaign": ["--out", str(tmp_path)]}[module]
    proc = subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "ROS_DOMAIN_ID": "235"})
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-1000:])
    assert "ROS_DOMAIN_ID=235 is outside 0-232" in proc.stderr, proc.stderr[-1000:]


def test_fast_time_sees_altitude_an_aircraft_100_m_above_changes_nothing_one_at_our_level_does():
    """The in-process runner applies the detector's vertical test when an intruder is off the
    own-ship's altitude (which it holds): scenario 5 with an aircraft crossing over the UAV 100 m
    up flies exactly as scenario 5, and its separation is the 3-D one; the same aircraft at our
    altitude is a second encounter, and the path changes."""
    from uav_fuzzy_sim.evaluation.metrics import level_with_own_ship, relative_altitudes
    from uav_fuzzy_sim.evaluation.run import run_scenario

    base = load_yaml(resolve("scenarios", "s5_slow_uav_intruder"))
    plain = scenario_from_mapping(base, "s5")
    assert level_with_own_ship(plain) and relative_altitudes(plain, 3.0) is None

    def with_aircraft(altitude_m: float):
        d = copy.deepcopy(base)
        d["intruders"].append({"name": "other", "position": [10.0, 7.0], "velocity": [-1.5, 0.0], "radius_m": 0.5,
                               "altitude_m": altitude_m})
        return scenario_from_mapping(d, "s5_other")

    m0, t0 = run_scenario(plain)
    above = with_aircraft(100.0)
    dz, dvz = relative_altitudes(above, 2.0)
    assert dz.tolist() == [[0.0, 100.0]] and dvz.tolist() == [[0.0, 0.0]]
    m1, t1 = run_scenario(above)
    assert np.array_equal(t0.xy, t1.xy)
    assert [r["obstacle"] for r in m1["resolutions"]] == [r["obstacle"] for r in m0["resolutions"]]
    assert m1["min_separation_m"] == m0["min_separation_m"]  # the one 100 m up is never the nearest
    m2, t2 = run_scenario(with_aircraft(0.0))
    n = min(len(t0.xy), len(t2.xy))
    assert np.abs(t2.xy[:n] - t0.xy[:n]).max() > 0.1  # at our level it is a second encounter
