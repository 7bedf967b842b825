"""Table 1 and Table 2 of the paper, transcribed here independently of config/, checked cell by cell."""
import numpy as np
import pytest

from uav_fuzzy_nav.fuzzy import FuzzySystem, load_definition
from uav_fuzzy_nav.guidance import eq20_error_angle

# Table 1 (OAFLC): rows d_o, columns theta_o1 = NB NM NS PS PM PB; "Z0+" written Z.
TABLE_1 = {
    "far":        ["high Z", "high Z", "medium PS", "medium NS", "high Z", "high Z"],
    "medium":     ["medium Z", "medium PS", "low PM", "low NM", "medium NS", "medium Z"],
    "close":      ["low PS", "very_slow PM", "very_slow PB", "very_slow NB", "very_slow NM", "low NS"],
    "very_close": ["very_slow PM", "very_slow PB", "very_slow PB", "very_slow NB", "very_slow NB", "very_slow NM"],
}
TABLE_1_COLUMNS = ["NB", "NM", "NS", "PS", "PM", "PB"]

# Table 2 (PTFLC): rows theta_o2, columns theta_w = NL NM NS Z PS PM PL.
TABLE_2 = {
    "lt90_far":  ["high NS", "high NS", "very_high Z", "very_high Z", "very_high Z", "high PS", "high PS"],
    "lt90_near": ["medium NM", "high NS", "high NS", "very_high Z", "high PS", "high PS", "medium PM"],
    "eq90":      ["low NL", "medium NM", "high NS", "very_high Z", "high PS", "medium PM", "low PL"],
    "gt90_near": ["low NL", "low NL", "medium NM", "very_high Z", "medium PM", "low PL", "low PL"],
    "gt90_far":  ["very_low NG", "low NL", "low NL", "very_high Z", "low PL", "low PL", "very_low PG"],
}
TABLE_2_COLUMNS = ["NL", "NM", "NS", "Z", "PS", "PM", "PL"]


@pytest.mark.parametrize("name,table,columns,n_rules", [
    ("oaflc", TABLE_1, TABLE_1_COLUMNS, 24), ("ptflc", TABLE_2, TABLE_2_COLUMNS, 35)])
def test_table_cell_by_cell(name, table, columns, n_rules):
    defn = load_definition(name)
    assert len(defn.rules) == n_rules
    assert sorted(defn.row_terms) == sorted(table)
    assert list(defn.column_terms) == columns
    for row, cells in table.items():
        for col, cell in zip(columns, cells):
            v, omega = cell.split()
            assert defn.cell(row, col) == {"v": v, "omega": omega}, (name, row, col)


def test_public_variable_and_term_names():
    oa, pt = load_definition("oaflc"), load_definition("ptflc")
    assert oa.input_names == ("d_o", "theta_o1") and oa.output_names == ("v", "omega")
    assert oa.variable("d_o").term_names == ("very_close", "close", "medium", "far")
    assert oa.variable("theta_o1").term_names == ("NB", "NM", "NS", "PS", "PM", "PB")
    assert oa.variable("v").term_names == ("very_slow", "low", "medium", "high")
    assert oa.variable("omega").term_names == ("NB", "NM", "NS", "Z", "PS", "PM", "PB")
    assert pt.input_names == ("theta_w", "theta_o2") and pt.output_names == ("v", "omega")
    assert pt.variable("theta_w").term_names == ("NL", "NM", "NS", "Z", "PS", "PM", "PL")
    assert pt.variable("theta_o2").term_names == ("lt90_far", "lt90_near", "eq90", "gt90_near", "gt90_far")
    assert pt.variable("v").term_names == ("very_low", "low", "medium", "high", "very_high")
    assert pt.variable("omega").term_names == ("NG", "NL", "NM", "NS", "Z", "PS", "PM", "PL", "PG")


def test_membership_functions_cover_every_input_universe():
    """Some rule fires for every in-universe input, so the default is never needed at run time."""
    for name in ("oaflc", "ptflc"):
        defn = load_definition(name)
        for var in defn.inputs:
            x = np.linspace(*var.universe, 20001)
            total = np.max([mf(x) for _, mf in var.terms], axis=0)
            assert total.min() > 0.0, (name, var.name, x[total.argmin()])


def test_section_4_2_sign_condition_over_a_dense_grid():
    """theta_e * omega_c <= 0 (eq. 19-20), checked on a 201 x 541 grid of (d_o, theta_o1).

    Result (docs/algorithm.md "Stability claim"): it holds wherever the obstacle is ahead of the beam,
    |theta_o1| <= 90 deg, which is where the cascade uses the OAFLC. It fails behind the
    beam: eq. 20 flips the sign of theta_e past 90 deg while Table 1's NB/PB columns keep
    turning away from the obstacle (PS/PM and NS/NM in the close and very_close rows).
    """
    fis = FuzzySystem.load("oaflc")
    d, th = np.meshgrid(np.linspace(0.0, 10.0, 201), np.linspace(-135.0, 135.0, 541))
    omega = fis(d_o=d, theta_o1=th)["omega"]
    product = eq20_error_angle(th) * omega
    bad = product > 1e-9
    ahead = np.abs(th) <= 90.0
    assert not (bad & ahead).any(), list(zip(d[bad & ahead][:10], th[bad & ahead][:10]))
    # the failures are exactly behind the beam, at the ranges where Table 1 turns there
    assert bad.any()
    assert np.all(np.abs(th[bad]) > 90.0)
    assert d[bad].max() < 8.0  # far row gives Z (no turn) behind the beam
    # and the check is not vacuous: the controller turns away over much of the grid
    assert (product[ahead] < -1e-6).mean() > 0.3
