"""The SUM measurement command (evaluation.uncertainty): its table, and bad arguments refused."""
import json

from uav_fuzzy_sim.evaluation import uncertainty


def test_the_command_flies_each_controller_without_and_with_sum_and_writes_the_table(tmp_path, capsys):
    rc = uncertainty.main(["--generate", "6", "--sigma", "0.5", "--controller", "fuzzy", "--workers", "1",
                           "--out", str(tmp_path)])
    assert rc == 0
    report = json.loads((tmp_path / "uncertainty.json").read_text())
    assert [(r["controller"], r["sum"]) for r in report["rows"]] == [("fuzzy", "off"), ("fuzzy", "on")]
    assert all(0.0 <= r["p_los"] <= 1.0 for r in report["rows"])
    table = (tmp_path / "uncertainty.md").read_text()
    assert "| 0.5 | fuzzy | on |" in table and "| 0.5 | fuzzy | off |" in table


def test_bad_arguments_exit_2_naming_the_flag(tmp_path, capsys):
    assert uncertainty.main(["--generate", "0", "--out", str(tmp_path)]) == 2
    assert "--generate" in capsys.readouterr().err
    assert uncertainty.main(["--sigma", "-1", "--out", str(tmp_path)]) == 2
    assert "--sigma" in capsys.readouterr().err
    assert uncertainty.main(["--profile", "no_such_profile", "--out", str(tmp_path)]) == 2
    assert "no_such_profile" in capsys.readouterr().err
    assert not (tmp_path / "uncertainty.json").exists()
