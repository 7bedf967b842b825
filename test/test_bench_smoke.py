"""`make bench` keeps working: its smoke size runs every implemented row (no timing assertions)."""
import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench" / "run_bench.py"


def test_bench_smoke_writes_every_implemented_row(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, str(BENCH), "--smoke", "--out", str(out)], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.read_text())
    assert sorted({r["row"] for r in report["rows"]}) == [1, 2, 3, 4, 5, 8]
    assert set(report["not_implemented"]) == {"6", "7", "9"}
    for r in report["rows"]:
        if r["row"] in (1, 2):
            assert r["value_us"] > 0 and all(v > 0 for v in r["ratios"].values())
        if r["row"] == 3:
            assert r["value"] <= 1e-3
        if r["row"] == 5:
            assert all(p["batched_equals_single"] for p in r["points"])
