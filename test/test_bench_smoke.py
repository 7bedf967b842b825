"""`make bench` keeps working: its smoke size runs every row (no timing assertions)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench" / "run_bench.py"


@pytest.mark.after_realtime  # rows 7 and 9 run the graph in real time
def test_bench_smoke_writes_every_row(tmp_path, lease_domain):
    out = tmp_path / "bench.json"
    env = {**os.environ, "ROS_DOMAIN_ID": str(lease_domain()), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    proc = subprocess.run([sys.executable, str(BENCH), "--smoke", "--out", str(out)], capture_output=True,
                          text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.read_text())
    assert sorted({r["row"] for r in report["rows"]}) == [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]
    for r in report["rows"]:
        if r["row"] in (1, 2):
            assert r["value_us"] > 0 and all(v > 0 for v in r["ratios"].values())
        if r["row"] == 3:
            assert r["value"] <= 1e-3
        if r["row"] == 5:
            assert all(p["compiled_equals_reference"] for p in r["points"])
        if r["row"] == 10:  # the montecarlo command ran at both sizes and reported p_los
            assert all(p["exit_code"] == 0 and p["p_los_fuzzy"] is not None for p in r["points"])
        if r["row"] == 12:  # the command ran on a CLI cluster and on the pool, with the same results
            assert all(p["identical"] and p["cluster_s"] > 0 and p["tasks_rerun"] == 0 for p in r["points"])
        if r["row"] in (6, 7):  # both graphs ran, produced steps and commands, and stopped cleanly
            assert all(c == 0 for codes in r["exit_codes"].values() for c in codes.values()), (
                r["exit_codes"], r.get("unclean_logs"))
        if r["row"] == 6:
            assert r["ours"]["steps"] > 0 and r["reference"]["steps"] > 0
        if r["row"] == 7:
            assert "p50_ms" in r["ours"] and "p50_ms" in r["reference"]
        if r["row"] == 9:
            assert set(r["nodes"]) >= {"uav_sim", "conflict_detector", "fuzzy_controller"}
            assert all(m["peak_mib"] > 0 for m in r["nodes"].values()) and r["batch"]["batch_peak_bytes"] > 0
