"""bench/studies.py keeps working (docs/ quote its output); tiny sizes, no timing assertions."""
import subprocess
import sys
from pathlib import Path

STUDIES = Path(__file__).resolve().parents[1] / "bench" / "studies.py"


def study(*args):
    proc = subprocess.run([sys.executable, str(STUDIES), *args], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_sign_condition_prints_the_failing_region():
    out = study("sign-condition")
    assert "fails on 19.9%" in out and "|theta_o1| in [90.5, 135.0]" in out


def test_sensitivity_surface_and_profile_run():
    assert "3.04" in study("sensitivity", "--boundaries", "8.0", "--scenarios", "s1_straight")
    assert "max error / range" in study("surface", "--grids", "21x31")
    assert "closed_loop_step" in study("profile", "--steps", "5", "--top", "3")
