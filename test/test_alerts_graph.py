"""Alert levels as a user sees them: ``python -m uav_fuzzy_sim.bringup ... --clock realtime``
(three node processes over DDS) and a foreign rclpy node that decodes ``conflicts`` with plain
numpy from the PointCloud2's own field list (no decoder of ours) and reads ``/diagnostics``.

The encounter: the UAV flies east to a waypoint, then turns north toward the next one; an
intruder crossing from the north-west is first a near miss (d_c between d_m and 2 d_m:
PREVENTIVE) and, once the UAV has turned, a conflict (CORRECTIVE, then WARNING); the cascade
resolves it, the intruder passes at about d_m and is still in view when the alert is over.
"""
import csv
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from procs import alive, children

DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # leased for this pytest process (uav_fuzzy_nav.testing)
R_A = 1.7
pytestmark = pytest.mark.realtime
SCENARIO = {
    "name": "t_alert_turn", "profile": "agile", "duration_s": 40.0,
    "description": "east to a waypoint, then north; an intruder crossing from the north-west",
    "start": {"x_m": -8.0, "y_m": 0.0, "psi_deg": 0.0, "v_m_s": 2.0},
    "waypoints": [[0.0, 0.0], [0.0, 30.0]],
    # first in view about 3 s into the run (our subscriber is matched by then)
    "intruders": [{"name": "intruder_1", "position": [-3.0, 11.5], "velocity": [1.0, -0.5], "radius_m": 0.5}],
}
NONE, PREVENTIVE, CORRECTIVE, WARNING = 0, 1, 2, 3


@pytest.fixture
def foreign_node(foreign_rclpy):
    """A plain rclpy node in its own context, in this test's domain."""
    return foreign_rclpy("foreign_alert_listener", DOMAIN)


def cloud_rows(msg) -> dict[str, np.ndarray]:
    """Every field of a PointCloud2 by name, from its own field list (FLOAT32 / FLOAT64 only here)."""
    kinds = {7: "<f4", 8: "<f8"}
    dtype = np.dtype({"names": [f.name for f in msg.fields], "formats": [kinds[f.datatype] for f in msg.fields],
                      "offsets": [f.offset for f in msg.fields], "itemsize": msg.point_step})
    arr = np.frombuffer(bytes(msg.data), dtype=dtype, count=msg.width * msg.height)
    return {name: arr[name].astype(float) for name in dtype.names}


def test_alerts_rise_hold_and_clear_through_the_real_graph(foreign_node, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2
    node, executor = foreign_node
    conflicts, statuses = [], []
    deep = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(PointCloud2, "conflicts", lambda m: conflicts.append(
        (m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, cloud_rows(m))), deep)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: statuses.extend(
        (ord(s.level) if isinstance(s.level, bytes) else int(s.level), s.message,
         {kv.key: kv.value for kv in s.values}) for s in m.status
        if s.name.endswith("conflict_detector")), deep)
    scenario = tmp_path / "t_alert_turn.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO, sort_keys=False))
    out = tmp_path / "out"
    log = open(tmp_path / "bringup.log", "w")  # noqa: SIM115 - closed below; a file, not a pipe nobody reads
    proc = subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", str(scenario),
                             "--clock", "realtime", "--out", str(out), "--timeout-s", "120"],
                            stdout=log, stderr=subprocess.STDOUT,
                            env={**os.environ, "ROS_DOMAIN_ID": str(DOMAIN),
                                 "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    kids: set[int] = set()
    try:
        deadline, looked = time.monotonic() + 180, 0.0
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() - looked > 1.0:  # bringup's node processes, to check none is left
                kids, looked = kids | set(children(proc.pid)), time.monotonic()
        for _ in range(20):  # what is still queued
            executor.spin_once(timeout_sec=0.05)
    finally:
        if proc.poll() is None:
            proc.terminate()  # bringup stops its nodes on SIGTERM
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        log.close()
    err = (tmp_path / "bringup.log").read_text()
    assert proc.returncode == 0, err[-3000:]
    assert len(kids) >= 3 and not any(alive(k) for k in kids), "a node process was left behind"
    run = out / "t_alert_turn"
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["runner"] == "ros_graph" and metrics["clock"] == "realtime"
    assert metrics["goal_reached"] and not metrics["collided"] and metrics["min_separation_m"] > R_A

    # the intruder's rows, one per conflicts message, in stamp order
    conflicts.sort(key=lambda c: c[0])
    rows = [(ns, {k: v[r["kind"] == 1] for k, v in r.items()}) for ns, r in conflicts]
    seen = [(ns, r) for ns, r in rows if len(r["kind"])]
    assert seen, "no intruder row ever received"
    assert conflicts[0][0] < seen[0][0] - 1e9, "our subscriber joined after the intruder came into view"
    assert all(len(r["kind"]) == 1 for _, r in seen) and len({float(r["track"][0]) for _, r in seen}) == 1
    t = np.array([ns for ns, _ in seen]) / 1e9
    alert, conflict = (np.array([r[k][0] for _, r in seen]) for k in ("alert", "conflict"))
    tau, d_c = (np.array([r[k][0] for _, r in seen]) for k in ("tau", "d_c"))
    assert set(np.unique(alert)) <= {0, 1, 2, 3}
    static = [r["alert"][r["kind"] == 0] for _, r in conflicts]
    assert all((a == 0).all() for a in static)

    # rises through PREVENTIVE before CORRECTIVE as the intruder approaches (d_c shrinking as the UAV turns)
    first = np.flatnonzero(alert > NONE)[0]
    assert alert[0] == NONE and alert[first] == PREVENTIVE, alert[: first + 5]
    assert (alert >= CORRECTIVE).any() and np.flatnonzero(alert >= CORRECTIVE)[0] > first
    assert alert.max() == WARNING
    # shown >= raw: every eq. 10 conflict on the wire is at least CORRECTIVE
    assert (alert[conflict == 1] >= CORRECTIVE).all()
    # never lowered while the encounter lasts (up to the closest approach, tau < 0 on the wire) ...
    cpa = np.flatnonzero(tau < 0)[0]
    assert (np.diff(alert[: cpa + 1]) >= 0).all(), alert[: cpa + 1]
    # ... although the raw conflict comes and goes (the cascade engages more than once): hysteresis
    held = (alert[:cpa] >= CORRECTIVE) & (conflict[:cpa] == 0)
    assert held.sum() >= 5, (conflict[:cpa], alert[:cpa])
    # after it: lowered step by step, NONE while the intruder is still in view, NONE to the end
    after = alert[cpa:]
    assert (np.diff(after) <= 0).all() and after[-1] == NONE
    cleared = cpa + np.flatnonzero(after == NONE)[0]
    assert t[-1] - t[cleared] >= 0.5, "the alert cleared only as the intruder left the view"
    assert t[cleared] - t[cpa] >= 1.0  # the hold after the last step inside a level

    # the sim's ground truth: the closest approach happened while the alert was at least CORRECTIVE
    with open(run / "truth.csv") as f:
        truth = list(csv.DictReader(f))
    sep = np.array([float(r["sep:intruder_1"]) for r in truth])
    t_min = float(truth[int(np.argmin(sep))]["t_s"])
    k = int(np.argmin(np.abs(t - t_min)))
    assert abs(t[k] - t_min) < 0.2 and alert[k] >= CORRECTIVE, (t_min, t[k], alert[k])

    # /diagnostics: WARN with the level and track while CORRECTIVE or above; NONE at the end; counts
    assert statuses, "no /diagnostics from the detector"
    track = str(int(seen[0][1]["track"][0]))
    alerting = [s for s in statuses if int(s[2]["alert_level"]) >= CORRECTIVE]
    assert alerting and all(level >= 1 for level, _, _ in alerting)  # WARN (or a fault's ERROR)
    assert all(s[2]["alert_track"] == track and f"on track {track}" in s[1] for s in alerting)
    assert {s[2]["alert"] for s in alerting} == {"CORRECTIVE", "WARNING"}
    level, message, last = statuses[-1]
    assert last["alert"] == "NONE" and last["alert_level"] == "0" and last["alert_track"] == "-1"
    assert int(last["alerts_preventive"]) >= 1 and int(last["alerts_corrective"]) >= 1
    assert int(last["alerts_warning"]) >= 1 and "alert" not in message
