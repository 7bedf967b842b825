"""``python -m uav_fuzzy_nav.fis``: FLL export loads in pyfuzzylite and agrees; eval; exit codes."""
import csv
import io
import subprocess
import sys

import numpy as np
import pytest

from uav_fuzzy_nav.fuzzy import FuzzySystem, load_definition


def fis(*args, stdin=""):
    return subprocess.run([sys.executable, "-m", "uav_fuzzy_nav.fis", *args], input=stdin,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("name", ["oaflc", "ptflc"])
def test_fll_export_loads_in_pyfuzzylite_and_computes_the_same(name):
    fl = pytest.importorskip("fuzzylite")  # GPL-3.0: a test dependency only
    proc = fis("export", name, "--format", "fll")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"Engine: {name}")
    engine = fl.FllImporter().from_string(proc.stdout)
    defn = load_definition(name)
    rng = np.random.default_rng(2)
    x = {v.name: rng.uniform(*v.universe, 2000) for v in defn.inputs}
    for k, v in x.items():
        engine.input_variable(k).value = v
    engine.process()
    ours = FuzzySystem(defn)(**x)
    for out in defn.outputs:
        theirs = np.asarray(engine.output_variable(out.name).value)
        assert np.abs(theirs - ours[out.name]).max() / out.span <= 1e-3


def test_eval_reads_csv_and_writes_outputs_as_columns():
    proc = fis("eval", "oaflc", stdin="theta_o1,d_o\n-10,2\n30,9.5\n")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(io.StringIO(proc.stdout)))
    assert list(rows[0]) == ["theta_o1", "d_o", "v", "omega"] and len(rows) == 2
    expect = FuzzySystem.load("oaflc")(d_o=2.0, theta_o1=-10.0)
    assert float(rows[0]["omega"]) == pytest.approx(expect["omega"], rel=1e-8)
    assert float(rows[0]["v"]) == pytest.approx(expect["v"], rel=1e-8)


@pytest.mark.parametrize("stdin,message", [
    ("d_o,bogus\n1,2\n", "unknown column 'bogus'"),
    ("d_o\n1\n", "missing column 'theta_o1'"),
    ("d_o,theta_o1\nabc,2\n", "not a number"),
    ("d_o,theta_o1\n11,2\n", "outside the universe"),
    ("d_o,theta_o1\nnan,2\n", "not finite"),
    ("d_o,theta_o1\n1\n", "expected 2 values"),
    ("", "empty input"),
])
def test_eval_bad_input_exits_2_with_a_clear_message(stdin, message):
    proc = fis("eval", "oaflc", stdin=stdin)
    assert proc.returncode == 2
    assert message in proc.stderr and proc.stdout == ""


def test_unknown_system_exits_2():
    proc = fis("export", "nope")
    assert proc.returncode == 2 and "no fuzzy named 'nope'" in proc.stderr


def test_surface_writes_a_png(tmp_path):
    out = tmp_path / "s.png"
    proc = fis("surface", "ptflc", "--out", str(out), "--points", "21")
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
