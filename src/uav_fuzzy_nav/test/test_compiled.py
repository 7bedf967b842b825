"""The compiled kernels against their numpy references: detect (eq. 1-13), the cascade step,
mission sequencing, and the exact centroid (against the sampled one, scikit-fuzzy and a fine grid).

Floats agree to 1e-9, discrete outputs (flags, directions, modes, indices) exactly."""
from dataclasses import fields, is_dataclass, replace

import numpy as np
import pytest

from uav_fuzzy_nav import compiled
from uav_fuzzy_nav import mission as ms
from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.fuzzy import FuzzySystem, load_definition
from uav_fuzzy_nav.fuzzy.definition import definition_from_mapping
from uav_fuzzy_nav.guidance import CascadeController, GuidanceState
from uav_fuzzy_nav.perception import detect, detect_reference, scan_angles, scan_points
from uav_fuzzy_nav.profile import load_profile, with_guidance

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba not installed")


def assert_same(a, b, path="", atol=1e-9):
    """Dataclasses / arrays equal: integer and bool exactly, floats to ``atol`` (inf where inf)."""
    if is_dataclass(a):
        for f in fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}", atol)
        return
    if a is None or b is None:
        assert a is None and b is None, path
        return
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, f"{path}: shape {a.shape} != {b.shape}"
    if a.dtype.kind in "biu" or b.dtype.kind in "biu":
        np.testing.assert_array_equal(a, b, err_msg=path)
        return
    np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b), err_msg=path)
    np.testing.assert_array_equal(a[~np.isfinite(a)], b[~np.isfinite(b)], err_msg=path)
    np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], rtol=0, atol=atol, err_msg=path)


def random_scene(rng, B, N, prof, static_share=0.2):
    """B vehicles with N intruders around them and scans with runs of returns (random)."""
    angles = scan_angles(prof.sensing)
    pos = rng.uniform(-20, 20, (B, 2))
    psi = rng.uniform(-np.pi, np.pi, B)
    v = rng.uniform(1.0, 2.0, B)
    vel = np.stack([v * np.cos(psi), v * np.sin(psi)], -1)
    ip = pos[:, None, :] + rng.uniform(-12, 12, (B, N, 2))
    iv = rng.uniform(-2.5, 2.5, (B, N, 2))
    iv[rng.random((B, N)) < static_share] = 0.0  # stationary intruders (gamma = inf)
    ranges = np.full((B, len(angles)), np.inf)
    for b in range(B):
        for _ in range(rng.integers(0, 4)):  # a few obstacles: runs of returns
            k0 = rng.integers(0, len(angles))
            width = rng.integers(1, 40)
            ranges[b, k0:k0 + width] = rng.uniform(0.5, 9.9) + rng.normal(0, 0.05, len(ranges[b, k0:k0 + width]))
    ranges = ranges.astype(np.float32).astype(np.float64)
    return pos, vel, psi, v, ranges, angles, ip, iv


@pytest.mark.parametrize("sum_z", [0.0, 2.0])  # SUM off, and on (conflict.protected_distance)
@pytest.mark.parametrize("sense", ["smaller_turn", "right", "miss_side", "cooperative"])
@pytest.mark.parametrize("N", [0, 1, 5])
def test_detect_kernel_equals_the_numpy_reference_on_random_batches(N, sense, sum_z):
    prof = load_profile("agile")
    prof = with_guidance(prof, resolution_sense=sense, sum_z=sum_z, sum_position_sigma_m=0.3,
                         sum_velocity_sigma_m_s=0.1)
    rng = np.random.default_rng(10 + N)
    pos, vel, psi, _, ranges, angles, ip, iv = random_scene(rng, 400, N, prof)
    a = detect(pos, vel, psi, ranges, angles, ip, iv, prof.sensing, prof.guidance)
    b = detect_reference(pos, vel, psi, ranges, angles, ip, iv, prof.sensing, prof.guidance)
    assert_same(a, b)
    if N:  # the batch exercised both senses, infeasible solutions and conflicts
        res = b.intruder_resolution
        assert {-1, 0, 1} <= set(np.unique(res.direction)) and b.intruder_metrics.conflict.any()
        assert (~b.intruder_valid).any() and b.intruder_valid.any()
    assert set(np.unique(b.static_side)) == {-1, 0, 1}


def check_cascade_kernel(prof, seed: int, B: int, N: int):
    """The compiled cascade step against its numpy reference on B random states with N intruders
    (drawn nearer, so that conflicts engage); returns the reference command."""
    ctrl = CascadeController.from_config(prof)
    assert ctrl.compiled
    rng = np.random.default_rng(seed)
    pos, vel, psi, v, ranges, angles, ip, iv = random_scene(rng, B, N, prof)
    ip = pos[:, None, :] + 0.5 * (ip - pos[:, None, :])  # closer: more conflicts engage
    det = detect_reference(pos, vel, psi, ranges, angles, ip, iv, prof.sensing, prof.guidance)
    omega = rng.uniform(-0.5, 0.5, B)
    waypoint = pos + rng.uniform(-30, 30, (B, 2))
    final = rng.random(B) < 0.5
    state = GuidanceState(mode=rng.integers(0, 3, B), direction=rng.choice([-1, 0, 0, 1], (B, N)),
                          static_direction=rng.choice([-1, 0, 1], B))
    cmd_a, st_a = ctrl.step(det, pos, psi, v, omega, waypoint, final, state)
    cmd_b, st_b = ctrl.step_reference(det, pos, psi, v, omega, waypoint, final, state)
    assert_same(cmd_a, cmd_b)
    assert_same(st_a, st_b)
    return cmd_b


@pytest.mark.parametrize("profile", ["agile", "agile_tuned", "paper"])
@pytest.mark.parametrize("N", [0, 1, 4])
def test_cascade_kernel_equals_the_numpy_reference_on_random_states(profile, N):
    cmd_b = check_cascade_kernel(load_profile(profile), 100 + N, 600, N)
    assert len(set(np.unique(cmd_b.mode))) == 3  # CRUISE, AVOID and TRACK all occurred
    if N:
        assert (cmd_b.critical_kind == 2).any()


def test_cascade_kernel_sends_non_finite_inputs_to_the_reference_which_names_them():
    prof = load_profile("agile")
    ctrl = CascadeController.from_config(prof)
    rng = np.random.default_rng(3)
    pos, vel, psi, v, ranges, angles, ip, iv = random_scene(rng, 2, 1, prof)
    det = detect(pos, vel, psi, ranges, angles, ip, iv, prof.sensing, prof.guidance)
    wp = np.array([[np.nan, 0.0], [1.0, 1.0]])
    with pytest.raises(ValueError, match="not finite"):
        ctrl.step(det, pos, psi, v, np.zeros(2), wp, np.zeros(2, bool), GuidanceState.start(2, 1))


def test_a_detection_with_nan_goes_to_the_reference_which_names_the_input():
    """A vehicle at zero speed has no intercept heading (NaN): the compiled step must not
    return a command from it; the reference raises naming the fuzzy input."""
    prof = load_profile("agile")
    ctrl = CascadeController.from_config(prof)
    angles = scan_angles(prof.sensing)
    det = detect(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1), np.full((1, len(angles)), np.inf), angles,
                 np.array([[[3.0, 0.0]]]), np.array([[[-1.0, 0.0]]]), prof.sensing, prof.guidance)
    assert np.isnan(det.intercept_rel_bearing_rad).any()
    with pytest.raises(ValueError, match="not finite"):
        ctrl.step(det, np.zeros((1, 2)), np.zeros(1), np.zeros(1), np.zeros(1), np.array([[20.0, 0.0]]),
                  np.zeros(1, bool), GuidanceState.start(1, 1))


def test_mission_kernel_equals_the_numpy_reference():
    prof = load_profile("agile")
    rng = np.random.default_rng(5)
    pos, _, psi, _, ranges, angles, _, _ = random_scene(rng, 500, 0, prof)
    wps = pos[:, None, :] + rng.uniform(-6, 6, (500, 3, 2))
    m0 = ms.MissionState(wps, np.zeros((500, 3), dtype=int), rng.integers(0, 4, 500))
    a = ms.advance_scan(m0, pos, psi, angles, ranges, 1.0, 2.5)
    b = ms.advance(m0, pos, scan_points(pos, psi, angles, ranges), 1.0, 2.5)
    for x, y in zip(a[1:], b[1:]):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a[0].status, b[0].status)
    np.testing.assert_array_equal(a[0].active, b[0].active)
    assert b[1].any() and b[2].any()  # both reached and aborted waypoints occurred


# --- the exact centroid ----------------------------------------------------------------------
def _exact(name):
    return FuzzySystem(replace(load_definition(name), centroid="exact"))


@pytest.mark.parametrize("name", ["oaflc", "ptflc"])
def test_exact_centroid_agrees_with_the_sampled_kernel_to_its_discretization_error(name):
    sampled, exact = FuzzySystem.load(name), _exact(name)
    rng = np.random.default_rng(7)
    x = {v.name: rng.uniform(*v.universe, 20000) for v in sampled.definition.inputs}
    a, b = sampled(**x), exact(**x)
    for o in sampled.definition.outputs:
        # 1001 samples: the error of the sampled centroid is a small fraction of one grid step
        step = o.span / (sampled.definition.resolution - 1)
        assert np.abs(a[o.name] - b[o.name]).max() < 0.05 * step


@pytest.mark.parametrize("name", ["oaflc", "ptflc"])
def test_exact_centroid_matches_a_very_fine_grid_and_the_numpy_path(name):
    exact = _exact(name)
    fine = FuzzySystem(replace(load_definition(name), resolution=100001))
    rng = np.random.default_rng(8)
    x = {v.name: rng.uniform(*v.universe, 300) for v in exact.definition.inputs}
    a, b = exact(**x), fine(**x)
    slow = _exact(name)
    slow._compiled = None  # the numpy path with the same exact rule
    c = slow(**x)
    for o in exact.definition.outputs:
        assert np.abs(a[o.name] - b[o.name]).max() < 1e-6 * o.span
        np.testing.assert_allclose(a[o.name], c[o.name], rtol=0, atol=1e-12)


def test_exact_centroid_handles_shoulders_and_overlapping_terms():
    """Output terms with vertical edges and three-way overlaps, against a fine sampled grid."""
    doc = {"name": "t", "inputs": {"a": {"universe": [0, 1], "terms": {
        "lo": {"shape": "trapezoid", "params": [0, 0, 0.3, 0.7]}, "hi": {"shape": "trapezoid", "params": [0.3, 0.7, 1, 1]}}},
        "b": {"universe": [0, 1], "terms": {"lo": {"shape": "triangle", "params": [0, 0, 1]},
                                            "hi": {"shape": "triangle", "params": [0, 1, 1]}}}},
        "outputs": {"y": {"universe": [-1, 1], "default": 0.0, "terms": {
            "l": {"shape": "trapezoid", "params": [-1, -1, -0.6, 0.2]},
            "m": {"shape": "triangle", "params": [-0.8, 0.0, 0.9]},
            "r": {"shape": "trapezoid", "params": [-0.1, 0.5, 1, 1]}}}},
        "rules": {"rows": "a", "columns": "b", "outputs": ["y"], "column_terms": ["lo", "hi"],
                  "table": {"lo": ["l", "m"], "hi": ["r", "m"]}}}
    exact = FuzzySystem(definition_from_mapping({**doc, "centroid": "exact"}))
    fine = FuzzySystem(definition_from_mapping({**doc, "resolution": 100001}))
    g = np.linspace(0, 1, 41)
    a, b = np.meshgrid(g, g)
    np.testing.assert_allclose(exact(a=a, b=b)["y"], fine(a=a, b=b)["y"], rtol=0, atol=2e-5)


def test_centroid_key_is_validated():
    doc = {"name": "t", "centroid": "midpoint"}
    with pytest.raises(ConfigError, match="centroid"):
        definition_from_mapping({**_minimal(), **doc}, "x.yaml")
    bell = _minimal()
    bell["outputs"]["y"]["terms"]["u"] = {"shape": "gaussian", "params": [0.5, 0.1]}
    bell["centroid"] = "exact"
    with pytest.raises(ConfigError, match="outputs.y.terms.u.*triangle"):
        definition_from_mapping(bell, "x.yaml")


def _minimal():
    return {"name": "t", "inputs": {
        "a": {"universe": [0, 1], "terms": {"u": {"shape": "triangle", "params": [0, 0.5, 1]}}},
        "b": {"universe": [0, 1], "terms": {"u": {"shape": "triangle", "params": [0, 0.5, 1]}}}},
        "outputs": {"y": {"universe": [0, 1], "default": 0.5,
                          "terms": {"u": {"shape": "triangle", "params": [0, 0.5, 1]}}}},
        "rules": {"rows": "a", "columns": "b", "outputs": ["y"], "column_terms": ["u"], "table": {"u": ["u"]}}}


def test_describe_static_kernel_equals_the_numpy_reference():
    from uav_fuzzy_nav.perception import describe_static, describe_static_reference
    prof = load_profile("agile")
    rng = np.random.default_rng(12)
    for _ in range(50):
        pos, vel, psi, _, ranges, angles, _, _ = random_scene(rng, 1, 0, prof)
        beams = np.flatnonzero(np.isfinite(ranges[0]))
        if not len(beams):
            continue
        a = describe_static(pos[0], vel[0], float(psi[0]), ranges[0], angles, beams, prof.guidance)
        pts = scan_points(pos, psi, angles[beams], ranges[:, beams])[0]
        b = describe_static_reference(pos[0], vel[0], float(psi[0]), pts, angles[beams], beams, prof.guidance)
        assert_same(a, b)
