"""eta and eq. 14, the cascade's modes and limits, batch = one at a time, and config validation."""
import numpy as np
import pytest

from uav_fuzzy_nav import conflict as cf
from uav_fuzzy_nav.configio import ConfigError, from_mapping, load_yaml
from uav_fuzzy_nav.fuzzy.definition import definition_from_mapping, load_definition
from uav_fuzzy_nav.guidance import (AVOID, CRUISE, TRACK, CascadeController, GuidanceState, blend,
                                    switching_eta)
from uav_fuzzy_nav.perception import detect, scan_angles
from uav_fuzzy_nav.profile import Profile, load_profile

PROFILE = load_profile("agile")
CTRL = CascadeController.from_config(PROFILE)


def test_eta_and_eq_14():
    d = np.array([0.0, 8.0, 8.5, 9.0, np.inf])
    assert switching_eta(d, 8.0, 1.0).tolist() == [0.0, 0.0, 0.5, 1.0, 1.0]
    assert blend(np.array(0.25), np.array(4.0), np.array(0.0)) == pytest.approx(1.0)


def make_inputs(batch, rng, n_intruders=2):
    angles = scan_angles(PROFILE.sensing)
    ranges = np.where(rng.random((batch, len(angles))) < 0.3, rng.uniform(0.5, 10, (batch, len(angles))), np.inf)
    ranges[::3] = np.inf  # a third of the rows see no static obstacle
    pos = rng.uniform(-5, 5, (batch, 2))
    psi = rng.uniform(-np.pi, np.pi, batch)
    v = rng.uniform(1, 2, batch)
    vel = np.stack([v * np.cos(psi), v * np.sin(psi)], 1)
    ip = pos[:, None, :] + rng.uniform(-8, 8, (batch, n_intruders, 2))
    ip[::3] += 100.0  # ... and no intruder in range
    iv = rng.uniform(-2, 2, (batch, n_intruders, 2))
    det = detect(pos, vel, psi, ranges, angles, ip, iv, PROFILE.sensing, PROFILE.guidance)
    wp = pos + rng.uniform(-30, 30, (batch, 2))
    return det, pos, psi, v, rng.uniform(-0.3, 0.3, batch), wp


def test_commands_are_finite_and_within_limits_for_random_situations():
    rng = np.random.default_rng(5)
    det, pos, psi, v, w, wp = make_inputs(500, rng)
    cmd, state = CTRL.step(det, pos, psi, v, w, wp, np.zeros(500, bool), GuidanceState.start(500, 2))
    lim = PROFILE.vehicle
    assert np.isfinite(cmd.v_m_s).all() and np.isfinite(cmd.omega_rad_s).all()
    assert (cmd.v_m_s >= lim.v_min_m_s).all() and (cmd.v_m_s <= lim.v_max_m_s).all()
    assert (np.abs(cmd.omega_rad_s) <= lim.omega_max_rad_s + 1e-12).all()
    assert set(np.unique(cmd.mode)) <= {CRUISE, AVOID, TRACK}
    assert (cmd.mode == AVOID).any() and (cmd.mode == CRUISE).any()


def test_batched_step_equals_one_at_a_time():
    rng = np.random.default_rng(9)
    det, pos, psi, v, w, wp = make_inputs(40, rng)
    final = rng.random(40) < 0.5
    batch, _ = CTRL.step(det, pos, psi, v, w, wp, final, GuidanceState.start(40, 2))
    for i in range(40):
        sub = type(det)(*[
            type(x)(*[a[i:i + 1] for a in vars(x).values()]) if hasattr(x, "__dataclass_fields__") else x[i:i + 1]
            for x in vars(det).values()])
        one, _ = CTRL.step(sub, pos[i:i + 1], psi[i:i + 1], v[i:i + 1], w[i:i + 1], wp[i:i + 1],
                           final[i:i + 1], GuidanceState.start(1, 2))
        assert one.v_m_s[0] == batch.v_m_s[i] and one.omega_rad_s[0] == batch.omega_rad_s[i]
        assert one.mode[0] == batch.mode[i]


def test_obstacle_dead_ahead_inside_the_boundary_turns_and_cruise_when_clear():
    angles = scan_angles(PROFILE.sensing)
    ranges = np.full((2, len(angles)), np.inf)
    ranges[0, 130:141] = 3.0  # a wall segment dead ahead, 3 m
    z = np.zeros((2, 0, 2))
    pos, psi = np.zeros((2, 2)), np.zeros(2)
    vel = np.array([[2.0, 0.0], [2.0, 0.0]])
    det = detect(pos, vel, psi, ranges, angles, z, z, PROFILE.sensing, PROFILE.guidance)
    cmd, _ = CTRL.step(det, pos, psi, np.full(2, 2.0), np.zeros(2), np.array([[30.0, 0.0]] * 2),
                       np.zeros(2, bool), GuidanceState.start(2, 0))
    assert cmd.mode.tolist() == [AVOID, CRUISE]
    assert abs(cmd.omega_rad_s[0]) > 0.5 * PROFILE.vehicle.omega_max_rad_s  # breaks the dead-ahead tie
    assert cmd.v_m_s[0] < 1.5 and cmd.omega_rad_s[1] == pytest.approx(0.0, abs=1e-9)


def test_profile_validation_names_file_and_key(tmp_path):
    good = {"name": "t", "vehicle": {"omega_max_deg_s": 30.0}}
    assert from_mapping(Profile, good, "t.yaml").vehicle.omega_max_rad_s == pytest.approx(np.radians(30))
    with pytest.raises(ConfigError, match=r"t.yaml.vehicle.omega_max_deg_s: must be > 0"):
        from_mapping(Profile, {"name": "t", "vehicle": {"omega_max_deg_s": -1}}, "t.yaml")
    with pytest.raises(ConfigError, match=r"t.yaml.guidance: unknown key 'bogus'"):
        from_mapping(Profile, {"name": "t", "guidance": {"bogus": 1}}, "t.yaml")
    with pytest.raises(ConfigError, match=r"t.yaml.sensing.beams: must be an integer"):
        from_mapping(Profile, {"name": "t", "sensing": {"beams": 2.5}}, "t.yaml")
    with pytest.raises(ConfigError, match=r"t.yaml.name: missing required key"):
        from_mapping(Profile, {}, "t.yaml")
    with pytest.raises(ConfigError, match="v_min_m_s"):
        from_mapping(Profile, {"name": "t", "vehicle": {"v_min_m_s": 3.0}}, "t.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="bad.yaml: not valid YAML"):
        load_profile(str(bad))


def test_fuzzy_definition_validation_names_the_key():
    import copy
    from uav_fuzzy_nav.configio import resolve
    base = load_yaml(resolve("fuzzy", "oaflc"))
    cases = [
        (lambda d: d["rules"]["table"]["far"].pop(), r"rules.table.far: must have 6 cells"),
        (lambda d: d["rules"]["table"].update(far=["high Q"] * 6), r"'Q' is not a term of omega"),
        (lambda d: d["inputs"]["d_o"]["terms"]["far"].update(shape="blob"), r"inputs.d_o.terms.far.shape"),
        (lambda d: d["inputs"]["d_o"]["terms"]["far"].update(params=[1, 2]), r"trapezoid needs 4 finite numbers"),
        (lambda d: d["outputs"]["v"].pop("default"), r"outputs.v.default"),
        (lambda d: d.update(extra=1), r"unknown key 'extra'"),
    ]
    for mutate, message in cases:
        d = copy.deepcopy(base)
        mutate(d)
        with pytest.raises(ConfigError, match=message):
            definition_from_mapping(d, "oaflc.yaml")
    assert load_definition("oaflc").name == "oaflc"


def test_a_profile_extends_another_with_base_and_errors_name_the_file(tmp_path):
    """``base:`` lays a file's keys over the named profile, section by section; the shipped
    variants state only what they change (agile over paper, agile_tuned over agile)."""
    from uav_fuzzy_nav.configio import ConfigError
    from uav_fuzzy_nav.profile import load_profile, profile_mapping
    paper, agile, tuned = load_profile("paper"), load_profile("agile"), load_profile("agile_tuned")
    assert agile.vehicle.omega_max_deg_s == 30.0 and agile.vehicle.v_max_m_s == paper.vehicle.v_max_m_s
    assert tuned.vehicle == agile.vehicle and tuned.sensing == agile.sensing
    assert tuned.guidance.intruder_resolution == "heading" and tuned.guidance.lookahead_s == agile.guidance.lookahead_s
    assert "base" not in profile_mapping("agile_tuned")[0] and tuned.name == "agile_tuned"
    child = tmp_path / "child.yaml"
    child.write_text("base: agile\nname: child\nguidance:\n  d_m_m: 4.5\n")
    c = load_profile(str(child))
    assert c.guidance.d_m_m == 4.5 and c.guidance.lookahead_s == 10.0 and c.vehicle == agile.vehicle
    child.write_text("base: agile\nname: child\nguidance:\n  d_m_m: -1\n")
    with pytest.raises(ConfigError, match=r"child.yaml \(base agile.yaml \(base paper.yaml\)\).guidance.d_m_m"):
        load_profile(str(child))
    child.write_text("base: no_such\nname: child\n")
    with pytest.raises(ConfigError, match="child.yaml: base: no profiles named 'no_such'"):
        load_profile(str(child))
    other = tmp_path / "other.yaml"
    other.write_text(f"base: {child}\nname: other\n")
    child.write_text(f"base: {other}\nname: child\n")
    with pytest.raises(ConfigError, match="cycle"):
        load_profile(str(child))
